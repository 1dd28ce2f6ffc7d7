"""Step rejection and retry (``[simulation].step_retry = true``).

Before phase B of every tick, each component's state is saved (``fmi2GetFMUstate`` /
``fmi3GetFMUState`` into one state kept per instance; a block's ``get_state`` with ``--no-fmi``).
When a doStep returns Discard (:class:`~orchestration.errors.StepDiscarded`), every component
is set back to its state at t (the communication point of the step: FMI allows that with
``noSetFMUStatePriorToCurrentPoint``, which speaks of points *before* it), and the step is taken
as two halves with a communication point between them (phase A at t + h/2: the inputs follow the
outputs there, the loops are solved there); a half that is refused again is halved again, down to
``min_step``, below which the run fails naming the component and the time. The next tick takes
the nominal step again. Rows stay on the scenario's grid: the points in between are not recorded.
Every retry is kept (run.json's ``coupling.retries``) and said on stderr (the first few).

``check`` refuses ``step_retry`` where some component cannot save its state (the rollback needs
every one: each has stepped to t + h or been refused by then), runs in a helper process, is
integrated by the master (model exchange) or steps at a multiple of the base step.
"""
from __future__ import annotations

import ctypes
import math
import sys
import time as _time
from pathlib import Path
from typing import Any, Callable

from orchestration.errors import SimulationError, StepDiscarded
from orchestration.fmi.describe import MODEL_EXCHANGE

#: Retries said on stderr; the others are counted there and all are in run.json.
SHOWN = 5


def retry_problems(comps: list) -> list[str]:
    """Why ``step_retry = true`` cannot be honoured for these components ([] when it can)."""
    out = []
    for cs in comps:
        where = f"[simulation].step_retry: {cs.name}"
        if not cs.itf.can_get_set_state:
            src = "its block" if cs.itf.fmi_version == "python" else Path(cs.itf.source).name
            out.append(f"{where} cannot be rolled back ({src} declares no FMU state get/set, "
                       f"canGetAndSetFMUstate=\"false\"): every component is rolled back on a Discard")
        elif cs.interface == MODEL_EXCHANGE or cs.isolation == "process" or cs.step_multiple != 1:
            why = ("is integrated by the master (model exchange)" if cs.interface == MODEL_EXCHANGE else
                   "runs in a helper process" if cs.isolation == "process" else
                   f"has step_multiple = {cs.step_multiple}")
            out.append(f"{where} {why}, which step retry does not support")
    return out


class _FmuState:
    """One FMU instance's saved state, overwritten at every save (FMI 2.0 / 3.0 raw functions)."""

    def __init__(self, inst: Any):
        self.inst = inst
        p = "fmi3" if inst.fmi3 else "fmi2"
        state = "FMUState" if inst.fmi3 else "FMUstate"
        self.get, self.set = inst._f[f"{p}Get{state}"], inst._f[f"{p}Set{state}"]
        self.free = inst._f.get(f"{p}Free{state}")
        self.calls = (f"{p}Get{state}", f"{p}Set{state}")
        self.state = ctypes.c_void_p()

    def save(self, t: float) -> None:
        self.inst.check(self.get(self.inst.c, ctypes.byref(self.state)), self.calls[0], t)

    def restore(self, t: float) -> None:
        self.inst.check(self.set(self.inst.c, self.state), self.calls[1], t)
        for last in getattr(self.inst, "set_caches", ()):   # it holds its inputs of then: the next sets must be made
            last[0] = None

    def release(self) -> None:
        if self.state.value and self.free is not None and not self.inst.fatal:
            self.free(self.inst.c, ctypes.byref(self.state))


class _BlockState:
    """A block's Python class (--no-fmi): its STATE attributes, its clock and its inputs."""

    def __init__(self, comp: Any):
        self.comp = comp
        self.saved: Any = None

    def save(self, t: float) -> None:
        c = self.comp
        self.saved = (c.block.get_state(), c.t, c.u.copy())

    def restore(self, t: float) -> None:
        c = self.comp
        state, c.t, u = self.saved
        c.block.set_state(state)
        c.u[:] = u
        c._y = None

    def release(self) -> None:
        pass


def release_states(slots: list) -> None:
    """Free every saved state, whatever one of them raises (a release must not hide the run's own error)."""
    for s in slots:
        try:
            s.release()
        except Exception:  # noqa: BLE001 - releasing must not hide the run's own error
            pass


class Retrier:
    """Phase B with rollback and halving, for the Python loop's spans (``span_retry``)."""

    def __init__(self, adapters: list, names: list[str], min_step: float):
        self.slots = [_FmuState(a) if hasattr(a, "_f") else _BlockState(a) for a in adapters]
        self.names = names
        self.min_step = min_step
        self.retries: list[dict] = []

    def phase_b(self, t: float, dt: float, pa: list, pb: list) -> None:
        """Phase B from t over dt: set, step; on a Discard roll back and take two halves."""
        for s in self.slots:
            s.save(t)
        try:
            for setter, step in pb:
                if setter is not None:
                    setter(t)
                step(t, dt)
        except StepDiscarded as exc:
            half = dt / 2
            if half < self.min_step:
                raise SimulationError(exc.component, t, f"doStep over {dt:g} s returned Discard ({exc.message}), and "
                                      f"half of it is below min_step = {self.min_step:g} s") from None
            for s in self.slots:
                s.restore(t)
            self._note(exc.component, t, dt, half)
            self.phase_b(t, half, pa, pb)
            mid = t + half
            for op in pa:
                op(mid)
            self.phase_b(mid, half, pa, pb)

    def _note(self, component: str, t: float, dt: float, half: float) -> None:
        self.retries.append({"component": component, "time": t, "step": dt, "retried_with": half})
        n = len(self.retries)
        if n <= SHOWN:
            more = "; later retries are counted in run.json" if n == SHOWN else ""
            print(f"note: {component} discarded its step at t = {t:.6g} s (h = {dt:g} s): rolled back, retried "
                  f"as two steps of {half:g} s{more}", file=sys.stderr)

    def release(self) -> None:
        release_states(self.slots)

    def summary(self) -> dict:
        return {"count": len(self.retries), "retries": self.retries}


def span_retry(retrier: Retrier) -> Callable:
    """A span function like :func:`~orchestration.master.spans.span` whose phase B retries."""
    def spans(k, k_end, pa, pb, ctx, wall_end=math.inf):
        t0, h, _n, ext, outs, nonfinite, rec, every, rec_pos, prev_dst, prev_src, at = ctx
        clock = _time.perf_counter
        try:
            for k in range(k, k_end):
                t = t0 + k * h
                for op in pa:
                    op(t)
                if not math.isfinite(outs.sum()):
                    err = nonfinite(t)
                    if err is not None:
                        raise err
                if k % every == 0:
                    rec(k, t, ext[rec_pos])
                retrier.phase_b(t, h, pa, pb)
                if prev_dst is not None:
                    ext[prev_dst] = ext[prev_src]
                if clock() > wall_end:
                    return k + 1
        except BaseException:
            at[0] = k
            raise
        return k_end
    return spans
