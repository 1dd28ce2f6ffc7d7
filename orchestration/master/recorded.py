"""What a run records: the ``[output]`` table resolved against the components' interfaces
(moved verbatim out of ``structure.py``, which had reached the house's 600-line limit), and the
short listing of available names every "unknown X" problem ends with."""

from __future__ import annotations

import re

from orchestration.fmi.describe import MODEL_EXCHANGE
from orchestration.master.scenario import Scenario, split_ref
from orchestration.master.values import EXCHANGED, model_exchange_strings, not_exchanged as _not_exchanged
from orchestration.master.values import type_name as _type_name

_INDEX = re.compile(r"\[[0-9]+\]$")


def avail(names: list[str], limit: int = 40) -> str:
    if not names:
        return "(none)"
    s = ", ".join(names[:limit])
    return s + (f", ... ({len(names)} in all)" if len(names) > limit else "")


def resolve_recorded(scen: Scenario, comps: list, idx: dict[str, int],
                     problems: list[str], notes: list[str], strings: list[tuple[int, str]]) -> list[tuple[int, str]]:
    """[output].variables -> (component index, output variable) over ``comps`` (the
    structure's CompStructures); default: every output the
    execution can record (the others are named in a note). String outputs listed there go to
    ``strings`` (recorded in run.json as the times their text changes)."""
    names = list(scen.components)
    recorded: list[tuple[int, str]] = []
    if scen.output_variables is None:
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
    for ref in scen.output_variables:
        cname, vname = split_ref(ref)
        if cname not in scen.components:
            problems.append(f"[output].variables: unknown component {cname!r}; components: {avail(names)}")
            continue
        if cname not in idx:
            continue
        cs = comps[idx[cname]]
        scal = cs.itf.port(vname)
        if scal is None or any(v.causality != "output" for v in scal):
            problems.append(f"[output].variables: {cname} has no output {vname!r}; its outputs: "
                            f"{avail(cs.itf.port_names('output'))}")
            continue
        if all(v.machine_type == "String" for v in scal) and cs.interface != MODEL_EXCHANGE:
            strings += [(idx[cname], v.name) for v in scal if (idx[cname], v.name) not in strings]
            continue
        bad = [v for v in scal if v.machine_type not in EXCHANGED]
        if bad and bad[0].machine_type == "String" and cs.interface == MODEL_EXCHANGE:
            problems.append(f"[output].variables: {cname}.{bad[0].name} is String: {model_exchange_strings(cname)}")
            continue
        if bad:
            problems.append(f"[output].variables: {cname}.{bad[0].name} is {_type_name(bad[0])}: {_not_exchanged(bad[0])}")
            continue
        recorded += [(idx[cname], v.name) for v in scal if (idx[cname], v.name) not in recorded]
    return recorded


def plot_problems(scen: Scenario, comps: list, recorded: list[tuple[int, str]]) -> list[str]:
    """[output].plot may name recorded outputs only (a whole vector or one element). A port of a
    component whose FMU could not be read (reported already: missing, broken) is not checked: it
    would be called "not recorded" only because its FMU is missing."""
    ports = {f"{comps[ci].name}.{_INDEX.sub('', v)}" for ci, v in recorded}
    rec_ports = ports | {f"{comps[ci].name}.{v}" for ci, v in recorded}
    read = {cs.name for cs in comps}
    unread = {n for n in scen.components if n not in read}
    return [f"[output].plot: {ref!r} is not a recorded output; recorded: {avail(sorted(ports))}"
            for ref in scen.plot or [] if ref not in rec_ports and ref.split(".", 1)[0] not in unread]
