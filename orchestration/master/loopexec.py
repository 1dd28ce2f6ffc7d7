"""The loop solver in a run: the span of operations that evaluates the algebraic loops
(:mod:`~orchestration.master.loops`) becomes one operation that solves G(x) = x at its time.

One evaluation writes the tear values x where the tear outputs are kept in ``ext``, runs the
span's sets and gets (the tear outputs' gets overwrite those places with G(x)) and returns
G(x) - x. Re-evaluating is legal before ``doStep``: in co-simulation, outputs with direct
feedthrough follow the inputs set since the last step (FMI 2.0 4.2.2, FMI 3.0 4.2), and nothing
advances in time; the last evaluation is at the returned solution, so the inputs of every loop
member hold the converged values when phase B sets the others and steps. The initial guess is
the previous communication point's solution.

Where Newton with the FMUs' directional derivatives fails, they are compared with finite
differences at the last iterate (:func:`~orchestration.master.loopsolve.jacobian_mismatch`); if
they disagree by more than ``MISMATCH``, that is said once on stderr and in run.json, and the
solve is made again, and every later one, with finite differences.

A loop that does not converge raises a :class:`~orchestration.errors.SimulationError` naming
its variables, the largest residual and the time: the run stops there (exit 1, rows kept).
"""
from __future__ import annotations

import sys
from typing import Callable

import numpy as np

from orchestration.errors import SimulationError
from orchestration.master import loopsolve
from orchestration.master.loops import LoopPlan, jacobian_suffix


class LoopStats:
    """Counts for run.json: solves, iterations (total and worst), evaluations, Jacobians built,
    fixed-point fallbacks; and the Jacobian Newton keeps from one solve to the next
    (``loop_jacobian = "reuse"``), shared by the initialisation's and the steps' solves."""

    def __init__(self) -> None:
        self.kept = loopsolve.KeptJacobian()
        self.jacobians = 0
        self.distrusted = ""    # why the FMUs' directional derivatives are no longer used ("" while they are)
        self.solves = 0
        self.iterations = 0
        self.max_iterations = 0
        self.evaluations = 0
        self.fallbacks = 0
        self.max_residual = 0.0
        self.jacobian = "finite differences"

    def add(self, sol: loopsolve.Solution, method: str) -> None:
        self.solves += 1
        self.iterations += sol.iterations
        self.max_iterations = max(self.max_iterations, sol.iterations)
        self.evaluations += sol.evaluations
        self.jacobians += sol.jacobians
        self.fallbacks += sol.method != method
        self.max_residual = max(self.max_residual, sol.error)

    def summary(self) -> dict:
        return {"solves": self.solves, "iterations": self.iterations, "max_iterations": self.max_iterations,
                "evaluations": self.evaluations, "jacobians": self.jacobians, "fixed_point_fallbacks": self.fallbacks,
                "max_residual": self.max_residual, "jacobian": self.distrusted or self.jacobian}

    def distrust(self, loops: str, label: str, t: float, mismatch: float) -> None:
        """The FMUs' directional derivatives disagree with finite differences: say so (stderr,
        run.json) and take finite differences from here on."""
        self.distrusted = (f"finite differences (the directional derivatives{label} disagreed with them by "
                           f"{mismatch:.3g} at t = {t:.6g} s)")
        print(f"note: {loops}: the FMUs' directional derivatives{label} disagree with finite differences at t = "
              f"{t:.6g} s (largest difference {mismatch:.3g}, relative); its Jacobian is taken by finite "
              f"differences from here on", file=sys.stderr)


def solving(ops: list, plan: LoopPlan, span: tuple[int, int], ext: np.ndarray, tear_pos: list[int],
            names: list[str], stats: LoopStats, tick_of: Callable[[float], int] | None = None,
            multiples: list[int] | None = None, jacobian: loopsolve.Jacobian | None = None) -> list:
    """``ops`` (entries ``(component, kind, op)``) with ``ops[lo:hi]`` replaced by one entry that
    solves the loops. ``tick_of`` / ``multiples``: where components step less often, the tick of
    a time and each entry's step multiple (an entry runs at ticks that are multiples of it);
    ``jacobian``: from the FMUs' directional derivatives (master/loopjac.py), else finite differences."""
    lo, hi = span
    inner = [op for _ci, _kind, op in ops[lo:hi]]
    every = multiples[lo:hi] if multiples is not None else None
    pos = np.array(tear_pos, dtype=np.intp)
    s = plan.settings
    pattern = plan.pattern
    kept = stats.kept if s.loop_jacobian == "reuse" else None
    label = jacobian_suffix(getattr(jacobian, "label", ""))
    if jacobian is not None:
        stats.jacobian = "directional derivatives" + label

    def solve_op(t: float) -> None:
        run = inner if every is None or tick_of is None else [op for op, m in zip(inner, every) if tick_of(t) % m == 0]

        def residual(x: np.ndarray) -> np.ndarray:
            ext[pos] = x
            for op in run:
                op(t)
            return ext[pos] - x
        jac = None if stats.distrusted else jacobian
        if hasattr(jac, "t"):
            jac.t = t               # the time a failing directional-derivative call reports
        x0 = ext[pos].copy()
        sol = loopsolve.solve(residual, x0, s.loop_method, s.loop_tolerance, s.loop_max_iterations,
                              s.loop_relaxation, jacobian=jac, pattern=pattern, kept=kept)
        if not sol.converged and jac is not None and s.loop_method == "newton":
            # a wrong derivative in an FMU must not fail a loop that finite differences solve
            mismatch, n_ev = loopsolve.jacobian_mismatch(residual, sol.x, jac, pattern)
            if mismatch > loopsolve.MISMATCH:
                stats.distrust(_loops_named(plan, names), label, t, mismatch)
                spent = sol.evaluations + n_ev
                sol = loopsolve.solve(residual, x0, s.loop_method, s.loop_tolerance, s.loop_max_iterations,
                                      s.loop_relaxation, pattern=pattern, kept=kept)
                sol.evaluations += spent
        stats.add(sol, s.loop_method)
        if not sol.converged:
            raise _failure(plan, names, sol, t)
    # the spans of the Python loop run an entry at the ticks of its component's step multiple
    return list(ops[:lo]) + [(plan.lead, "get", solve_op)] + list(ops[hi:])


def _loops_named(plan: LoopPlan, names: list[str]) -> str:
    """The loops as a message names them: algebraic loop through a, b (and "; ..." for each further one)."""
    return "; ".join(f"algebraic loop through {', '.join(names[c] for c in lp.components)}" for lp in plan.loops)


def _failure(plan: LoopPlan, names: list[str], sol: loopsolve.Solution, t: float) -> SimulationError:
    """The error of a loop that did not converge: its variables, the worst residual, the time."""
    worst = int(np.argmax(np.where(np.isfinite(sol.residual), np.abs(sol.residual), np.inf)))
    ci, var = plan.tears[worst]
    lp = next(lp for lp in plan.loops if (ci, var) in lp.tears)
    comps = ", ".join(names[c] for c in lp.components)
    variables = ", ".join(f"{names[c]}.{v}" for c, v in lp.variables)
    how = "fixed-point iteration" if sol.method == "fixed_point" else "Newton"
    return SimulationError(names[ci], t, f"algebraic loop through {comps} did not converge: residual "
                           f"{sol.residual[worst]:.3g} on tear variable {names[ci]}.{var} after {sol.iterations} "
                           f"iterations ({how}; loop_tolerance = {plan.settings.loop_tolerance:g}, "
                           f"loop_max_iterations = {plan.settings.loop_max_iterations}); the loop's variables: "
                           f"{variables}", var)
