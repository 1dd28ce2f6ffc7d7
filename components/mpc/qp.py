"""Small dense convex QPs for the MPC: one interface, two maintained back-ends.

Problem (the layout DAQP uses natively)::

    minimize   1/2 z' P z + q' z
    subject to xl <= z <= xu            (simple bounds, one per variable)
               bl <= A z <= bu          (general rows)

Bounds with ``|b| >= INF`` (1e20) are treated as absent. ``P`` and ``A`` are set once
(:meth:`setup`); each MPC step only changes the vectors ``q, xl, xu, bl, bu`` (seed: "the
inequality matrix needs to be composed only once").

* :class:`DaqpQp` — DAQP (Arnstrom, Bemporad, Axehill, IEEE TAC 2022), a dual active-set method
  designed for MPC: exact (active constraints hold to machine precision), no tuning, and the
  closest analogue of MATLAB's default KWIK active-set solver. The default. Each solve is
  cold-started (the working set is reset) so that the result depends on the problem data only:
  saving and restoring the block's state then reproduces a run bit for bit.
* :class:`OsqpQp` — OSQP 1.x (ADMM, solution polishing), used as an independent cross-check.

``solve`` returns a :class:`QpResult`; ``ok`` is False when the solver did not report an optimal
solution (infeasible, iteration limit...), with the solver's status text in ``status``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["INF", "QpResult", "DaqpQp", "OsqpQp", "make_qp", "solve_qp", "SOLVERS"]

#: Bounds at or beyond this magnitude mean "no bound".
INF = 1e20
_DAQP_INF = 1e30

_DAQP_STATUS = {1: "optimal", 2: "soft optimal", -1: "infeasible", -2: "cycling",
                -3: "unbounded", -4: "iteration limit", -5: "nonconvex",
                -6: "overdetermined initial active set"}


@dataclass
class QpResult:
    z: np.ndarray        # solution (n,)
    ok: bool             # optimal solution found
    status: str          # solver's status text
    iterations: int
    n_active: int        # number of active inequality constraints (bounds and rows)


class DaqpQp:
    """DAQP back-end: workspace set up once, vectors updated each solve (cold start)."""

    name = "daqp"

    def __init__(self, primal_tol: float = 1e-9, iter_limit: int = 1000):
        self.primal_tol = primal_tol
        self.iter_limit = iter_limit

    def setup(self, P: np.ndarray, A: np.ndarray) -> None:
        import daqp

        self.n = P.shape[0]
        self.m = A.shape[0]
        self._P = np.ascontiguousarray(P, dtype=float)
        self._A = np.ascontiguousarray(A, dtype=float)
        self._sense = np.zeros(self.n + self.m, dtype=np.int32)
        self._bu = np.zeros(self.n + self.m)
        self._bl = np.zeros(self.n + self.m)
        self._model = daqp.Model()
        flag, _ = self._model.setup(self._P, np.zeros(self.n), self._A, np.full(self.n + self.m, _DAQP_INF),
                                    np.full(self.n + self.m, -_DAQP_INF), self._sense)
        if flag < 0:
            raise ValueError(f"DAQP setup failed with exit flag {flag} (P must be positive definite)")
        self._model.settings = {"primal_tol": self.primal_tol, "iter_limit": self.iter_limit}

    def solve(self, q, xl, xu, bl, bu) -> QpResult:
        n = self.n
        bup, blo = self._bu, self._bl
        bup[:n] = xu
        bup[n:] = bu
        blo[:n] = xl
        blo[n:] = bl
        np.clip(bup, -_DAQP_INF, _DAQP_INF, out=bup)
        np.clip(blo, -_DAQP_INF, _DAQP_INF, out=blo)
        bup[bup >= INF] = _DAQP_INF
        blo[blo <= -INF] = -_DAQP_INF
        self._sense[:] = 0  # cold start: result depends on the data only
        self._model.update(f=np.asarray(q, dtype=float), bupper=bup, blower=blo, sense=self._sense)
        x, _fval, flag, info = self._model.solve()
        lam = info["lam"]
        return QpResult(np.array(x, dtype=float), flag >= 1, _DAQP_STATUS.get(flag, f"exit flag {flag}"),
                        int(info["iterations"]), int(np.count_nonzero(lam)))


class OsqpQp:
    """OSQP back-end (ADMM + polishing), tight tolerances for MATLAB-like accuracy."""

    name = "osqp"

    def __init__(self, eps: float = 1e-10, max_iter: int = 200000, warm_start: bool = False):
        self.eps = eps
        self.max_iter = max_iter
        self.warm_start = warm_start

    def setup(self, P: np.ndarray, A: np.ndarray) -> None:
        import osqp
        from scipy import sparse

        self.n = P.shape[0]
        self.m = A.shape[0]
        Afull = np.vstack([np.eye(self.n), A])
        self._l = np.zeros(self.n + self.m)
        self._u = np.zeros(self.n + self.m)
        self._solver = osqp.OSQP()
        self._solver.setup(sparse.triu(sparse.csc_matrix(P)).tocsc(), np.zeros(self.n),
                           sparse.csc_matrix(Afull), -np.inf * np.ones(self.n + self.m),
                           np.inf * np.ones(self.n + self.m), verbose=False, eps_abs=self.eps,
                           eps_rel=self.eps, polishing=False, max_iter=self.max_iter,
                           warm_starting=self.warm_start, polish_refine_iter=10)
        self._solved = osqp.SolverStatus.OSQP_SOLVED

    def solve(self, q, xl, xu, bl, bu) -> QpResult:
        n = self.n
        lo, up = self._l, self._u
        lo[:n] = xl
        lo[n:] = bl
        up[:n] = xu
        up[n:] = bu
        lo[lo <= -INF] = -np.inf
        up[up >= INF] = np.inf
        self._solver.update(q=np.asarray(q, dtype=float), l=lo, u=up)
        res = self._solver.solve(raise_error=False)
        ok = res.info.status_val == self._solved
        z = np.array(res.x, dtype=float) if ok else np.full(n, np.nan)
        y = np.asarray(res.y) if ok else np.zeros(0)
        return QpResult(z, bool(ok), str(res.info.status), int(res.info.iter),
                        int(np.count_nonzero(np.abs(y) > 1e-9)))


SOLVERS = {0: DaqpQp, 1: OsqpQp, "daqp": DaqpQp, "osqp": OsqpQp}


def make_qp(solver) -> DaqpQp | OsqpQp:
    """A back-end instance: ``0``/``"daqp"`` or ``1``/``"osqp"``."""
    try:
        return SOLVERS[solver]()
    except KeyError:
        raise ValueError(f"solver: expected one of 0 ('daqp'), 1 ('osqp'), got {solver!r}") from None


def solve_qp(P, q, A, lb, ub, xl=None, xu=None, solver="daqp") -> tuple[np.ndarray, str]:
    """One-shot ``min 1/2 z'Pz + q'z  s.t.  lb <= A z <= ub (, xl <= z <= xu)``; returns (z, status)."""
    P = np.asarray(P, float)
    n = P.shape[0]
    A = np.asarray(A, float).reshape(-1, n)
    qp = make_qp(solver)
    qp.setup(P, A)
    xl = np.full(n, -INF) if xl is None else xl
    xu = np.full(n, INF) if xu is None else xu
    r = qp.solve(q, xl, xu, lb, ub)
    return r.z, r.status
