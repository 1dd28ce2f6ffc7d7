"""Linear longitudinal (pitch) model of the AUV "Squid", its ZOH discretisation and the
MATLAB-style output-disturbance augmentation used by the estimator and the MPC.

Seed: A. Budiyono, "Model predictive control for autonomous underwater vehicle", Indian J.
Geo-Marine Sciences 40(2), 2011, eqs. 18-20. Spec: ``squid_mpc.md`` §2.

Newton-Euler, linearised about straight and level flight at forward speed U0 (body frame, x
forward, z down, pitch positive nose up)::

    M xdot = C_d x + D dT1            (seed eqs. 18-19)
    A = M^-1 C_d,   B = M^-1 D        (seed eq. 20)

The physical model is written in the mass-matrix order ``[u, w, q, theta]`` of the seed and
permuted to the public order ``STATE_ORDER = (u, q, w, theta)`` of the seed's text (the seed is
internally inconsistent, docs/seeds/mpc.md §2.1):

    M = [[ m - X_udot ,        0         ,      m z_G        , 0 ],
         [     0      ,    m - Z_wdot    , -(m x_G + Z_qdot) , 0 ],
         [   m z_G    , -(m x_G + M_wdot),    I_yy - M_qdot  , 0 ],
         [     0      ,        0         ,        0          , 1 ]]

    C_d = [[ X_u , 0   ,           0           ,  0   ],
           [ 0   , Z_w , Z_q + (m - X_udot) U0 ,  0   ],
           [ 0   , M_w ,     M_q - m x_G U0    , M_th ],
           [ 0   , 0   ,           1           ,  0   ]]

    D = [X_dT, Z_dT, l_dT, 0]^T,     M_th = -z_G W (metacentric restoring, W = B = m g)

with the speed-scaled damping X_u = 2 X_uu U0, Z_w = Z_w_U U0, Z_q = Z_q_U U0, M_w = M_w_U U0,
M_q = M_q_U U0. M_w is the net (Munk + tail lift) coefficient.

**[reconstructed]** Every number of the seed's model was lost; the defaults of
:class:`SquidModelParams` are the spec's reconstructed small thruster-driven AUV (§2.2): lightly
damped pitch oscillation (zeta ~ 0.2, period ~ 15 s), DC gain theta/dT1 = 0.06116 rad/N so the
+-2 N thrust bound can hold theta = 0.1 rad. If the real Squid matrices are found they replace
these defaults.

===========  =====  ===========================================
state        unit   meaning
===========  =====  ===========================================
u            m/s    surge-velocity perturbation
q            rad/s  pitch rate
w            m/s    heave velocity
theta        rad    pitch angle
===========  =====  ===========================================

Input dT1 [N]: differential thrust for longitudinal control. Outputs: y = x (C = I, D = 0).
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from scipy.linalg import expm

from components.core.block import ParameterError, check_finite_number, param

__all__ = ["STATE_ORDER", "SquidModelParams", "auv_model", "model_from_params", "zoh", "rhs",
           "augment_output_disturbance", "observable", "select_output_integrators"]

#: Public state order (seed text); index by name, e.g. ``STATE_ORDER.index("theta")``.
STATE_ORDER = ("u", "q", "w", "theta")
#: Permutation from the physical order [u, w, q, theta] to the public order [u, q, w, theta].
_PERM = (0, 2, 1, 3)
G = 9.81  # m/s2


@dataclass(frozen=True)
class SquidModelParams:
    """Physical parameters of the linear pitch model (all [reconstructed], docs/seeds/mpc.md §2.2)."""

    U0: float = param(2.0, "m/s", "trim forward speed U0 [paper]")
    m: float = param(50.0, "kg", "vehicle mass, neutrally buoyant (W = B = m g) [reconstructed]")
    I_yy: float = param(5.0, "kg.m2", "pitch moment of inertia about the CG [reconstructed]")
    x_G: float = param(0.0, "m", "CG x-position relative to the CB (body x forward) [reconstructed]")
    z_G: float = param(0.01, "m", "CG z-position below the CB, BG (body z down) [reconstructed]")
    X_udot: float = param(-2.5, "kg", "surge added mass X_udot [reconstructed]")
    Z_wdot: float = param(-55.0, "kg", "heave added mass Z_wdot [reconstructed]")
    M_qdot: float = param(-8.0, "kg.m2", "pitch added inertia M_qdot [reconstructed]")
    Z_qdot: float = param(-2.0, "kg.m", "heave-pitch added mass Z_qdot [reconstructed]")
    M_wdot: float = param(-2.0, "kg.m", "pitch-heave added mass M_wdot [reconstructed]")
    X_uu: float = param(-5.0, "kg/m", "quadratic surge drag; linearised X_u = 2 X_uu U0 [reconstructed]")
    Z_w_U: float = param(-30.0, "kg/m", "heave damping per unit speed, Z_w = Z_w_U U0 [reconstructed]")
    Z_q_U: float = param(-5.0, "kg", "heave-from-pitch-rate damping per unit speed, Z_q = Z_q_U U0 [reconstructed]")
    M_w_U: float = param(2.5, "kg", "net (Munk + tail) pitch-from-heave coefficient per unit speed, M_w = M_w_U U0 [reconstructed]")
    M_q_U: float = param(-4.0, "kg.m", "pitch damping per unit speed, M_q = M_q_U U0 [reconstructed]")
    X_dT: float = param(0.0, "1", "surge force per newton of differential thrust [reconstructed]")
    Z_dT: float = param(0.0, "1", "heave force per newton of differential thrust [reconstructed]")
    l_dT: float = param(0.30, "m", "pitch moment arm of the differential thrust [reconstructed]")

    def __post_init__(self) -> None:
        for f in fields(SquidModelParams):
            check_finite_number(f.name, getattr(self, f.name))
        for name in ("m", "I_yy"):
            if getattr(self, name) <= 0.0:
                raise ParameterError(f"{name}: expected a value > 0, got {getattr(self, name)!r}")
        if self.m - self.X_udot <= 0 or self.m - self.Z_wdot <= 0 or self.I_yy - self.M_qdot <= 0:
            raise ParameterError("mass matrix: expected positive diagonal m - X_udot, m - Z_wdot, "
                                 f"I_yy - M_qdot, got {self.m - self.X_udot}, {self.m - self.Z_wdot}, "
                                 f"{self.I_yy - self.M_qdot}")


def model_params(p) -> SquidModelParams:
    """The :class:`SquidModelParams` part of any Params dataclass that inherits from it."""
    return SquidModelParams(**{f.name: getattr(p, f.name) for f in fields(SquidModelParams)})


def model_from_params(p: SquidModelParams) -> tuple[np.ndarray, np.ndarray]:
    """Continuous-time (A, B) in the public state order [u, q, w, theta] (seed eq. 20).

    Returns
    -------
    A : (4, 4) ndarray [1/s and mixed units]
    B : (4,) ndarray, response to dT1 [N]
    """
    m, U0 = p.m, p.U0
    W = m * G
    X_u = 2.0 * p.X_uu * U0
    Z_w, Z_q = p.Z_w_U * U0, p.Z_q_U * U0
    M_w, M_q = p.M_w_U * U0, p.M_q_U * U0
    M_th = -p.z_G * W  # BG restoring moment; X_theta = Z_theta = 0 since W = B
    # physical order [u, w, q, theta]
    Mm = np.array([[m - p.X_udot, 0.0, m * p.z_G, 0.0],
                   [0.0, m - p.Z_wdot, -(m * p.x_G + p.Z_qdot), 0.0],
                   [m * p.z_G, -(m * p.x_G + p.M_wdot), p.I_yy - p.M_qdot, 0.0],
                   [0.0, 0.0, 0.0, 1.0]])
    Cd = np.array([[X_u, 0.0, 0.0, 0.0],
                   [0.0, Z_w, Z_q + (m - p.X_udot) * U0, 0.0],
                   [0.0, M_w, M_q - m * p.x_G * U0, M_th],
                   [0.0, 0.0, 1.0, 0.0]])
    D = np.array([p.X_dT, p.Z_dT, p.l_dT, 0.0])
    A = np.linalg.solve(Mm, Cd)
    B = np.linalg.solve(Mm, D)
    perm = list(_PERM)
    return A[np.ix_(perm, perm)], B[perm]


def auv_model(U0: float = 2.0, **overrides) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the reconstructed Squid pitch model at speed ``U0`` (docs/seeds/mpc.md §2.2).

    ``overrides`` replace fields of :class:`SquidModelParams` (e.g. ``z_G=0.02``).
    """
    return model_from_params(SquidModelParams(U0=U0, **overrides))


