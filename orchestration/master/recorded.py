"""What a run records: the ``[output]`` table resolved against the components' interfaces
(moved verbatim out of ``structure.py``, which had reached the house's 600-line limit), and the
short listing of available names every "unknown X" problem ends with."""

from __future__ import annotations

import re
from typing import Callable

import numpy as np

from orchestration.errors import closest
from orchestration.fmi.calls import COPY, PlanCall
from orchestration.fmi.describe import MODEL_EXCHANGE
from orchestration.master.kinds import OpKind
from orchestration.master.scenario import Scenario, split_ref
from orchestration.master.values import EXCHANGED, model_exchange_strings, not_exchanged as _not_exchanged
from orchestration.master.values import type_name as _type_name

_INDEX = re.compile(r"\[[0-9]+\]$")


def avail(names: list[str], limit: int = 40) -> str:
    if not names:
        return "(none)"
    s = ", ".join(names[:limit])
    return s + (f", ... ({len(names)} in all)" if len(names) > limit else "")


#: Causalities a run can record besides outputs: got from the FMU at every tick (locals,
#: parameters: their values as set), or, for a connected input, the value the master sets.
RECORDABLE = ("output", "local", "input", "parameter", "calculatedParameter", "structuralParameter")


def resolve_recorded(scen: Scenario, comps: list, idx: dict[str, int],
                     problems: list[str], notes: list[str], strings: list[tuple[int, str]]) -> list[tuple[int, str]]:
    """[output].variables (and ``--record``) -> (component index, variable) over ``comps`` (the
    structure's CompStructures); default: every output the execution can record (the others are
    named in a note), and the ``--record`` ones. Any variable of a RECORDABLE causality can be
    listed; String outputs listed go to ``strings`` (recorded in run.json as the times their text
    changes)."""
    recorded: list[tuple[int, str]] = []
    if scen.output_variables is None:
        recorded = _default_outputs(comps, notes)
    refs = [(r, "[output].variables") for r in scen.output_variables or []] + [(r, "--record") for r in scen.record]
    for ref, where in refs:
        cname, vname = split_ref(ref)
        if cname not in scen.components:
            close = closest(cname, scen.components)
            hint = f" (did you mean {' or '.join(repr(c) for c in close)}?)" if close else ""
            problems.append(f"{where}: unknown component {cname!r}{hint}; components: {avail(list(scen.components))}")
            continue
        if cname not in idx:
            continue
        i = idx[cname]
        scal = _variables(comps[i], cname, vname, problems, where)
        if scal is None:
            continue
        if all(v.machine_type == "String" for v in scal) and scal[0].causality == "output" \
                and comps[i].interface != MODEL_EXCHANGE:
            strings += [(i, v.name) for v in scal if (i, v.name) not in strings]
            continue
        problem = _type_problem(comps[i], cname, scal, where)
        if problem:
            problems.append(problem)
            continue
        recorded += [(i, v.name) for v in scal if (i, v.name) not in recorded]
    return recorded


def _default_outputs(comps: list, notes: list[str]) -> list[tuple[int, str]]:
    recorded: list[tuple[int, str]] = []
    for i, cs in enumerate(comps):
        outs = cs.itf.of("output")
        recorded += [(i, v.name) for v in outs if v.machine_type in EXCHANGED]
        left = [f"{v.name} ({_type_name(v)})" for v in outs if v.machine_type not in EXCHANGED]
        if left:
            why = ("a model-exchange component's String outputs are not exchanged" if cs.interface == MODEL_EXCHANGE
                   else "a String output listed in [output].variables is recorded in run.json")
            notes.append(f"{cs.name}: output{'s' if len(left) > 1 else ''} not recorded: {avail(left, 12)} "
                         f"(only numbers are recorded by default; {why})")
    return recorded


def _variables(cs, cname: str, vname: str, problems: list[str], where: str):
    """The scalars ``vname`` names in component ``cs`` (a variable, a vector or array, one
    element), or None with the problem (the closest names it has, and its outputs)."""
    scal = cs.itf.port(vname)
    if scal is not None and all(v.causality in RECORDABLE for v in scal):
        return scal
    if scal is not None and scal[0].causality == "independent":
        problems.append(f"{where}: {cname}.{vname} is the independent variable: time is the first "
                        f"column of every result")
        return None
    if scal is not None:
        problems.append(f"{where}: {cname}.{vname} is of causality {scal[0].causality!r}, which is "
                        f"not recorded (recorded: {', '.join(RECORDABLE)})")
        return None
    names = [n for c in RECORDABLE for n in cs.itf.port_names(c)]
    names += [v.name for v in cs.itf.variables.values() if v.causality in RECORDABLE and v.name not in names]
    close = closest(vname, names)
    hint = f" (did you mean {' or '.join(repr(c) for c in close)}?)" if close else ""
    problems.append(f"{where}: {cname} has no variable {vname!r}{hint}; its outputs: "
                    f"{avail(cs.itf.port_names('output'))}")
    return None


def _type_problem(cs, cname: str, scal, where: str) -> str | None:
    bad = [v for v in scal if v.machine_type not in EXCHANGED]
    if not bad:
        return None
    v = bad[0]
    if v.machine_type == "String" and cs.interface == MODEL_EXCHANGE:
        return f"{where}: {cname}.{v.name} is String: {model_exchange_strings(cname)}"
    if v.machine_type == "String":
        return (f"{where}: {cname}.{v.name} is a String {v.causality}: only String outputs are "
                f"recorded (in run.json)")
    return f"{where}: {cname}.{v.name} is {_type_name(v)}: {_not_exchanged(v)}"


