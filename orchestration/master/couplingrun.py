"""The coupling solver's part of a run (master/execution.py): the loops' solve in phase A, why
the run takes the Python loop, what run.json says. Kept here so the loop module stays readable."""
from __future__ import annotations

from typing import Any

from orchestration.master.loopexec import solving
from orchestration.master.loopjac import directional_jacobian
from orchestration.master.retry import Retrier
from orchestration.master.varstep import VariableStep


def solve_loops(run: Any, ops_a: list, first_tick: bool) -> list:
    """Phase A's entries with the loops' span replaced by their solve (master/loopexec.py)."""
    st, lay = run.st, run.layout
    if st.loops is None:
        return ops_a
    comps, t0, h = st.components, run.t0, run.h
    lo, hi = st.loops.span
    jac = directional_jacobian(st.loops, st.phase_a[lo:hi], lay, run.adapters, comps, first_tick)
    return solving(ops_a, st.loops, st.loops.span, lay.ext, [lay.pos[t] for t in st.loops.tears],
                   [c.name for c in comps], run.loop_stats, lambda t: round((t - t0) / h),
                   [comps[ci].step_multiple for ci, _kind, _op in ops_a], jac)


def start(run: Any) -> str | None:
    """Make the run's retrier if ``step_retry`` asks, its step control if ``variable_step`` does;
    the reason the run takes the Python loop (variable step, loops, retries, extrapolation), or None."""
    coupling = run.st.scenario.coupling
    if coupling.step_retry:
        run.retrier = Retrier(run.adapters, [c.name for c in run.st.components], coupling.min_step or run.h / 1024)
    if coupling.variable_step:
        run.varstep = VariableStep(run)
        return "the communication step is error-controlled in Python (master/varstep.py)"
    if run.st.loops is not None:
        return "the algebraic loops are solved at every communication point in Python (master/loopexec.py)"
    if run.retrier is not None:
        return "the steps are retried on a Discard in Python (master/retry.py)"
    if run.extrapolation.active:
        return "the inputs are extrapolated in Python (master/extrapolate.py)"
    return None


def summary(run: Any) -> dict | None:
    """run.json's ``coupling``: the loops' solves, the step retries (None without either)."""
    if getattr(run, "grouped", None) is not None:
        return run.grouped.coupling      # --isolate: the helper's run's (master/grouped.py)
    out: dict[str, Any] = {}
    if run.st.loops is not None:
        out["algebraic_loops"] = run.loop_stats.summary()
    if run.retrier is not None:
        out["step_retries"] = run.retrier.summary()
    if getattr(run, "varstep", None) is not None:
        out["variable_step"] = run.varstep.summary()
    return out or None
