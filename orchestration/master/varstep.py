"""The error-controlled communication step (``[simulation].variable_step = true``).

The scenario's ``step`` h stays the grid of the results and is the first communication step;
the master then chooses its own communication points T (off the grid), the last step clipped to
land on the stop time. Two estimates of the local error of a step H from T, on every output the
master gets (``ext[:n_out]``), weighted like the loops' tolerance, ``tol * (1 + |y_i|)``:

- ``step_error = "doubling"`` (the default where every component can save and restore its state):
  every state is saved at T; one step H and phase A at T + H give y1; every state is set back to
  T and two steps H/2 (phase A at T + H/2, loops solved there) give y2. err = max_i |y2_i - y1_i|
  / (tol (1 + |y2_i|)). err <= 1 keeps the two halves; else the states go back to T and H is
  retried smaller. A Discard is a rejection too (H halved), as with ``step_retry``.
- ``step_error = "residual"`` (components that cannot roll back): each step is taken once; after
  phase A at T + H, each value an input held over the step (a connection's source; not the links
  inside a model-exchange group, integrated together) is compared with its linear extrapolation
  from the two previous points, d_i = y_i(T + H) - P_i(T + H), and e_i = |d_i| H / (H + H_prev) (the curvature term of
  the output over the step, what a held input misses). A step is never rejected: the estimate
  sets the next step only.

The local error of a coupled step with inputs held falls as H^2, so the next step is
H * clamp(0.9 err^(-1/2), 0.2, 5), bounded by [min_step, max_step]. A step that reaches min_step
with err > 1 is accepted (counted, said on stderr once, in run.json): a discontinuity (a source's
step) would otherwise end every run that meets one.

Rows at the grid points t_k = t0 + k h are interpolated linearly between the accepted points
around them (the values themselves where a point is on the grid, the stop time always); discrete
and non-Real columns hold the value of the point before. Observers see (k, t_k, row) in order.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from orchestration.errors import SimulationError, StepDiscarded
from orchestration.fmi.describe import MODEL_EXCHANGE
from orchestration.master.coupling import Coupling
from orchestration.master.retry import _BlockState, _FmuState, release_states

GROW, SHRINK, SAFETY = 5.0, 0.2, 0.9
MAX_STEP_FACTOR = 10          # the default max_step, in base steps


def step_error(comps: list, settings: Coupling) -> str:
    """The estimate a run takes: the one asked for, else doubling where every component can roll back."""
    if settings.step_error is not None:
        return settings.step_error
    return "doubling" if all(cs.itf.can_get_set_state for cs in comps) else "residual"


def varstep_problems(comps: list, settings: Coupling, algorithm: str) -> list[str]:
    """Why ``variable_step = true`` cannot run these components ([] when it can)."""
    if not settings.variable_step:
        return []
    w = "[simulation].variable_step"
    mode = step_error(comps, settings)
    out = [f"{w}: step_retry = true too; the variable step retries a Discard-ed step itself (doubling), "
           f"drop step_retry"] if settings.step_retry else []
    for cs in comps:
        src = "its block" if cs.itf.fmi_version == "python" else Path(cs.itf.source).name
        why = None
        if cs.isolation == "process":
            why = "runs in a helper process (isolation = \"process\"), which the variable step does not support"
        elif cs.step_multiple != 1:
            why = f"has step_multiple = {cs.step_multiple}; every component takes the master's step"
        elif cs.interface != MODEL_EXCHANGE and not cs.itf.can_handle_variable_step:
            why = (f"cannot take a variable step ({src} declares canHandleVariableCommunicationStepSize=\"false\" "
                   f"or does not declare it)")
        elif mode == "doubling" and cs.interface == MODEL_EXCHANGE:
            why = "is integrated by the master (model exchange), whose solver is not rolled back: use step_error = \"residual\""
        elif mode == "doubling" and not cs.itf.can_get_set_state:
            why = (f"cannot be rolled back ({src} declares canGetAndSetFMUstate=\"false\"), which step_error = "
                   f"\"doubling\" needs: use step_error = \"residual\"")
        if why:
            out.append(f"{w}: {cs.name} {why}")
        for iname, s in cs.inputs.items():
            conn = f"{comps[s.comp].name}.{s.var} -> {cs.name}.{iname}"
            if s.kind != "output":
                out.append(f"{w}: the delayed connection {conn} is not supported (its delay is one base step)")
            elif s.extrapolation:
                out.append(f"{w}: extrapolation = {s.extrapolation} on {conn} is not supported (its weights are "
                           f"for equal steps)")
    return out


def describe(comps: list, settings: Coupling) -> str:
    """What ``check`` says about the step control."""
    h = settings.base_step
    mode = step_error(comps, settings)
    lo = settings.min_step or h / 1024
    hi = settings.max_step or MAX_STEP_FACTOR * h
    how = ("step doubling (every component rolled back), a step rejected above the tolerance" if mode == "doubling"
           else "the outputs' extrapolation residual (no rollback: the estimate sets the next step only)")
    return (f"variable communication step: error by {how}; tolerance {settings.step_tolerance:g} per step, "
            f"step in [{lo:g}, {hi:g}] s, first {h:g} s; rows interpolated on the {h:g} s grid")


def held(st: Any, layout: Any) -> np.ndarray:
    """Positions in ext of the outputs that some input holds over a step: every connection's
    source but those of a model-exchange group's links (integrated together, never held)."""
    inside = {(ci, name) for g in st.me_groups for ci, name, _sc, _sv in g.links}
    pos = {layout.pos[(s.comp, s.var)] for ci, cs in enumerate(st.components) for name, s in cs.inputs.items()
           if s.kind == "output" and (ci, name) not in inside and (s.comp, s.var) in layout.pos}
    return np.array(sorted(pos), dtype=np.intp)


