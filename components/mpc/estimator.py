"""MATLAB-MPC-Toolbox-style steady-state Kalman estimator with output-disturbance integrators
(docs/seeds/mpc.md §4), as its own block between the plant and the MPC so that it can be swapped.

Model (MATLAB defaults, ``getoutdist`` / ``setEstimator``): the ZOH plant (Ad, Bd, C = I) plus
integrated white noise on the measured outputs,

    x_a = [x_p; x_od],   x_a(k+1) = A_a x_a(k) + B_a u(k) + G w(k),   y(k) = C_a x_a(k) + v(k)

Integrators are added channel by channel in the order of ``output_integrators`` and kept only
if the augmented model stays observable (all four here: Ad has no eigenvalue at 1). Noise
covariances: unit variance (times ``gain_scale``^2, docs/seeds/mpc.md §4.6) on the integrator inputs, ``q_plant``
(numerical regularisation, [reconstructed]) on the plant states, R = ``r_meas`` I on the
measurements. Prior covariance P from the DARE, innovation gain ``M = P C_a' (C_a P C_a' + R)^-1``,
predictor gain ``L = A_a M`` (``kalmd``).

Equations ("current" form, MATLAB "Controller State Estimation")::

    x^(k|k-1) = A_a x^(k-1|k-1) + B_a u(k-1)          time update with the previous MV
    x^(k|k)   = x^(k|k-1) + M (y_m(k) - C_a x^(k|k-1)) measurement update, before the QP

Timing choice (documented for whoever swaps in their own observer): both updates happen in
:meth:`outputs` at tick k, from the measurement y_m(k) and the MV of the previous interval
u(k-1). So ``x_hat`` has direct feedthrough from ``y_m`` (the MPC's u(k) then depends on the
estimate at the same tick, no extra computational delay: MATLAB's default) and from
``u_prev``, which must arrive through a connection with ``delay = 1`` (``initial = 0``) from
the MPC's ``u`` output, exactly like the unit delay in MATLAB's "custom state estimation"
Simulink diagrams. That edge breaks the algebraic loop MPC -> estimator -> MPC and makes the
estimate independent of whether the master hands current or previous values to ``advance``.
:meth:`advance` stores x^(k|k). The communication step must equal ``Ts``.

The public estimate always has 8 elements, ``[x_p (u, q, w, theta); d (u, q, w, theta)]``, the
output disturbance estimate of every measured channel; a channel without an integrator has
d = 0, which gives the MPC exactly the prediction of the reduced augmented model (integrators
are constant over the horizon), so the MPC does not need to know which channels are integrated.

=========  =========  =====  =======================================================================
port       causality  unit   meaning
=========  =========  =====  =======================================================================
y_m        input      mixed  measured outputs [u, q, w, theta] at tick k
u_prev     input      N      MV applied over the previous interval, u(k-1) (connect with delay = 1)
x_hat      output     mixed  x^(k|k) = [u, q, w, theta, d_u, d_q, d_w, d_theta]
y_hat      output     mixed  filtered output estimate C_a x^(k|k) = x_p + d
=========  =========  =====  =======================================================================
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_are

from components.core.block import Block, BlockError, ParameterError, Port, check_finite, param
from components.mpc.model import (STATE_ORDER, SquidModelParams, augment_output_disturbance,
                                  model_from_params, model_params, select_output_integrators, zoh)

_UNITS4 = ("m/s", "rad/s", "m/s", "rad")
NX = 4  # plant states
NY = 4  # measured outputs
NXA = NX + NY  # public augmented estimate size


def kalman_gains(Aa: np.ndarray, Ca: np.ndarray, Qw: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Steady-state Kalman gains of x(k+1) = Aa x + w, y = Ca x + v (cov(w) = Qw, cov(v) = R).

    Returns
    -------
    M : (n, ny) innovation gain of the measurement update x(k|k) = x(k|k-1) + M e
    L : (n, ny) predictor gain A M (MATLAB ``kalmd`` L)
    P : (n, n) steady prior covariance
    """
    P = solve_discrete_are(Aa.T, Ca.T, Qw, R)
    S = Ca @ P @ Ca.T + R
    M = np.linalg.solve(S.T, (P @ Ca.T).T).T
    return M, Aa @ M, P


@dataclass(frozen=True)
class EstimatorParams(SquidModelParams):
    Ts: float = param(1.0, "s", "sample time of the estimator = its communication step [paper]")
    output_integrators: tuple = param((1.0, 1.0, 1.0, 1.0), "1",
                                      "request an integrated-white-noise output disturbance on "
                                      "[u, q, w, theta] (1 = yes, 0 = no); MATLAB default all "
                                      "measured outputs, kept only while observable")
    gain_scale: float = param(1.0, "1", "estimator slow-down s in (0, 1]: integrator noise "
                              "covariance s^2 I (1 = MATLAB default; Case B 0.02) [reconstructed]")
    q_plant: float = param(1e-8, "", "process-noise variance on the plant states (numerical "
                           "regularisation) [reconstructed]")
    r_meas: float = param(1.0, "", "measurement-noise variance on each output (MATLAB default 1)")
    xhat0: tuple = param((0.0,) * 8, "", "prior x^(0|-1) = [u, q, w, theta, d_u, d_q, d_w, d_theta]")

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (self.Ts > 0 and math.isfinite(self.Ts)):
            raise ParameterError(f"Ts: expected a finite value > 0, got {self.Ts!r}")
        if len(self.output_integrators) != 4 or any(v not in (0.0, 1.0) for v in self.output_integrators):
            raise ParameterError(f"output_integrators: expected 4 flags 0/1 for [u, q, w, theta], got {self.output_integrators!r}")
        if not (0.0 < self.gain_scale <= 1.0):
            raise ParameterError(f"gain_scale: expected a value in (0, 1], got {self.gain_scale!r}")
        if not (self.q_plant >= 0.0 and math.isfinite(self.q_plant)):
            raise ParameterError(f"q_plant: expected a finite value >= 0, got {self.q_plant!r}")
        if not (self.r_meas > 0.0 and math.isfinite(self.r_meas)):
            raise ParameterError(f"r_meas: expected a finite value > 0, got {self.r_meas!r}")
        if len(self.xhat0) != 8:
            raise ParameterError(f"xhat0: expected 8 elements, got {len(self.xhat0)}")
        check_finite("xhat0", self.xhat0)