def plot_problems(scen: Scenario, comps: list, recorded: list[tuple[int, str]]) -> list[str]:
    """[output].plot may name recorded variables only (a whole vector or one element). A port of a
    component whose FMU could not be read (reported already: missing, broken) is not checked: it
    would be called "not recorded" only because its FMU is missing."""
    ports = {f"{comps[ci].name}.{_INDEX.sub('', v)}" for ci, v in recorded}
    rec_ports = ports | {f"{comps[ci].name}.{v}" for ci, v in recorded}
    read = {cs.name for cs in comps}
    unread = {n for n in scen.components if n not in read}
    return [f"[output].plot: {ref!r} is not a recorded output; recorded: {avail(sorted(ports))}"
            for ref in scen.plot or [] if ref not in rec_ports and ref.split(".", 1)[0] not in unread]


# ============================================================================================
# in the loop: the recorded values that are no output got each tick
# ============================================================================================
class ExtraRecords:
    """Slots of ``ext`` (from ``base`` on) for the recorded variables that are no output the loop
    gets anyway, and the operations that fill them at the end of phase A, before the row.

    * a connected input: the value the master sets at that tick, copied (or transformed, as its
      connection transforms it) from the position its set reads; at the input's step multiple, so
      a slow component's input shows the value it holds; an extrapolated input (Jacobi) its
      extrapolated value, the one its FMU is set to for the step from that tick;
    * every other variable (a local, a parameter, an unconnected input): got from the FMU (an FMI
      3 array whole, as every batch gets it).

    A run that records none has no slot and no operation: its loop is the one it always had."""

    def __init__(self, st, pos: dict[tuple[int, str], int], base: int):
        self.pos: dict[tuple[int, str], int] = {}
        self.echoes: list[tuple[int, str, int]] = []        # (component, input, slot)
        self.gets: list[tuple[int, list[str], int]] = []    # (component, names, first slot)
        k = base
        wanted: dict[int, list[str]] = {}
        for ci, var in st.recorded:
            if (ci, var) in pos or (ci, var) in self.pos:
                continue
            cs = st.components[ci]
            v = cs.itf.variables[var]
            if v.causality == "input" and var in cs.inputs:
                self.echoes.append((ci, var, k))
                self.pos[(ci, var)] = k
                k += 1
                continue
            names = wanted.setdefault(ci, [])
            names += [n for n in (cs.itf.arrays[v.parent] if v.parent else [var]) if n not in names]
        for ci, names in wanted.items():
            self.gets.append((ci, names, k))
            for n in names:
                self.pos.setdefault((ci, n), k)
                k += 1
        self.size = k - base

    def operations(self, layout, adapters, first_tick: bool, extrapolated: dict | None = None
                   ) -> list[tuple[int, OpKind, Callable[[float], None]]]:
        """Phase A's last operations: (component, "get", op) of each echo and each get.
        ``extrapolated``: (component, input) -> the slot of its extrapolated value (Jacobi's input
        extrapolation, master/extrapolate.py, written before these): such an input echoes it."""
        ext_slots = extrapolated or {}
        ops: list[tuple[int, OpKind, Callable[[float], None]]] = [
            (ci, "get", self._echo(layout, ci, var, slot, first_tick, ext_slots.get((ci, var))))
            for ci, var, slot in self.echoes]
        ops += [(ci, "get", adapters[ci].make_get(names, layout.ext, lo, lo + len(names)))
                for ci, names, lo in self.gets]
        return ops

    @staticmethod
    def _echo(layout, ci: int, var: str, slot: int, first_tick: bool, extrapolated: int | None = None
              ) -> Callable[[float], None]:
        """The copy of what input ``var`` is set from into its recorded slot: the source read as
        the set reads it (a transformed connection transformed, a delayed edge's initial value at
        tick 0 as given), with the C loop's plan of the same calls. The plan of an input with a
        transformation has both calls, each without a source at the ticks it does not run (the C
        loop pairs tick 0's calls with the later ticks' one by one)."""
        ext = layout.ext
        raw = np.array([layout.raw_source(ci, var, first_tick) if extrapolated is None else extrapolated],
                       dtype=np.intp)
        dst = np.array([slot], dtype=np.intp)
        tr = layout.transform_of(ci, var, first_tick)
        call = f"the recorded value of input {layout.comps[ci].name}.{var}"
        copy_call = PlanCall(COPY, 0, "Float64", 0, 0, n=1, src=raw if tr is None else None, dst=dst, hold_gil=False,
                             call=call)
        if tr is None:
            def copy(t: float) -> None:
                ext[dst] = ext[raw]
            op = copy
        else:
            def transformed(t: float) -> None:
                ext[dst] = tr.apply(ext[raw])
            op = transformed
        plan = [copy_call]
        any_tr = layout.transform_of(ci, var, False) or tr
        if any_tr is not None:
            plan.append(layout.transform_call(any_tr, raw if tr is not None else None, dst, call))
        op.plan = plan  # type: ignore[attr-defined]  # an operation carries its plan
        return op


def block_get(cs, u: np.ndarray, in_pos: dict[str, int], names: list[str], ext: np.ndarray,
              lo: int) -> Callable[[float], None]:
    """The no-FMI get of recorded inputs the master does not set (the block's held value) and
    parameters (their values as set), into ``ext[lo:]``, as an FMU's get returns them."""
    set_values = {var.name: v for var, v in cs.params}
    fixed = {n: float(set_values.get(n, cs.itf.variables[n].start)) for n in names if n not in in_pos}

    def op(t: float) -> None:
        for j, n in enumerate(names):
            ext[lo + j] = u[in_pos[n]] if n in in_pos else fixed[n]
    return op
