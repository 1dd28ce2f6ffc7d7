"""Linear MPC in increment (Delta u) form with hard MV bounds and soft output bounds, MATLAB
MPC Toolbox conventions (seed eqs. 1-17; docs/seeds/mpc.md §3).

Prediction model: the ZOH plant augmented with an output-disturbance integrator on every
measured output (the estimator's public 8-state layout, see :mod:`components.mpc.estimator`),
x_a = [x_p; d], x_a(k+1) = A_a x_a + B_a u, y = [I, I] x_a. With Delta u(k+i) = 0 for i >= Hu::

    Y^(k) = Psi x^(k|k) + Upsilon u(k-1) + Theta DeltaU(k)                      (seed eqs. 5-9)

    Psi = [C A; ...; C A^Hp],  Upsilon = [C B; C(A+I)B; ...; C sum_{i<Hp} A^i B],
    Theta = lower block-Toeplitz of the step-response blocks Upsilon_i, Hu columns.

Cost (MATLAB: the weight multiplies the error before squaring; seed eqs. 10-13)::

    J = sum_{i=1}^{Hp} |w_y o (r(k+i) - y^(k+i))|^2 + sum_{i=0}^{Hu-1} |w_du Delta u(k+i)|^2
      + sum_{i=0}^{Hp-1} |w_u (u(k+i) - u_target)|^2 + rho_eps eps^2
      = DeltaU' H DeltaU - 2 DeltaU' G + const

with the reference held over the horizon (no preview), r(k+i) = w(k), or, if ``T_ref > 0``, the
seed's reference trajectory r(k+i) = w - exp(-i Ts / T_ref) (w - y^(k|k)) (eq. 11;
[reconstructed] MATLAB has none, so T_ref = 0 by default).

Constraints ``Omega DeltaU <= omega`` (seed eqs. 14-17; MATLAB defaults, docs/seeds/mpc.md §3.3): hard
du_min <= Delta u <= du_max and u_min <= u(k+i) <= u_max (i < Hu suffices since u is constant
after the control horizon); soft y_min - eps V_min <= y^(k+i) <= y_max + eps V_max (i = 1..Hp)
on every output with a finite bound, with one slack eps >= 0 penalised by rho_eps eps^2
(``hard_output_constraints`` fixes eps = 0: an infeasible problem is then reported). Omega and the
Hessian are built once in :class:`MpcDesign`; each step only the vectors change.

QP in z = [DeltaU; eps]: P = 2 blkdiag(H, rho_eps), q = [-2 G; 0], solved by DAQP (default) or
OSQP (:mod:`components.mpc.qp`). Receding horizon: u(k) = u(k-1) + Delta u*(k). The hard MV
bounds hold exactly, whatever the solver's last bit: after the solve Delta u*(k) is clipped to
[du_min, du_max] and u(k) to [u_min, u_max], and where the rounding of u(k-1) + Delta u would
still put the increment u(k) - u(k-1) one ulp past a rate bound, u(k) is moved that ulp back (an
active-set solver returns a bound to within an ulp or two, e.g. 0.10000000000000013 for 0.1). The
``clip`` output reports u(k) minus the unclipped u(k-1) + Delta u*(k): 0 when the QP met the
bounds exactly, a few ulps at an active bound, more only if the solver missed its tolerance.

Timing: the MPC has no computational delay (MATLAB's default): ``u`` at tick k is computed in
:meth:`outputs` from the estimate x^(k|k) at the same tick (direct feedthrough from ``x_hat`` and
``theta_ref``) and applied by the plant over [t_k, t_k + Ts). The loop stays free of algebraic
cycles because the plant's measured outputs do not depend on dT1 and the estimator receives the
MV through a ``delay = 1`` edge. u(k-1) is this block's own state (MATLAB's "last MV"). The
communication step must equal ``Ts``: with a finer base step h (plant stepped finer) run the
estimator and the MPC on ``step_multiple = Ts / h``; the master holds their outputs between their
steps, and the delayed edge then still carries u(k-1) (tests/mpc: multirate run = single-rate run).

=========  =========  =====  ==================================================================
port       causality  unit   meaning
=========  =========  =====  ==================================================================
x_hat      input      mixed  estimate x^(k|k) = [u, q, w, theta; d_u, d_q, d_w, d_theta]
theta_ref  input      rad    pitch-angle set-point w(k) (references of u, q, w are 0)
u          output     N      MV dT1(k) to apply over [t_k, t_k + Ts)
du         output     N      Delta u(k) = u(k) - u(k-1)
epsilon    output     1      slack of the soft output constraints (0 when none is violated)
qp_status  output     1      1 = optimal (a failed QP raises BlockError instead)
n_active   output     1      number of active inequality constraints at the optimum
clip       output     N      clipping applied to u after the QP (0 when its bounds were met exactly)
=========  =========  =====  ==================================================================
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import Block, BlockError, ParameterError, Port, check_count, check_finite, param
from components.mpc.model import SquidModelParams, augment_output_disturbance, model_from_params, model_params, zoh
from components.mpc.qp import INF, make_qp

_UNITS4 = ("m/s", "rad/s", "m/s", "rad")
THETA = 3  # index of theta in [u, q, w, theta]


def prediction_matrices(A: np.ndarray, B: np.ndarray, C: np.ndarray, Hp: int, Hu: int):
    """Psi (Hp*ny, n), Upsilon (Hp*ny,), Theta (Hp*ny, Hu) of Y = Psi x + Upsilon u(k-1) + Theta DU
    for one input (seed eqs. 5-9, Maciejowski 2002 notation)."""
    n = A.shape[0]
    ny = C.shape[0]
    B = np.asarray(B, float).reshape(n)
    Psi = np.zeros((Hp * ny, n))
    Ups = np.zeros(Hp * ny)
    Ai = np.eye(n)
    S = np.zeros(n)  # sum_{j<i} A^j B
    for i in range(1, Hp + 1):
        S = S + Ai @ B
        Ai = A @ Ai
        Psi[(i - 1) * ny:i * ny] = C @ Ai
        Ups[(i - 1) * ny:i * ny] = C @ S
    Theta = np.zeros((Hp * ny, Hu))
    for j in range(Hu):
        for i in range(j + 1, Hp + 1):  # DU(k+j) acts on y(k+i) for i > j
            Theta[(i - 1) * ny:i * ny, j] = Ups[(i - j - 1) * ny:(i - j) * ny]
    return Psi, Ups, Theta


@dataclass(frozen=True)
class MpcParams(SquidModelParams):
    Ts: float = param(1.0, "s", "sample time = communication step [paper]")
    Hp: int = param(10, "1", "prediction horizon (samples) [paper]")
    Hu: int = param(4, "1", "control horizon (samples), Delta u = 0 beyond [paper]")
    w_y: tuple = param((0.0, 0.0, 0.0, 1.0), "1", "output weights [u, q, w, theta] (MATLAB "
                       "Weights.OV; multiplies the error before squaring) [paper]")
    w_du: float = param(0.3, "1/N", "MV rate weight (Weights.MVRate); Case A 0.3 [paper], Case B 0.75 [reconstructed]")
    w_u: float = param(0.0, "1/N", "MV weight (Weights.MV) [paper: none]")
    u_target: float = param(0.0, "N", "MV target of the w_u term")
    u_min: float = param(-2.0, "N", "hard lower bound on dT1 [paper]")
    u_max: float = param(2.0, "N", "hard upper bound on dT1 [paper]")
    du_min: float = param(-INF, "N", "hard lower bound on Delta dT1 per sample (<= -1e20: none) [reconstructed]")
    du_max: float = param(INF, "N", "hard upper bound on Delta dT1 per sample (>= 1e20: none) [reconstructed]")
    y_min: tuple = param((-5.0, -INF, -INF, -0.2), "", "lower output bounds [u (m/s), q (rad/s), "
                         "w (m/s), theta (rad)], soft; <= -1e20 means none [paper]")
    y_max: tuple = param((5.0, INF, INF, 0.2), "", "upper output bounds [u, q, w, theta], soft; "
                         ">= 1e20 means none [paper]")
    v_min: tuple = param((1.0, 1.0, 1.0, 1.0), "", "ECR softness V of the lower output bounds (MATLAB default 1)")
    v_max: tuple = param((1.0, 1.0, 1.0, 1.0), "", "ECR softness V of the upper output bounds (MATLAB default 1)")
    rho_eps: float = param(1e5, "1", "slack penalty rho_eps (MATLAB Weights.ECR default 1e5)")
    hard_output_constraints: bool = param(False, "", "true: output bounds are hard (eps = 0); an "
                                          "infeasible QP then stops the run")
    T_ref: float = param(0.0, "s", "reference-trajectory time constant (0 = step reference, MATLAB) [reconstructed]")
    solver: int = param(0, "1", "QP solver: 0 = DAQP (dual active set, default), 1 = OSQP (ADMM, polished)")
    u_init: float = param(0.0, "N", "MV before the first sample u(-1)")

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (self.Ts > 0 and math.isfinite(self.Ts)):
            raise ParameterError(f"Ts: expected a finite value > 0, got {self.Ts!r}")
        check_count("Hp", self.Hp)
        if not (isinstance(self.Hu, int) and 1 <= self.Hu <= self.Hp):
            raise ParameterError(f"Hu: expected an integer in [1, Hp = {self.Hp}], got {self.Hu!r}")
        for name in ("w_y", "y_min", "y_max", "v_min", "v_max"):
            if len(getattr(self, name)) != 4:
                raise ParameterError(f"{name}: expected 4 elements [u, q, w, theta], got {len(getattr(self, name))}")
        for name in ("w_y", "v_min", "v_max"):
            if any(not (v >= 0 and math.isfinite(v)) for v in getattr(self, name)):
                raise ParameterError(f"{name}: expected finite values >= 0, got {getattr(self, name)!r}")
        if not (self.w_du > 0 and math.isfinite(self.w_du)):
            raise ParameterError(f"w_du: expected a finite value > 0 (keeps the QP strictly convex), got {self.w_du!r}")
        if not (self.w_u >= 0 and math.isfinite(self.w_u)):
            raise ParameterError(f"w_u: expected a finite value >= 0, got {self.w_u!r}")
        if not self.u_min < self.u_max:
            raise ParameterError(f"u_min, u_max: expected u_min < u_max, got {self.u_min!r}, {self.u_max!r}")
        if not self.du_min < 0 < self.du_max:
            raise ParameterError(f"du_min, du_max: expected du_min < 0 < du_max, got {self.du_min!r}, {self.du_max!r}")
        if any(not lo < hi for lo, hi in zip(self.y_min, self.y_max)):
            raise ParameterError(f"y_min, y_max: expected y_min < y_max element-wise, got {self.y_min!r}, {self.y_max!r}")
        if not (self.rho_eps > 0 and math.isfinite(self.rho_eps)):
            raise ParameterError(f"rho_eps: expected a finite value > 0, got {self.rho_eps!r}")
        if not (self.T_ref >= 0 and math.isfinite(self.T_ref)):
            raise ParameterError(f"T_ref: expected a finite value >= 0, got {self.T_ref!r}")
        if self.solver not in (0, 1):
            raise ParameterError(f"solver: expected 0 (DAQP) or 1 (OSQP), got {self.solver!r}")
        check_finite("u_init", self.u_init)


class MpcDesign:
    """The constant part of the MPC: prediction matrices, Hessian, constraint matrix, and the
    affine maps from (x^, r, u(k-1)) to the QP vectors. Pure numpy, no solver.

    Parameters
    ----------
    A, B, C : prediction model (n x n, (n,), ny x n); the block passes the 8-state augmented model.
    p : MpcParams (horizons, weights, bounds).
    """

    def __init__(self, A: np.ndarray, B: np.ndarray, C: np.ndarray, p: MpcParams):
        self.p = p
        Hp, Hu = p.Hp, p.Hu
        n, ny = A.shape[0], C.shape[0]
        self.n, self.ny, self.Hu, self.Hp = n, ny, Hu, Hp
        Psi, Ups, Theta = prediction_matrices(A, B, C, Hp, Hu)
        self.Psi, self.Ups, self.Theta = Psi, Ups, Theta
        wy2 = np.tile(np.asarray(p.w_y, float) ** 2, Hp)  # diag of W_y' W_y
        Lam = np.tril(np.ones((Hp, Hu)))  # u(k+i) = u(k-1) + Lam[i] DU
        self.H = Theta.T @ (wy2[:, None] * Theta) + p.w_du ** 2 * np.eye(Hu) + p.w_u ** 2 * Lam.T @ Lam
        # reference over the horizon R = Kr r + Kx x^
        a = (np.exp(-np.arange(1, Hp + 1) * p.Ts / p.T_ref) if p.T_ref > 0 else np.zeros(Hp))
        Kr = np.kron((1.0 - a)[:, None], np.eye(ny))
        Kx = np.kron(a[:, None], C)
        TQ = Theta.T * wy2  # Theta' Q
        self.Gx = TQ @ (Kx - Psi)
        self.Gr = TQ @ Kr
        lam1 = Lam.T @ np.ones(Hp)
        self.Gu = -TQ @ Ups - p.w_u ** 2 * lam1
        self.g0 = p.w_u ** 2 * lam1 * p.u_target

        # QP in z = [DU; eps]
        nz = Hu + 1
        self.nz = nz
        self.P = np.zeros((nz, nz))
        self.P[:Hu, :Hu] = 2.0 * self.H
        self.P[Hu, Hu] = 2.0 * p.rho_eps
        self.xl = np.concatenate([np.full(Hu, max(p.du_min, -INF)), [0.0]])
        self.xu = np.concatenate([np.full(Hu, min(p.du_max, INF)), [0.0 if p.hard_output_constraints else INF]])
        kinds: list[tuple[str, int] | tuple[str, int, int]]   # ("u", i) or ("y_max" | "y_min", step, output)
        rows, bu0, bux, buu, bl0, blu, kinds = [], [], [], [], [], [], []
        # Not reformatted: a constraint row's upper-bound terms on one line, its lower-bound ones on the next.
        # fmt: off
        # MV bounds u_min <= u(k-1) + L DU <= u_max (two-sided rows)
        if p.u_min > -INF or p.u_max < INF:
            L = np.tril(np.ones((Hu, Hu)))
            for i in range(Hu):
                rows.append(np.concatenate([L[i], [0.0]]))
                bu0.append(min(p.u_max, INF)); bux.append(np.zeros(n)); buu.append(1.0)
                bl0.append(max(p.u_min, -INF)); blu.append(1.0 if p.u_min > -INF else 0.0)
                kinds.append(("u", i))
            # rows with an infinite side keep it infinite (no u(k-1) shift)
            for k in range(len(bu0)):
                if bu0[k] >= INF:
                    buu[k] = 0.0
        # soft output bounds, one-sided rows (eps enters both sides with opposite signs)
        for i in range(Hp):
            for j in range(ny):
                r = i * ny + j
                if p.y_max[j] < INF:
                    rows.append(np.concatenate([Theta[r], [-p.v_max[j]]]))
                    bu0.append(p.y_max[j]); bux.append(Psi[r]); buu.append(Ups[r])
                    bl0.append(-INF); blu.append(0.0)
                    kinds.append(("y_max", i + 1, j))
                if p.y_min[j] > -INF:
                    rows.append(np.concatenate([-Theta[r], [-p.v_min[j]]]))
                    bu0.append(-p.y_min[j]); bux.append(-Psi[r]); buu.append(-Ups[r])
                    bl0.append(-INF); blu.append(0.0)
                    kinds.append(("y_min", i + 1, j))
        # fmt: on
        m = len(rows)
        self.A = np.array(rows).reshape(m, nz)
        self.bu0 = np.array(bu0, float)
        self.bux = np.array(bux, float).reshape(m, n)
        self.buu = np.array(buu, float)
        self.bl0 = np.array(bl0, float)
        self.blu = np.array(blu, float)
        self.row_kinds = kinds
        # preallocated work vectors
        self._q = np.zeros(nz)

    def gradient(self, x: np.ndarray, r: np.ndarray, u_prev: float) -> np.ndarray:
        """G of J = DU'H DU - 2 DU'G (Hu,), for estimate x (n,), reference r (ny,), u(k-1)."""
        return self.Gx @ x + self.Gr @ r + self.Gu * u_prev + self.g0

    def qp_vectors(self, x: np.ndarray, r: np.ndarray, u_prev: float):
        """(q, xl, xu, bl, bu) of the step problem; q is a reused buffer."""
        q = self._q
        q[:self.Hu] = -2.0 * self.gradient(x, r, u_prev)
        q[self.Hu] = 0.0
        bu = self.bu0 - self.bux @ x - self.buu * u_prev
        bl = self.bl0 - self.blu * u_prev
        return q, self.xl, self.xu, bl, bu

    def unconstrained(self, x: np.ndarray, r: np.ndarray, u_prev: float) -> np.ndarray:
        """Closed-form unconstrained optimum DU* = H^-1 G (Hu,)."""
        return np.linalg.solve(self.H, self.gradient(x, r, u_prev))

    def first_move_gain(self) -> tuple[np.ndarray, np.ndarray, float]:
        """Unconstrained first move Delta u(k) = Kx x + Kr r + Ku u(k-1) (+ const): (Kx, Kr, Ku)."""
        Hinv = np.linalg.inv(self.H)
        return Hinv[0] @ self.Gx, Hinv[0] @ self.Gr, float(Hinv[0] @ self.Gu)

    def predict(self, x: np.ndarray, u_prev: float, du: np.ndarray) -> np.ndarray:
        """Predicted outputs (Hp, ny) for a move sequence DU (Hu,)."""
        return (self.Psi @ x + self.Ups * u_prev + self.Theta @ du).reshape(self.Hp, self.ny)


def mpc_design(p: MpcParams) -> MpcDesign:
    """The MPC design for the Squid model in the estimator's public 8-state layout."""
    A, B = model_from_params(model_params(p))
    Ad, Bd = zoh(A, B, p.Ts)
    A8, B8, C8 = augment_output_disturbance(Ad, Bd, np.eye(4), range(4))
    return MpcDesign(A8, B8, C8, p)


