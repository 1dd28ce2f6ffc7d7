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
allows. The extrapolated values are kept in slots after the layout's own values.

``check`` refuses extrapolation where it would be wrong or meaningless: in Gauss-Seidel (the
inputs take the outputs of the same point), on a delayed, transformed or algebraic-loop
connection, on components stepping at a multiple of the base step, with ``step_retry``.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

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
        self._history: dict[tuple, tuple[np.ndarray, list[int]]] = {}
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

    def redirect(self, ci: int, names: list[str], src: np.ndarray
                 ) -> tuple[np.ndarray, Callable[[Callable], Callable] | None]:
        """The sources of a phase-B set with its extrapolated inputs read from their slots, and
        the wrapper that writes those slots before the set (None when none is extrapolated)."""
        mine = [(k, self.inputs[(ci, n)], self.order[(ci, n)]) for k, n in enumerate(names) if (ci, n) in self.inputs]
        if not mine:
            return src, None
        src = src.copy()
        raw = np.array([src[k] for k, _slot, _o in mine], dtype=np.intp)
        slots = np.array([slot for _k, slot, _o in mine], dtype=np.intp)
        for k, slot, _o in mine:
            src[k] = slot
        order = max(o for _k, _s, o in mine)
        orders = np.array([o for _k, _s, o in mine])
        # y_k, y_k-1, y_k-2 of each source, shared by the set of tick 0 and that of the later ticks
        hist, seen = self._history.setdefault((ci, tuple(names)), (np.zeros((order + 1, len(mine))), [0]))
        ext = self.layout.ext

        def wrap(setter: Callable[[float], None]) -> Callable[[float], None]:
            def op(t: float) -> None:
                hist[1:] = hist[:-1].copy()
                hist[0] = ext[raw]
                n = seen[0] = seen[0] + 1
                for p in range(order + 1):
                    use = np.minimum(orders, n - 1) == p
                    if use.any():
                        ext[slots[use]] = sum(w * hist[j, use] for j, w in enumerate(WEIGHTS[p]))
                setter(t)
            return op
        return src, wrap
