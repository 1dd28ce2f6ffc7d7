"""Input extrapolation for Jacobi (``extrapolation = 0 | 1 | 2`` on a connection, default in
``[simulation]``).

In Jacobi, the step from t_k to t_k+1 of a component is taken with its inputs held at the values
its sources had at t_k: a zero-order hold, whose coupling error falls as h. With extrapolation
of order p, the input is set instead to the mean over the step of the polynomial through the
source's last p + 1 communication points, y_k, y_k-1, y_k-2:

    p = 0:  y_k
    p = 1:  (3 y_k - y_k-1) / 2
    p = 2:  (23 y_k - 16 y_k-1 + 5 y_k-2) / 12

(the weights of the Adams-Bashforth formulas: an FMU that integrates its input then makes a
coupling error falling as h^(p+1)). A co-simulation input is constant over a step, so the mean is
the value that integrates like the polynomial. The first ticks use the order their history
allows. The extrapolated values are kept in slots after the layout's own values,
written at the end of phase A (before the row: a recorded input shows the value the FMU is set to
for the step from t_k) and read by phase B's sets.

``check`` refuses extrapolation where it would be wrong or meaningless: in Gauss-Seidel (the
inputs take the outputs of the same point), on a delayed, transformed or algebraic-loop
connection, on components stepping at a multiple of the base step, with ``step_retry``.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from orchestration.master.kinds import OpKind

WEIGHTS = {0: (1.0,), 1: (1.5, -0.5), 2: (23 / 12, -16 / 12, 5 / 12)}


def extrapolation_problems(comps: list, algorithm: str, loop_vars: set, step_retry: bool) -> list[str]:
    """Why the extrapolated connections of ``comps`` cannot be extrapolated ([] when they can)."""
    out = []
    for ci, cs in enumerate(comps):
        for iname, s in cs.inputs.items():
            if not s.extrapolation:
                continue
            where = f"extrapolation = {s.extrapolation} on {comps[s.comp].name}.{s.var} -> {cs.name}.{iname}"
            why = None
            if algorithm != "jacobi":
                why = "applies to algorithm = \"jacobi\" (Gauss-Seidel sets each input from its source at the same point)"
            elif s.kind != "output":
                why = "does not apply to a delayed connection"
            elif s.transform is not None:
                why = "does not apply to a transformed connection (factor, offset, map)"
            elif (ci, iname) in loop_vars:
                why = "does not apply inside an algebraic loop (its inputs are solved at the point)"
            elif cs.step_multiple != 1 or comps[s.comp].step_multiple != 1:
                why = "needs both components at step_multiple = 1"
            elif step_retry:
                why = "is not supported with step_retry = true (the retried half steps are off the grid)"
            if why:
                out.append(f"{where}: {why}")
    return out


class Extrapolation:
    """The slots of the extrapolated inputs and the operations that write them before phase B."""

    def __init__(self, st, layout):
        self.layout = layout
        self.inputs: dict[tuple[int, str], int] = {}     # (component, input) -> its slot
        self.order: dict[tuple[int, str], int] = {}
        self._history: dict[int, tuple[np.ndarray, list[int]]] = {}   # component -> (y_k, y_k-1, y_k-2; ticks seen)
        items = [(ci, iname, s.extrapolation) for ci, cs in enumerate(st.components)
                 for iname, s in cs.inputs.items() if s.extrapolation and s.kind == "output"]
        if not items:
            return
        base = len(layout.ext)
        layout.ext = np.concatenate([layout.ext, np.zeros(len(items))])
        for k, (ci, iname, order) in enumerate(items):
            self.inputs[(ci, iname)] = base + k
            self.order[(ci, iname)] = order

    @property
    def active(self) -> bool:
        return bool(self.inputs)

    def redirect(self, ci: int, names: list[str], src: np.ndarray) -> np.ndarray:
        """The sources of a phase-B set with its extrapolated inputs read from their slots."""
        mine = [(k, self.inputs[(ci, n)]) for k, n in enumerate(names) if (ci, n) in self.inputs]
        if not mine:
            return src
        src = src.copy()
        for k, slot in mine:
            src[k] = slot
        return src

    def operations(self, layout, first_tick: bool) -> list[tuple[int, OpKind, Callable[[float], None]]]:
        """Phase A's operations (after its gets, before the row) that write the slots of each
        component's extrapolated inputs from the sources' values at t_k: the row of tick k then
        shows, for a recorded input, the value its set of the step from t_k gives the FMU. The
        history (y_k, y_k-1, y_k-2) is shared by the operations of tick 0 and of the later ticks."""
        ops: list[tuple[int, OpKind, Callable[[float], None]]] = []
        for ci in sorted({c for c, _n in self.inputs}):
            mine = [(n, slot) for (c, n), slot in self.inputs.items() if c == ci]
            raw = np.array([layout.raw_source(ci, n, first_tick) for n, _s in mine], dtype=np.intp)
            slots = np.array([slot for _n, slot in mine], dtype=np.intp)
            orders = np.array([self.order[(ci, n)] for n, _s in mine])
            order = int(orders.max())
            hist, seen = self._history.setdefault(ci, (np.zeros((order + 1, len(mine))), [0]))
            ops.append((ci, "get", self._writer(raw, slots, orders, order, hist, seen)))
        return ops

    def _writer(self, raw: np.ndarray, slots: np.ndarray, orders: np.ndarray, order: int,
                hist: np.ndarray, seen: list[int]) -> Callable[[float], None]:
        ext = self.layout.ext

        def op(t: float) -> None:
            hist[1:] = hist[:-1].copy()
            hist[0] = ext[raw]
            n = seen[0] = seen[0] + 1
            for p in range(order + 1):
                use = np.minimum(orders, n - 1) == p
                if use.any():
                    ext[slots[use]] = sum(w * hist[j, use] for j, w in enumerate(WEIGHTS[p]))
        return op
