"""Which model-exchange components are integrated together as one system (issue 25).

Model-exchange components joined by direct connections (an output of one, at the same tick, into
an input of another: no ``delay``, no transform, no extrapolation, a Float64 scalar into a
continuous Float64 scalar; a discrete input changes at events only) form a *group*: one CVode
instance integrates the states of all of them, concatenated, and its right-hand side sets each
member's group inputs from the others' outputs at the solver's own time
(orchestration/fmi/me_group.py). Integrated one by one instead, each member holds its inputs over
the communication step and restarts its solver at every change: the coupling error of a
zero-order hold, plus CVode's start-up error, 100 000 times at h = 1e-4.

A component joins no group where it runs in a helper process, uses the Euler solver, or has a
``step_multiple`` different from the others' (the group steps together); ``check`` says which
components form each group, and why a connected one does not join.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from orchestration.fmi.describe import MODEL_EXCHANGE


@dataclass
class MEGroup:
    """One group: its members (component indices, in the structure's order) and its links
    ``(dst component, dst input, src component, src output)``, in the order of the Gauss-Seidel
    schedule (a feedthrough input is set before the output that depends on it is read)."""

    members: list[int]
    links: list[tuple[int, str, int, str]] = field(default_factory=list)


def _scalar_float(var) -> bool:
    return var is not None and var.machine_type == "Float64" and not var.array and not var.parent


def _link_ok(comps: list, ci: int, name: str) -> tuple[int, str] | None:
    """The (src component, src output) of input ``name`` of component ci where it can be a group link."""
    cs = comps[ci]
    src = cs.inputs.get(name)
    if src is None or src.kind != "output" or src.transform is not None or src.extrapolation:
        return None
    other = comps[src.comp]
    if src.comp == ci or other.interface != MODEL_EXCHANGE:
        return None
    dst = cs.itf.variables.get(name)
    if not (_scalar_float(dst) and _scalar_float(other.itf.variables.get(src.var))):
        return None
    if dst.variability != "continuous":
        return None     # a discrete input changes at events only: set at communication points, in event mode
    return src.comp, src.var


def _eligible(cs) -> str | None:
    """Why a model-exchange component cannot join a group, or None."""
    if cs.isolation == "process":
        return "it runs in a helper process"
    if cs.solver is not None and cs.solver.solver != "cvode":
        return f"its solver is {cs.solver.solver}"
    return None


def model_exchange_groups(comps: list, order: list[tuple[int, str]] | None = None) -> tuple[list[MEGroup], list[str]]:
    """The groups of ``comps`` and ``check``'s notes on them. ``order``: (component, input) in the
    order the schedule sets them, which orders each group's links (the rest follow)."""
    parent = list(range(len(comps)))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    notes: list[str] = []
    links: list[tuple[int, str, int, str]] = []
    for ci, cs in enumerate(comps):
        if cs.interface != MODEL_EXCHANGE:
            continue
        for name in cs.inputs:
            got = _link_ok(comps, ci, name)
            if got is None:
                continue
            why = _eligible(cs) or _eligible(comps[got[0]])
            if why is None and cs.step_multiple != comps[got[0]].step_multiple:
                why = "their step_multiple differ"
            if why is not None:
                notes.append(f"model exchange: {comps[got[0]].name}.{got[1]} -> {cs.name}.{name} is exchanged at "
                             f"communication points, not integrated in one system ({why})")
                continue
            links.append((ci, name, got[0], got[1]))
            parent[root(ci)] = root(got[0])
    rank = {key: i for i, key in enumerate(order or [])}
    links.sort(key=lambda lk: rank.get((lk[0], lk[1]), len(rank)))
    groups: dict[int, MEGroup] = {}
    for lk in links:
        g = groups.setdefault(root(lk[0]), MEGroup([]))
        g.links.append(lk)
    for g in groups.values():
        g.members = sorted({c for lk in g.links for c in (lk[0], lk[2])})
        inside = ", ".join(f"{comps[s].name}.{o} -> {comps[d].name}.{i}" for d, i, s, o in g.links)
        notes.append(f"model-exchange group {', '.join(comps[c].name for c in g.members)}: integrated as one "
                     f"system by one CVode instance (their states together; inside: {inside})")
    return list(groups.values()), notes


def set_order(init_ops) -> list[tuple[int, str]]:
    """(component, input) in the order the Gauss-Seidel schedule sets them (``init_ops``, which a
    Jacobi run has too): each input before the outputs that depend on it are read."""
    return [(op.comp, n) for op in init_ops if op.kind == "set" for n in op.names]