def hard_bounded_move(u_prev: float, du: float, p: MpcParams) -> float:
    """u(k) = u(k-1) + du with the hard bounds made exact: u_min <= u(k) <= u_max and
    du_min <= u(k) - u(k-1) <= du_max, both as computed in floating point (the solver's du may be
    an ulp or two past a bound, and the sum may round past it). The MV bounds win over the rate
    bounds where u(k-1) itself lies outside [u_min, u_max] (only possible through ``u_init``)."""
    du = min(max(du, p.du_min), p.du_max)
    u = min(max(u_prev + du, p.u_min), p.u_max)
    while u - u_prev > p.du_max and u > p.u_min:
        u = math.nextafter(u, -math.inf)
    while u - u_prev < p.du_min and u < p.u_max:
        u = math.nextafter(u, math.inf)
    return u


class MpcController(Block):
    """Constrained MPC for the Squid pitch loop (see module docstring). STATE: ``u_prev``."""

    DESCRIPTION = "Linear MPC (increment form, Hp = 10, Hu = 4, hard MV / soft output bounds) for AUV Squid pitch"
    INPUTS = (
        Port("x_hat", "input", _UNITS4 * 2, "state estimate x^(k|k) = [u, q, w, theta (plant); d_u, "
             "d_q, d_w, d_theta (output disturbances)], y = x_p + d", 0.0, 8),
        Port("theta_ref", "input", "rad", "pitch-angle set-point w(k), held over the horizon"),
    )
    _FT = ("x_hat", "theta_ref")
    OUTPUTS = (
        Port("u", "output", "N", "MV dT1(k) (differential thrust) to apply over the next sample", 0.0, 1, _FT),
        Port("du", "output", "N", "MV increment Delta u(k) = u(k) - u(k-1)", 0.0, 1, _FT),
        Port("epsilon", "output", "1", "slack of the soft output bounds (0: no bound relaxed)", 0.0, 1, _FT),
        Port("qp_status", "output", "1", "QP status: 1 = optimal (a failed QP raises an error)", 0.0, 1, _FT),
        Port("n_active", "output", "1", "number of active inequality constraints at the optimum", 0.0, 1, _FT),
        Port("clip", "output", "N", "clipping of u to its hard MV and rate bounds after the QP (0 or a "
             "few ulps)", 0.0, 1, _FT),
    )
    Params = MpcParams
    STATE = ("u_prev",)

    def __init__(self, params=None, **overrides):
        super().__init__(params, **overrides)
        self.design = mpc_design(self.p)
        self.qp = make_qp(self.p.solver)
        self.qp.setup(self.design.P, self.design.A)
        self._r = np.zeros(4)
        self._memo_key = None
        self._memo_y = None
        self.last = None  # last QpResult (diagnostics, not state)

    def reset(self) -> None:
        self.u_prev = float(self.p.u_init)
        self._memo_key = None

    def _compute(self, t, u) -> np.ndarray:
        key = (t, self.u_prev, u.tobytes())
        if key == self._memo_key:
            return self._memo_y
        x = u[0:8]
        if not np.all(np.isfinite(u)):
            raise BlockError(f"MPC inputs are not finite at t = {t} s: x_hat = {x}, theta_ref = {u[8]}")
        self._r[THETA] = u[8]
        d = self.design
        res = self.qp.solve(*d.qp_vectors(x, self._r, self.u_prev))
        self.last = res
        if not res.ok:
            raise BlockError(f"QP failed at t = {t} s ({self.qp.name}: {res.status}); no input is applied"
                             + ("; the hard output constraints cannot be met" if self.p.hard_output_constraints else ""))
        u_new = self.u_prev + float(res.z[0])
        u_cl = hard_bounded_move(self.u_prev, float(res.z[0]), self.p)
        y = np.array([u_cl, u_cl - self.u_prev, max(float(res.z[d.Hu]), 0.0), 1.0, float(res.n_active),
                      u_cl - u_new])
        self._memo_key, self._memo_y = key, y
        return y

    def outputs(self, t, u):
        return self._compute(t, u).copy()

    def advance(self, t, dt, u):
        if abs(dt - self.p.Ts) > 1e-9 * self.p.Ts:
            raise BlockError(f"communication step expected Ts = {self.p.Ts} s, got {dt} s")
        self.u_prev = float(self._compute(t, u)[0])


__all__ = ["prediction_matrices", "MpcParams", "MpcDesign", "mpc_design", "hard_bounded_move", "MpcController"]