def estimator_design(p: EstimatorParams) -> dict:
    """Augmented model and Kalman gains of the estimator, embedded in the public 8-state layout.

    Returns a dict with ``channels`` (kept integrator channels), ``A8``, ``B8``, ``C8`` (public
    8-state model, integrators on every channel), ``M8`` (8x4 innovation gain, zero rows for
    channels without an integrator), and the reduced ``Aa, Ca, M, L, P``.
    """
    A, B = model_from_params(model_params(p))
    Ad, Bd = zoh(A, B, p.Ts)
    C = np.eye(NY)
    requested = [i for i, f in enumerate(p.output_integrators) if f == 1.0]
    channels = select_output_integrators(Ad, Bd, C, requested)
    Aa, Ba, Ca = augment_output_disturbance(Ad, Bd, C, channels)
    nd = len(channels)
    Qw = np.zeros((NX + nd, NX + nd))
    Qw[:NX, :NX] = p.q_plant * np.eye(NX)
    Qw[NX:, NX:] = p.gain_scale ** 2 * np.eye(nd)
    R = p.r_meas * np.eye(NY)
    M, L, P = kalman_gains(Aa, Ca, Qw, R)
    idx = list(range(NX)) + [NX + c for c in channels]
    A8, B8, C8 = augment_output_disturbance(Ad, Bd, C, range(NY))
    M8 = np.zeros((NXA, NY))
    M8[idx, :] = M
    return {"channels": channels, "Ad": Ad, "Bd": Bd, "A8": A8, "B8": B8, "C8": C8, "M8": M8,
            "Aa": Aa, "Ca": Ca, "M": M, "L": L, "P": P}


class KalmanEstimator(Block):
    """Steady-state Kalman estimator, MATLAB MPC default form (see module docstring).

    STATE: ``x_post`` (x^(k-1|k-1), 8), ``started`` (False until the first update, when the prior
    is ``xhat0`` instead of the time update).
    """

    DESCRIPTION = ("MATLAB-MPC-style steady-state Kalman estimator with integrated-white-noise "
                   "output disturbances (AUV Squid pitch MPC)")
    INPUTS = (
        Port("y_m", "input", _UNITS4, "measured outputs [u, q, w, theta] at the current sample", 0.0, 4),
        Port("u_prev", "input", "N", "MV dT1 applied over the previous sample interval u(k-1); "
             "connect from the MPC output u with delay = 1, initial = 0"),
    )
    OUTPUTS = (
        Port("x_hat", "output", _UNITS4 * 2,
             "filtered estimate x^(k|k) = [u, q, w, theta (plant states); d_u, d_q, d_w, d_theta "
             "(output disturbances added to the measured outputs)]", 0.0, 8, ("y_m", "u_prev")),
        Port("y_hat", "output", _UNITS4, "filtered output estimate [u, q, w, theta] = x_p + d",
             0.0, 4, ("y_m", "u_prev")),
    )
    Params = EstimatorParams
    STATE = ("x_post", "started")

    def __init__(self, params=None, **overrides):
        super().__init__(params, **overrides)
        d = estimator_design(self.p)
        self.design = d
        self._A, self._B, self._C, self._M = d["A8"], d["B8"], d["C8"], d["M8"]
        self._xhat0 = np.array(self.p.xhat0, float)

    def reset(self) -> None:
        self.x_post = np.zeros(NXA)
        self.started = False

    def _update(self, u) -> np.ndarray:
        if self.started:
            prior = self._A @ self.x_post + self._B * u[4]
        else:
            prior = self._xhat0
        return prior + self._M @ (u[0:4] - self._C @ prior)

    def outputs(self, t, u):
        x = self._update(u)
        y = np.empty(NXA + NY)
        y[:NXA] = x
        y[NXA:] = x[:NX] + x[NX:]
        return y

    def advance(self, t, dt, u):
        if abs(dt - self.p.Ts) > 1e-9 * self.p.Ts:
            raise BlockError(f"communication step expected Ts = {self.p.Ts} s, got {dt} s")
        x = self._update(u)
        if not np.all(np.isfinite(x)):
            raise BlockError(f"estimate is not finite at t = {t}: {x}")
        self.x_post = x
        self.started = True


__all__ = ["kalman_gains", "estimator_design", "EstimatorParams", "KalmanEstimator", "STATE_ORDER"]
