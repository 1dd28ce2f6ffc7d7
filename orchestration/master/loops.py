"""The algebraic loops of a system and how the schedule solves them (``[simulation].algebraic_loops``).

A loop is a strongly connected set of the variable-level graph (:mod:`~orchestration.master.ordering`):
outputs that depend, at the same tick, on inputs driven by each other. Its *tear variables* are
some of its outputs, chosen so that cutting the edges from them leaves no cycle. The schedule of
a tick is then built as if the tear outputs were known: their consumers are set from the place
the value of a tear output is kept. Running the operations between the first one that touches a
loop and the last one that gets a tear output (the loop's *span*) is one evaluation of
x -> G(x), the tear values the loop gives back; :mod:`~orchestration.master.loopexec` solves
G(x) = x there, at initialisation and at every communication point, with
:mod:`~orchestration.master.loopsolve` (Newton, or relaxed fixed-point iteration).

Gauss-Seidel: the span is part of the usual phase A. Jacobi: phase A starts with the loops'
own variables ordered as Gauss-Seidel would (the loop is solved at the communication point, its
other inputs holding what Jacobi gave them at the previous one), then gets every other output.

The sparsity of the Jacobian dG/dx comes from the same graph: G_i depends on x_j only where a
path of declared dependencies (ModelStructure) leads from tear j to tear i.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from orchestration.fmi.describe import MODEL_EXCHANGE
from orchestration.master.coupling import Coupling
from orchestration.master.extrapolate import extrapolation_problems
from orchestration.master.loopjac import directional_versions
from orchestration.master.kinds import Algorithm, PlanOp, StepEntry
from orchestration.master.ordering import _graph, loop_problems, loop_sets, schedule


@dataclass
class Loop:
    """One algebraic loop: its components (indices), its variables, its tear outputs."""

    components: list[int]
    variables: list[tuple[int, str]]
    tears: list[tuple[int, str]]


@dataclass
class LoopPlan:
    """Every loop of a structure, the spans of the schedule that evaluate them, the settings."""

    loops: list[Loop]
    tears: list[tuple[int, str]]             # every loop's tear outputs, loop by loop
    pattern: np.ndarray                      # tears x tears: dG_i/dx_j may be nonzero
    span: tuple[int, int]                    # phase A operations [lo, hi) of one evaluation
    init_span: tuple[int, int]               # the same in the initialisation operations
    settings: Coupling
    directional: str = ""                    # "FMI 2.0" / "FMI 3.0" / "FMI 2.0 and 3.0": every member gives
                                             # directional derivatives (master/loopjac.py); "" otherwise
    lead: int = 0                            # the component whose step multiple the span's solve takes

    def describe(self, names: list[str]) -> list[str]:
        """What ``check`` says about each loop and its method."""
        s = self.settings
        out = []
        for lp in self.loops:
            comps = ", ".join(names[c] for c in lp.components)
            tears = ", ".join(f"{names[c]}.{v}" for c, v in lp.tears)
            vars_ = ", ".join(f"{names[c]}.{v}" for c, v in lp.variables)
            if s.loop_method == "newton":
                k = [self.tears.index(t) for t in lp.tears]
                n_fd = len(_groups(self.pattern[np.ix_(k, k)]))
                jac = (f"from the FMUs' directional derivatives{jacobian_suffix(self.directional)}" if self.directional else
                       f"by finite differences ({n_fd} evaluation{'s' if n_fd > 1 else ''} per Jacobian, "
                       f"sparsity from the model structure)")
                when = ("kept across iterations and communication points while Newton converges fast"
                        if s.loop_jacobian == "reuse" else "built at every iteration")
                how = (f"Newton, Jacobian {jac}, {when}; relaxed fixed-point iteration (w = {s.loop_relaxation:g}) "
                       f"where Newton stalls")
            else:
                how = f"fixed-point iteration, relaxation w = {s.loop_relaxation:g}"
            out.append(f"algebraic loop through {comps} (variables {vars_}): solved at every communication point "
                       f"on tear variable{'s' if len(lp.tears) > 1 else ''} {tears} by {how}; tolerance "
                       f"{s.loop_tolerance:g}, at most {s.loop_max_iterations} iterations")
        return out


def jacobian_suffix(versions: str) -> str:
    """What ``check`` and run.json add to "directional derivatives": the FMI versions where 3.0 is
    one of them (FMI 2.0 alone says nothing more, as before FMI 3.0 was taken)."""
    return f" ({versions})" if "3.0" in versions else ""


def _groups(pattern: np.ndarray) -> list[list[int]]:
    from orchestration.master.loopsolve import column_groups, residual_pattern
    return column_groups(residual_pattern(pattern))


def coupling_schedule(comps: list, deps, algorithm: Algorithm, settings: Coupling, problems: list[str], notes: list[str]
                      ) -> tuple[list[PlanOp], list[StepEntry], list[PlanOp], LoopPlan | None] | None:
    """(phase A, phase B, initialisation operations, the loop plan or None), or None with the
    problems that refuse the system's loops; each loop solved is described in ``notes``."""
    if settings.step_retry:
        from orchestration.master.retry import retry_problems
        problems += retry_problems(comps)
    if settings.variable_step:
        from orchestration.master.varstep import describe, varstep_problems
        problems += varstep_problems(comps, settings, algorithm)
        notes.append(describe(comps, settings))
    found = loop_sets(comps, deps)
    if found and algorithm == "jacobi" and not loop_sets(comps, _declared(comps, deps)):
        # Jacobi closes every loop one step late. A loop that only the assumed dependencies of an
        # FMU declaring none make (FMI 1.0) runs so, as libcosim runs it: nothing feeds through there.
        found = []
    if found and settings.algebraic_loops == "refuse":
        msgs = loop_problems(comps, deps)
        if algorithm == "jacobi":
            msgs = [m + " (or algebraic_loops = \"solve\": Jacobi would otherwise close it one step late, which "
                    "diverges where the loop gain exceeds 1)" for m in msgs]
        problems += msgs
        return None
    loop_vars = {v for vs, _ts in found for v in vs}
    problems += extrapolation_problems(comps, algorithm, loop_vars, settings.step_retry)
    if problems:
        return None
    if not found:
        phase_a, phase_b = schedule(comps, deps, algorithm)
        return phase_a, phase_b, _initial(comps, deps, phase_a, phase_b, algorithm), None
    unsolvable = _unsolvable(comps, found)
    if unsolvable:
        problems += unsolvable
        return None
    loops = [Loop(sorted({c for c, _ in vs}), vs, ts) for vs, ts in found]
    torn = frozenset(t for lp in loops for t in lp.tears)
    members = frozenset(v for lp in loops for v in lp.variables)
    gs_a, gs_b = schedule(comps, deps, "gauss-seidel", torn)
    if algorithm == "jacobi":
        sub, _ = schedule(comps, deps, "gauss-seidel", torn, only=members)
        inside = {(op.comp, n) for op in sub if op.kind == "get" for n in op.names}
        jac_a, phase_b = schedule(comps, deps, "jacobi")
        rest = [PlanOp(op.comp, "get", [n for n in op.names if (op.comp, n) not in inside]) for op in jac_a]
        phase_a = list(sub) + [op for op in rest if op.names]
        span = (0, len(sub))
    else:
        phase_a, phase_b = gs_a, gs_b
        span = _span(phase_a, members, torn)
    # The span runs as one operation, at the ticks of its most frequent component: every other
    # one's multiple must be a multiple of that one's (its own operations are skipped in between).
    multiples = {op.comp: comps[op.comp].step_multiple for op in phase_a[span[0]:span[1]]}
    lead = min(multiples, key=lambda c: (multiples[c], c))
    odd = sorted(c for c, m in multiples.items() if m % multiples[lead])
    if odd:
        problems.append(f"algebraic loop: the operations that evaluate it include {comps[lead].name} (step_multiple = "
                        f"{multiples[lead]}) and {', '.join(comps[c].name for c in odd)} (step_multiple "
                        f"{', '.join(str(multiples[c]) for c in odd)}), not a multiple of it; choose step multiples "
                        f"that divide each other")
        return None
    init_ops = list(gs_a) + [PlanOp(i, "set", names) for i, names in gs_b if names]
    tears = [t for lp in loops for t in lp.tears]
    plan = LoopPlan(loops, tears, _pattern(comps, deps, tears), span, _span(init_ops, members, torn), settings,
                    lead=lead)
    loop_names: dict[int, list[str]] = {}
    for c, v in members:
        loop_names.setdefault(c, []).append(v)
    plan.directional = directional_versions(comps, set(loop_names), loop_names)
    notes += plan.describe([c.name for c in comps])
    return phase_a, phase_b, init_ops, plan