def continuous(st: Any) -> np.ndarray:
    """For each recorded column: interpolated (a continuous Real), else held."""
    out = []
    for ci, var in st.recorded:
        vs = st.components[ci].itf.port(var) or []
        out.append(all(v.type == "Real" and v.variability == "continuous" for v in vs))
    return np.array(out, dtype=bool)


class VariableStep:
    """The communication points of a run and its rows on the grid (the Python loop's ticks)."""

    def __init__(self, run: Any):
        st, c = run.st, run.st.scenario.coupling
        self.h = run.h
        self.mode = step_error(st.components, c)
        self.tol = c.step_tolerance
        self.min_step = c.min_step or run.h / 1024
        self.max_step = c.max_step or MAX_STEP_FACTOR * run.h
        self.slots = ([_FmuState(a) if hasattr(a, "_f") else _BlockState(a) for a in run.adapters]
                      if self.mode == "doubling" else [])
        self.smooth = continuous(st)
        self.held = held(st, run.layout)    # residual: the values compared
        self.steps: list[float] = []       # accepted steps
        self.rejected = 0
        self.rounds = 0                     # phase B rounds (doSteps of every component), trial ones too
        self.unmet = 0                      # steps accepted at min_step above the tolerance
        self.discards = 0
        self.hist: list[tuple[float, np.ndarray]] = []   # residual: the last two points' outputs
        self.recs: list = []                # the recording observers (the last row is each one's)

    # ------------------------------------------------------------------ one step and its estimate
    def _advance(self, t: float, t_next: float, pa: list, pb: list, ctx: Any) -> None:
        """Phase B from t to t_next, then phase A at t_next (with the NaN/Inf check)."""
        dt = t_next - t
        self.rounds += 1
        for setter, step in pb:
            if setter is not None:
                setter(t)
            step(t, dt)
        for op in pa:
            op(t_next)
        if not math.isfinite(ctx.outs.sum()):
            err = ctx.nonfinite(t_next)
            if err is not None:
                raise err

    def _error(self, y: np.ndarray, ref: np.ndarray) -> float:
        if not len(y):
            return 0.0
        return float(np.max(np.abs(y - ref) / (self.tol * (1.0 + np.abs(y)))))

    def _next(self, h: float, err: float) -> float:
        fac = GROW if err <= 0 else min(GROW, max(SHRINK, SAFETY * err ** -0.5))
        return min(self.max_step, max(self.min_step, h * fac))

    def doubling(self, t: float, h: float, last: bool, pa: list, pb: list, ctx: Any) -> tuple[list, float]:
        """Accepted points after t ([(time, row)]) and the next step; rolls back and retries."""
        ext, outs = ctx.ext, ctx.outs
        for s in self.slots:
            s.save(t)
        saved = ext.copy()
        while True:
            t_end = ctx.t0 + ctx.n * ctx.h if last else t + h
            mid = t + h / 2
            try:
                self._advance(t, t_end, pa, pb, ctx)
                y1 = outs.copy()
                self._restore(t, saved, ext)
                self._advance(t, mid, pa, pb, ctx)
                row_mid = ext[ctx.rec_pos].copy()
                self._advance(mid, t_end, pa, pb, ctx)
                err = self._error(outs, y1)
            except StepDiscarded as exc:
                self._discarded(exc, t, h)
                self._restore(t, saved, ext)
                h, last = max(self.min_step, h / 2), False
                continue
            if err <= 1 or h <= self.min_step:
                self.unmet += err > 1
                if err > 1 and self.unmet == 1:
                    print(f"note: the variable step is at min_step = {self.min_step:g} s at t = {t:.6g} s with the "
                          f"error estimate {err:.3g} times the tolerance: accepted; such steps are counted in "
                          f"run.json (coupling.variable_step.unmet_at_min_step)", file=sys.stderr)
                self.steps.append(t_end - t)
                return [(mid, row_mid), (t_end, ext[ctx.rec_pos].copy())], self._next(h, err)
            self.rejected += 1
            self._restore(t, saved, ext)
            h, last = max(self.min_step, h * max(SHRINK, SAFETY * err ** -0.5)), False

    def _restore(self, t: float, saved: np.ndarray, ext: np.ndarray) -> None:
        for s in self.slots:
            s.restore(t)
        ext[:] = saved

    def _discarded(self, exc: StepDiscarded, t: float, h: float) -> None:
        if h <= self.min_step:
            raise SimulationError(exc.component, t, f"doStep over {h:g} s or its half returned Discard "
                                  f"({exc.message}) at the variable step's min_step = {self.min_step:g} s") from None
        self.discards += 1
        self.rejected += 1

    def residual(self, t: float, h: float, last: bool, pa: list, pb: list, ctx: Any) -> tuple[list, float]:
        """One step (never rejected) and the next step from the outputs' extrapolation residual."""
        t_end = ctx.t0 + ctx.n * ctx.h if last else t + h
        if not self.hist:
            self.hist.append((t, ctx.ext[self.held]))
        self._advance(t, t_end, pa, pb, ctx)
        y = ctx.ext[self.held]
        h_next = h
        if len(self.hist) == 2:
            (ta, ya), (tb, yb) = self.hist
            pred = yb + (t_end - tb) * (yb - ya) / (tb - ta)
            scale = (t_end - tb) / (t_end - ta)
            h_next = self._next(h, self._error(y, y - scale * (y - pred)))
        self.hist = [self.hist[-1], (t_end, y)]
        self.steps.append(t_end - t)
        return [(t_end, ctx.ext[ctx.rec_pos].copy())], h_next

    # ------------------------------------------------------------------ the run
    def run(self, pa0: list, pa: list, pb: list, ctx: Any, hooks: list, recs: list) -> None:
        """Tick 0's phase A and row, the variable steps with their rows on the grid, the last row."""
        t0, h, n, ext, rec, at = ctx.t0, ctx.h, ctx.n, ctx.ext, ctx.rec, ctx.at
        at[0] = 0
        for op in pa0:
            op(t0)
        if not math.isfinite(ctx.outs.sum()):
            err = ctx.nonfinite(t0)
            if err is not None:
                raise err
        rec(0, t0, ext[ctx.rec_pos])
        t_stop, t, step, k = t0 + n * h, t0, h, 1
        before = (t0, ext[ctx.rec_pos].copy())
        self.recs = recs
        take = self.doubling if self.mode == "doubling" else self.residual
        while k <= n:
            step = min(step, t_stop - t)
            last = t + step >= t_stop or t_stop - (t + step) < 1e-9 * step
            if not last and t_stop - (t + step) < 0.01 * step:
                step = (t_stop - t) / 2
            points, step = take(t, step, last, pa, pb, ctx)
            for p in points:
                k = self._rows(k, before, p, ctx)
                before = p
            t = points[-1][0]
            at[0] = k - 1
            for hook in hooks:
                stop = hook(k - 1, t)
                if stop is not None:
                    raise stop
        at[0] = n

    def _rows(self, k: int, a: tuple, b: tuple, ctx: Any) -> int:
        """The grid rows k, k+1, ... in (a's time, b's time]; returns the next row's tick."""
        (ta, ra), (tb, rb) = a, b
        while k <= ctx.n:
            tk = ctx.t0 + k * ctx.h
            if tk > tb:
                break
            if k % ctx.every == 0 or k == ctx.n:
                if tk >= tb:
                    row = rb
                else:
                    w = (tk - ta) / (tb - ta)
                    row = np.where(self.smooth, ra + w * (rb - ra), ra)
                if k < ctx.n:
                    ctx.rec(k, tk, row)
                else:                     # the last row: every recording observer's, as the fixed loop's
                    for o in self.recs:
                        o.on_record(k, tk, row)
            k += 1
        return k

    def release(self) -> None:
        release_states(self.slots)

    def summary(self) -> dict:
        s = np.array(self.steps) if self.steps else np.zeros(1)
        return {"step_error": self.mode, "tolerance": self.tol, "min_step": self.min_step, "max_step": self.max_step,
                "accepted": len(self.steps), "rejected": self.rejected, "discards": self.discards,
                "step_rounds": self.rounds, "smallest_step": float(s.min()), "mean_step": float(s.mean()),
                "largest_step": float(s.max()), "unmet_at_min_step": self.unmet}
