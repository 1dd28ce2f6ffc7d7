"""The maths of the coupling solver: Newton and relaxed fixed-point iteration on r(x) = G(x) - x.

Nothing here knows FMI. The master (:mod:`orchestration.master.loops`) hands over callables:
``residual(x) -> r`` evaluates the loop once (set the tear values, read the outputs that close
the loop back) and an optional ``jacobian(x, r) -> J`` (directional derivatives of the FMUs);
without one, the Jacobian dr/dx is taken by forward finite differences, one evaluation per group
of structurally independent columns (Curtis, Powell and Reid 1974) of the sparsity ``pattern``
the FMUs' ModelStructure gives.

Convergence: every component of the residual within ``tol`` scaled by the size of the value,
``|r_i| <= tol * (1 + |x_i|)``. Newton takes the full step while it reduces the largest scaled
residual and halves it otherwise (a backtracking line search of at most ``MAX_HALVINGS``
halvings); a step that cannot be reduced ends Newton, which the caller may follow with fixed-point
iteration. Fixed point: ``x <- x + w r(x)`` (w the relaxation, 0 < w <= 1 damps).

Jacobian reuse (a :class:`KeptJacobian`, ``loop_jacobian = "reuse"``): the Jacobian built at one
iteration is kept for the next iterations and the next solves (the next communication points),
a chord step x - J^-1 r(x) with it costing one evaluation (Shamanskii's method). It is kept while
its steps converge fast enough: at the rate of the last step, the tolerance is reached within as
many more steps as a new Jacobian costs evaluations (the finite differences' column groups; 1 for
directional derivatives). A step slower than that is taken and the Jacobian rebuilt at the new
point; a step that does not reduce the residual is not taken, and Newton goes on from the same
point with a new Jacobian and the line search; a Newton that fails drops it. A linear loop then
keeps its first Jacobian for the whole run: each point costs the evaluation of the guess and one
step. Convergence is judged on the residual alone, as without reuse.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

Residual = Callable[[np.ndarray], np.ndarray]
Jacobian = Callable[[np.ndarray, np.ndarray], np.ndarray]

MAX_HALVINGS = 10
MISMATCH = 1e-2        # a given Jacobian further than this from finite differences is wrong (jacobian_mismatch)


@dataclass
class Solution:
    """What one solve gives: the last iterate, its residual, whether it converged."""

    x: np.ndarray
    residual: np.ndarray
    converged: bool
    iterations: int
    evaluations: int
    method: str            # "newton" or "fixed_point": the method that produced x
    jacobians: int = 0     # Jacobians built (Newton)

    @property
    def error(self) -> float:
        """The largest residual component (what a failure reports)."""
        return float(np.max(np.abs(self.residual))) if len(self.residual) else 0.0


def scaled_norm(r: np.ndarray, x: np.ndarray) -> float:
    """max_i |r_i| / (1 + |x_i|): the quantity compared with the tolerance (inf for NaN)."""
    if not len(r):
        return 0.0
    v = np.abs(r) / (1.0 + np.abs(x))
    return float(np.max(v)) if np.all(np.isfinite(v)) else float("inf")


def residual_pattern(pattern: np.ndarray) -> np.ndarray:
    """The sparsity of dr/dx = dG/dx - I from that of dG/dx: the diagonal is always there (a
    tear that reaches itself only through another tear has a zero dG_j/dx_j, not dr_j/dx_j)."""
    pattern = np.asarray(pattern, dtype=bool)
    return pattern | np.eye(pattern.shape[0], pattern.shape[1]).astype(bool)


def column_groups(pattern: np.ndarray) -> list[list[int]]:
    """Columns of a boolean sparsity ``pattern`` (rows x columns) in groups whose nonzero rows
    do not overlap (greedy, in column order): one finite-difference evaluation per group."""
    pattern = np.asarray(pattern, dtype=bool)
    groups: list[list[int]] = []
    rows_of: list[np.ndarray] = []
    for j in range(pattern.shape[1]):
        col = pattern[:, j]
        for g, used in zip(groups, rows_of):
            if not np.any(used & col):
                g.append(j)
                used |= col
                break
        else:
            groups.append([j])
            rows_of.append(col.copy())
    return groups


def fd_jacobian(residual: Residual, x: np.ndarray, r0: np.ndarray, pattern: np.ndarray | None = None,
                groups: list[list[int]] | None = None, rel_step: float = 1e-7) -> tuple[np.ndarray, int]:
    """Forward-difference Jacobian of ``residual`` at ``x`` (``r0 = residual(x)``) and the number
    of evaluations it took. ``pattern``: which entries may be nonzero (default: all)."""
    n = len(x)
    if pattern is None:
        pattern = np.ones((len(r0), n), dtype=bool)
    if groups is None:
        groups = column_groups(pattern)
    jac = np.zeros((len(r0), n))
    for g in groups:
        dx = np.zeros(n)
        for j in g:
            dx[j] = rel_step * max(1.0, abs(x[j]))
        dr = residual(x + dx) - r0
        for j in g:
            rows = pattern[:, j]
            jac[rows, j] = dr[rows] / dx[j]
    return jac, len(groups)


class KeptJacobian:
    """The Jacobian kept from one iteration and one solve to the next (``loop_jacobian = "reuse"``):
    Newton then steps with it (a chord step, Shamanskii's method) while it converges fast enough,
    and builds a new one where it does not. ``builds`` counts the Jacobians built."""

    def __init__(self) -> None:
        self.jac: np.ndarray | None = None
        self.builds = 0


def fast_enough(new: float, old: float, tol: float, steps: int) -> bool:
    """Does a step that took the scaled residual from ``old`` to ``new`` converge fast enough to
    keep its Jacobian: at that rate, is the tolerance within ``steps`` more steps? ``steps`` is
    what a new Jacobian costs in evaluations (its finite differences; 1 for directional
    derivatives): more steps with the kept one would cost more than a new one."""
    if new <= tol:
        return True
    if not (new < old):
        return False
    return new <= old * (tol / new) ** (1.0 / steps)


def jacobian_mismatch(residual: Residual, x: np.ndarray, jacobian: Jacobian, pattern: np.ndarray | None = None
                      ) -> tuple[float, int]:
    """How far ``jacobian`` is from forward differences at ``x``: the largest |J - J_fd| / (1 + |J_fd|)
    (0 where they agree; differences are good to about 1e-7 of that scale), and the evaluations taken."""
    r = residual(x)
    jac = jacobian(x, r)          # where the callers' FMUs hold x
    fd, n = fd_jacobian(residual, x, r, residual_pattern(pattern) if pattern is not None else None)
    v = np.abs(jac - fd) / (1.0 + np.abs(fd))
    return (float(np.max(v)) if np.all(np.isfinite(v)) else float("inf")), n + 1


def newton(residual: Residual, x0: np.ndarray, tol: float, max_iter: int, jacobian: Jacobian | None = None,
           pattern: np.ndarray | None = None, kept: KeptJacobian | None = None) -> Solution:
    """Newton's method with a backtracking line search on ``residual`` from ``x0``; with
    ``kept``, the Jacobian is reused across iterations and calls (:class:`KeptJacobian`)."""
    x = np.array(x0, dtype=float)
    r = residual(x)
    evals, builds = 1, 0
    if pattern is not None:
        pattern = residual_pattern(pattern)
    groups = column_groups(pattern) if pattern is not None else None
    cost = 1 if jacobian is not None else len(groups) if groups is not None else len(x)
    norm = scaled_norm(r, x)
    for it in range(max_iter + 1):
        if norm <= tol:
            return Solution(x, r, True, it, evals, "newton", builds)
        if it == max_iter or not np.isfinite(norm):
            break
        old = kept.jac if kept is not None and kept.jac is not None and kept.jac.shape == (len(r), len(x)) else None
        if old is not None:
            x_new = x + _step(old, r)
            r_new = residual(x_new)
            evals += 1
            new = scaled_norm(r_new, x_new)
            if new < norm:                      # progress: taken; a new Jacobian where it was slow
                if not fast_enough(new, norm, tol, cost):
                    kept.jac = None
                x, r, norm = x_new, r_new, new
                continue
            kept.jac = None                     # no progress: back to x, with a new Jacobian
            if jacobian is not None:            # the FMUs' derivatives are taken at their inputs
                r = residual(x)
                evals += 1
        if jacobian is not None:
            jac = jacobian(x, r)
        else:
            jac, n_ev = fd_jacobian(residual, x, r, pattern, groups)
            evals += n_ev
        builds += 1
        if kept is not None:
            kept.jac, kept.builds = jac, kept.builds + 1
        dx = _step(jac, r)
        lam = 1.0
        for _ in range(MAX_HALVINGS + 1):
            x_new = x + lam * dx
            r_new = residual(x_new)
            evals += 1
            new = scaled_norm(r_new, x_new)
            if new < norm or new <= tol:
                break
            lam /= 2
        else:
            if kept is not None:
                kept.jac = None
            return Solution(x, r, False, it + 1, evals, "newton", builds)   # no step reduces the residual
        if kept is not None and not fast_enough(new, norm, tol, cost):
            kept.jac = None                     # slow even with a new Jacobian: a new one next time
        x, r, norm = x_new, r_new, new
    if kept is not None:
        kept.jac = None
    return Solution(x, r, False, max_iter, evals, "newton", builds)


def _step(jac: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The Newton step -J^-1 r (least squares where J is singular)."""
    try:
        return np.linalg.solve(jac, -r)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(jac, -r, rcond=None)[0]


def fixed_point(residual: Residual, x0: np.ndarray, tol: float, max_iter: int, relaxation: float = 1.0) -> Solution:
    """Relaxed fixed-point iteration x <- x + w r(x) from ``x0``."""
    x = np.array(x0, dtype=float)
    r = residual(x)
    for it in range(max_iter + 1):
        norm = scaled_norm(r, x)
        if norm <= tol:
            return Solution(x, r, True, it, it + 1, "fixed_point")
        if it == max_iter or not np.isfinite(norm):
            return Solution(x, r, False, it, it + 1, "fixed_point")
        x = x + relaxation * r
        r = residual(x)
    return Solution(x, r, False, max_iter, max_iter + 1, "fixed_point")   # pragma: no cover - the loop returns


def solve(residual: Residual, x0: np.ndarray, method: str, tol: float, max_iter: int, relaxation: float = 1.0,
          jacobian: Jacobian | None = None, pattern: np.ndarray | None = None,
          kept: KeptJacobian | None = None) -> Solution:
    """``method`` "newton" (falling back to fixed point from Newton's last iterate when Newton
    stalls, within the same iteration budget) or "fixed_point"."""
    if method == "fixed_point":
        return fixed_point(residual, x0, tol, max_iter, relaxation)
    sol = newton(residual, x0, tol, max_iter, jacobian, pattern, kept)
    if sol.converged or sol.iterations >= max_iter or not np.all(np.isfinite(sol.residual)):
        return sol
    fp = fixed_point(residual, sol.x, tol, max_iter - sol.iterations, relaxation)
    fp.evaluations += sol.evaluations
    fp.iterations += sol.iterations
    fp.jacobians = sol.jacobians
    return fp
