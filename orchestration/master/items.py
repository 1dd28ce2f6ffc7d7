"""An integer output into an Enumeration input (issue 25): the connection is accepted, as
OMSimulator passes the integer, and the value is checked against the enumeration's items at every
set, where a value that is no item stops the run (exit 1, the rows so far kept) naming the
connection, the value, the valid items and the time.

The check reads the position the input's set reads (after the connection's transformation, a
delayed edge's initial value at tick 0); in the C loop it is the plan's ITEMS call
(orchestration/fmi/_fmiplan_other.h), whose stop :meth:`ItemCheck.error` turns into the same
error as the Python closure raises.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from orchestration.errors import SimulationError
from orchestration.fmi.calls import ITEMS, PlanCall


def checked(src_type: str, dst_type: str) -> bool:
    """Whether a connection from ``src_type`` into ``dst_type`` (machine types) is checked at run
    time: a number that is no enumeration into an Enumeration."""
    return dst_type == "Enumeration" and src_type != "Enumeration"


class ItemCheck:
    """The check of one Enumeration input ``comp.var`` driven by ``source``; ``src0`` and ``src1``
    are the positions in ``ext`` its set reads at tick 0 and later."""

    def __init__(self, source: str, comp: str, var: str, type_name: str, items: dict[str, int],
                 ext: np.ndarray, src0: np.ndarray, src1: np.ndarray):
        self.source, self.comp, self.var, self.type_name = source, comp, var, type_name
        self.items = items
        self.values = np.array(sorted(set(items.values())), dtype=np.float64)
        self.ext, self.src0, self.src1 = ext, src0, src1
        self.name = comp    # what a plan call's instance is named by

    def value_error(self, t: float, x: float) -> SimulationError:
        listed = ", ".join(f"{v} {n!r}" for n, v in sorted(self.items.items(), key=lambda kv: kv[1])) or "none"
        shown = f"{int(x)}" if float(x).is_integer() else f"{x!r}"
        return SimulationError(self.comp, t, f"connection {self.source} -> {self.comp}.{self.var}: value {shown} is "
                                             f"not an item of the enumeration {self.type_name} (its items: {listed})",
                               self.var)

    def error(self, t: float, k: int) -> SimulationError:
        """The error of the C loop's stop at tick ``k``."""
        return self.value_error(t, float(self.ext[(self.src0 if k == 0 else self.src1)[0]]))

    def operation(self, first_tick: bool) -> tuple[Callable[[float], None], PlanCall]:
        """The Python closure of the check at that tick, and its plan call."""
        ext, src, values = self.ext, self.src0 if first_tick else self.src1, self.values
        pos = int(src[0])

        def op(t: float) -> None:
            x = ext[pos]
            if not (x == values).any():
                raise self.value_error(t, x)
        return op, PlanCall(ITEMS, 0, "Float64", 0, 0, n=len(values), src=src, buf=values, hold_gil=False, inst=self,
                            call=f"the item check of {self.comp}.{self.var}")


def item_checks(layout, ci: int, names: list[str]) -> list[ItemCheck]:
    """The checks of component ``ci``'s inputs ``names`` that an integer output drives into an
    Enumeration (none in most runs)."""
    comps = layout.comps
    cs = comps[ci]
    out = []
    for nm in names:
        s = cs.inputs.get(nm)
        if s is None or s.kind not in ("output", "delayed"):
            continue      # a fixed value was checked against the items by `check`
        dv, sv = cs.itf.variables[nm], comps[s.comp].itf.variables[s.var]
        if not checked(sv.machine_type, dv.machine_type):
            continue
        out.append(ItemCheck(f"{comps[s.comp].name}.{s.var}", cs.name, nm, dv.declared_type or "Enumeration",
                             cs.itf.items(dv) or {}, layout.ext, layout.sources(ci, [nm], True),
                             layout.sources(ci, [nm], False)))
    return out