def zoh(A: np.ndarray, B: np.ndarray, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation, expm([[A, B], [0, 0]] Ts) (= MATLAB c2d 'zoh').

    ``B`` may be (n,) or (n, m); the returned Bd has the same shape.
    """
    A = np.asarray(A, float)
    B = np.asarray(B, float)
    B2 = B.reshape(A.shape[0], -1)
    n, nu = B2.shape
    Mx = np.zeros((n + nu, n + nu))
    Mx[:n, :n] = A * Ts
    Mx[:n, n:] = B2 * Ts
    E = expm(Mx)
    return E[:n, :n].copy(), E[:n, n:].reshape(B.shape).copy()


def rhs(t: float, x: np.ndarray, u: float, p: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """xdot = A x + B u with ``p = (A, B)`` (python-control signature; used by tests/RK45)."""
    A, B = p
    return A @ x + B * u


def augment_output_disturbance(Ad: np.ndarray, Bd: np.ndarray, C: np.ndarray,
                               channels) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Plant plus integrated-white-noise output disturbances on the measured outputs ``channels``.

    x_a = [x_p; x_od],  x_a(k+1) = blkdiag(Ad, I) x_a + [Bd; 0] u,  y = [C, E] x_a
    with E the columns of the identity selecting ``channels`` (MATLAB default output
    disturbance model, ``getoutdist``). Bd is (n,) for one input.
    """
    n = Ad.shape[0]
    ny = C.shape[0]
    ch = list(channels)
    nd = len(ch)
    Aa = np.eye(n + nd)
    Aa[:n, :n] = Ad
    Ba = np.zeros(n + nd)
    Ba[:n] = np.asarray(Bd, float).reshape(n)
    E = np.zeros((ny, nd))
    for j, c in enumerate(ch):
        E[c, j] = 1.0
    Ca = np.hstack([C, E])
    return Aa, Ba, Ca


def observable(A: np.ndarray, C: np.ndarray, tol: float = 1e-9) -> bool:
    """PBH rank test of (A, C) at every eigenvalue of A (robust for the small models here)."""
    n = A.shape[0]
    for lam in np.linalg.eigvals(A):
        Mx = np.vstack([lam * np.eye(n) - A, C.astype(complex)])
        s = np.linalg.svd(Mx, compute_uv=False)
        if s[-1] <= tol * max(1.0, s[0]):
            return False
    return True


def select_output_integrators(Ad: np.ndarray, Bd: np.ndarray, C: np.ndarray, requested) -> tuple[int, ...]:
    """MATLAB's rule: add output integrators channel by channel (in order) and keep each only if
    the augmented model stays observable. Returns the kept channel indices."""
    kept: list[int] = []
    for c in requested:
        trial = kept + [c]
        Aa, _, Ca = augment_output_disturbance(Ad, Bd, C, trial)
        if observable(Aa, Ca):
            kept = trial
    return tuple(kept)