def _declared(comps: list, deps):
    """``deps`` without the outputs whose FMU declares no dependencies (taken to depend on every input)."""
    def declared(ci: int, out: str) -> tuple[str, ...]:
        return () if comps[ci].itf.output_deps.get(out) is None else deps(ci, out)
    return declared


def _initial(comps: list, deps, phase_a: list[PlanOp], phase_b: list[StepEntry], algorithm: Algorithm
             ) -> list[PlanOp]:
    """Initialisation without loops: the Gauss-Seidel order, for Jacobi too (ordering.py)."""
    from orchestration.master.ordering import initial_operations
    return initial_operations(comps, deps, algorithm, phase_a, phase_b)


def _span(ops: list[PlanOp], members: frozenset, torn: frozenset) -> tuple[int, int]:
    """[first operation touching a loop variable, last one getting a tear output] + 1."""
    touch = [k for k, op in enumerate(ops) if any((op.comp, n) in members for n in op.names)]
    last = [k for k, op in enumerate(ops) if op.kind == "get" and any((op.comp, n) in torn for n in op.names)]
    return touch[0], last[-1] + 1


def _pattern(comps: list, deps, tears: list[tuple[int, str]]) -> np.ndarray:
    """pattern[i, j]: tear i is reached from tear j through the graph with every tear cut."""
    graph = _graph(comps, deps, frozenset(tears))
    full = _graph(comps, deps)
    pat = np.zeros((len(tears), len(tears)), dtype=bool)
    index = {t: i for i, t in enumerate(tears)}
    for j, t in enumerate(tears):
        seen, todo = set(), list(full.get(t, ()))
        while todo:
            n = todo.pop()
            if n in seen:
                continue
            seen.add(n)
            if n in index:
                pat[index[n], j] = True
                continue
            todo.extend(graph.get(n, ()))
    return pat


def _unsolvable(comps: list, found: list) -> list[str]:
    """Loops the solver does not take: a member in a helper process (its gets are fetched with
    its step, so its outputs cannot be re-evaluated) or integrated by the master (model exchange). A member with a step multiple takes part
    at the ticks it steps at and holds its outputs in between (its operations do not run then)."""
    out = []
    for variables, _tears in found:
        members = sorted({c for c, _ in variables})
        names = ", ".join(comps[c].name for c in members)
        for c in members:
            cs = comps[c]
            if cs.isolation == "process" or cs.interface == MODEL_EXCHANGE:
                how = ("runs in a helper process (isolation = \"process\")" if cs.isolation == "process" else
                       "is integrated by the master (model exchange)")
                out.append(f"algebraic loop through {names}: {cs.name} {how}, whose outputs the loop solver does not "
                           f"re-evaluate; run it as an in-process co-simulation FMU, or break the loop with "
                           f"`delay = 1` on one of its connections")
    return out
