"""Nonlinear passive observer with wave filtering for DP (Fossen and Strand 1999).

T. I. Fossen and J. P. Strand, "Passive nonlinear observer design for ships using Lyapunov methods:
full-scale experiments with a supply vessel", Automatica 35 (1999) 3-16; also in Fossen (2021).
From the measured position and heading y = [N, E, psi] (low-frequency motion plus first-order
wave motion) and the commanded load tau:

    xi_hat'  = A_w xi_hat + K1 y~                      (wave model, 6 states)
    eta_hat' = R(y3) nu_hat + K2 y~                    (low-frequency position, NED)
    b_hat'   = -T_b^-1 b_hat + K3 y~                   (bias: slowly varying loads, NED)
    M nu_hat' = -D nu_hat + R(y3)^T b_hat + tau + R(y3)^T K4 y~
    y~ = y - eta_hat - C_w xi_hat   (the heading element wrapped to (-pi, pi])

with A_w = [[0, I], [-Omega^2, -2 Lambda Omega]], C_w = [0, I], Omega = diag(omega_0),
Lambda = diag(lambda) (the wave spectrum's peak frequency and relative damping), and the gains of
Fossen and Strand's notch/low-pass design (as in Fossen 2021):

    K1 = [diag(-2 (zeta_n - lambda) omega_c / omega_0); diag(2 omega_0 (zeta_n - lambda))],  K2 = diag(omega_c)

so that each channel's wave-to-estimate transfer has a notch at omega_0 (zeta_n > lambda) and a
low-pass cut-off omega_c > omega_0. K3 and K4 (diagonal) set the bias and velocity loops;
passivity asks 1/T_b << K3/K4 < omega_0 < omega_c per channel (checked).
R is the yaw rotation of the measured heading y3, as in the paper. While the ``valid`` input is 0
(a GNSS dropout, :mod:`components.sensors.navigation`) the injection y~ is set to zero and R uses
the estimated heading: the observer dead-reckons on its model (Fossen 2021). RK4 with ``n_sub``
sub-steps.

| port | dir | size | unit | meaning |
|---|---|---|---|---|
| y | in | 3 | m, m, rad | measured [north, east, heading] |
| tau | in | 3 | N, N, N.m | commanded (or allocated) load, body axes |
| valid | in | 1 | 1 | 1: y is a measurement; 0: none (dead reckoning) |
| eta_hat | out | 3 | m, m, rad | low-frequency position estimate (heading wrapped) |
| nu_hat | out | 3 | m/s, m/s, rad/s | low-frequency velocity estimate, body axes |
| b_hat | out | 3 | N, N, N.m | bias estimate, NED |
| eta_w_hat | out | 3 | m, m, rad | wave-frequency position estimate C_w xi_hat |

Outputs depend on the state only. State: ``x`` = [xi_hat (6), eta_hat, b_hat, nu_hat] (15).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import Block, ParameterError, Port, check_count, check_finite, param
from components.core.integrate import rk4

_POS = ("m", "m", "rad")


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


def rhs(t, x, u, p):
    """Observer dynamics x' for x = [xi (6), eta (3), b (3), nu (3)], u = [y (3), tau (3), valid]."""
    om, lam, k1a, k1b, k2, k3, k4, tb = p.om, p.lam, p.k1a, p.k1b, p.k2, p.k3, p.k4, p.tb_inv
    if u[6] >= 0.5:
        psi = u[2]
        yt = [u[0] - x[6] - x[3], u[1] - x[7] - x[4], _wrap(u[2] - x[8] - x[5])]
    else:     # no measurement: dead reckoning on the model, heading from the estimate
        psi = x[8] + x[5]
        yt = [0.0, 0.0, 0.0]
    c, s = math.cos(psi), math.sin(psi)
    dx = [0.0] * 15
    for i in range(3):
        dx[i] = x[3 + i] + k1a[i] * yt[i]
        dx[3 + i] = -om[i] * om[i] * x[i] - 2.0 * lam[i] * om[i] * x[3 + i] + k1b[i] * yt[i]
        dx[9 + i] = -tb[i] * x[9 + i] + k3[i] * yt[i]
    nu = x[12:15]
    dx[6] = c * nu[0] - s * nu[1] + k2[0] * yt[0]
    dx[7] = s * nu[0] + c * nu[1] + k2[1] * yt[1]
    dx[8] = nu[2] + k2[2] * yt[2]
    # R^T (b + K4 y~) in body axes
    g = [x[9] + k4[0] * yt[0], x[10] + k4[1] * yt[1], x[11] + k4[2] * yt[2]]
    gb = [c * g[0] + s * g[1], -s * g[0] + c * g[1], g[2]]
    f = [u[3 + i] + gb[i] - sum(p.D[i][j] * nu[j] for j in range(3)) for i in range(3)]
    dnu = [sum(p.Minv[i][j] * f[j] for j in range(3)) for i in range(3)]
    dx[12:15] = dnu
    return dx


@dataclass(frozen=True)
class PassiveObserverParams:
    M: tuple = param((6.0e6, 0.0, 0.0, 0.0, 8.0e6, 0.0, 0.0, 0.0, 4.0e9), "",
                     "system inertia M = M_RB + M_A, 3x3 row-major [kg, kg.m; kg.m, kg.m2] (illustrative)")
    D: tuple = param((1.0e5, 0.0, 0.0, 0.0, 2.0e5, 0.0, 0.0, 0.0, 1.0e8), "",
                     "linear damping D, 3x3 row-major [N.s/m, N.s; N.s, N.m.s] (illustrative)")
    omega_0: tuple = param((0.8, 0.8, 0.8), "rad/s", "wave model peak frequencies omega_0 per channel")
    lam: tuple = param((0.1, 0.1, 0.1), "1", "wave model relative damping lambda per channel")
    zeta_n: tuple = param((1.0, 1.0, 1.0), "1", "notch damping zeta_n > lambda per channel")
    omega_c: tuple = param((1.1, 1.1, 1.1), "rad/s", "low-pass cut-off omega_c > omega_0 per channel")
    K3: tuple = param((1.0e4, 1.0e4, 1.0e7), "", "bias gains [N/(m.s), N/(m.s), N.m/(rad.s)]")
    K4: tuple = param((1.0e5, 1.0e5, 1.0e8), "", "velocity-injection gains [N/m, N/m, N.m/rad]")
    T_b: tuple = param((1000.0, 1000.0, 1000.0), "s", "bias time constants T_b per channel")
    eta0: tuple = param((0.0, 0.0, 0.0), "", "initial position estimate [m, m, rad]")
    n_sub: int = param(1, "1", "RK4 sub-steps per communication step")

    def __post_init__(self):
        for name in ("M", "D"):
            v = getattr(self, name)
            if len(v) != 9:
                raise ParameterError(f"{name}: expected 9 values (3x3 row-major), got {len(v)}")
            check_finite(name, v)
        M = np.asarray(self.M, float).reshape(3, 3)
        if not (np.allclose(M, M.T) and np.all(np.linalg.eigvalsh(M) > 0)):
            raise ParameterError(f"M: expected a symmetric positive definite inertia, got {self.M!r}")
        for name in ("omega_0", "lam", "zeta_n", "omega_c", "K3", "K4", "T_b", "eta0"):
            v = getattr(self, name)
            if len(v) != 3:
                raise ParameterError(f"{name}: expected 3 values (north, east, heading), got {len(v)}")
            check_finite(name, v)
        for name in ("omega_0", "omega_c", "K3", "K4", "T_b"):
            if not all(x > 0 for x in getattr(self, name)):
                raise ParameterError(f"{name}: expected values > 0, got {getattr(self, name)!r}")
        for i in range(3):
            if not self.zeta_n[i] > self.lam[i] >= 0:
                raise ParameterError(f"zeta_n, lam: expected zeta_n > lam >= 0 (a notch), got {self.zeta_n[i]!r}, "
                                     f"{self.lam[i]!r} in channel {i + 1}")
            ratio = self.K3[i] / self.K4[i]
            if not (1.0 / self.T_b[i] < ratio < self.omega_0[i] < self.omega_c[i]):
                raise ParameterError(f"K3, K4, T_b, omega_0, omega_c: expected 1/T_b < K3/K4 < omega_0 < omega_c "
                                     f"(passivity), got 1/T_b = {1.0 / self.T_b[i]:.3g}, K3/K4 = {ratio:.3g}, "
                                     f"omega_0 = {self.omega_0[i]!r}, omega_c = {self.omega_c[i]!r} in channel {i + 1}")
        check_count("n_sub", self.n_sub)


class _Gains:
    """The rhs's constants as plain lists (cheap to read in the RK4 stages)."""

    def __init__(self, p: PassiveObserverParams):
        self.om, self.lam = list(p.omega_0), list(p.lam)
        self.k1a = [-2.0 * (p.zeta_n[i] - p.lam[i]) * p.omega_c[i] / p.omega_0[i] for i in range(3)]
        self.k1b = [2.0 * p.omega_0[i] * (p.zeta_n[i] - p.lam[i]) for i in range(3)]
        self.k2, self.k3, self.k4 = list(p.omega_c), list(p.K3), list(p.K4)
        self.tb_inv = [1.0 / v for v in p.T_b]
        self.D = np.asarray(p.D, float).reshape(3, 3).tolist()
        self.Minv = np.linalg.inv(np.asarray(p.M, float).reshape(3, 3)).tolist()


class PassiveObserver(Block):
    """Fossen-Strand passive observer: wave filtering, bias and velocity estimation (state: ``x``)."""

    DESCRIPTION = "Nonlinear passive DP observer with wave filtering and bias estimation (Fossen and Strand 1999)"
    Params = PassiveObserverParams
    INPUTS = (Port("y", "input", _POS, "measured [north, east, heading]", 0.0, 3),
              Port("tau", "input", ("N", "N", "N.m"), "commanded load in body axes [X, Y, N]", 0.0, 3),
              Port("valid", "input", "1", "1: y is a measurement; 0: none, dead reckoning on the model", 1.0))
    OUTPUTS = (
        Port("eta_hat", "output", _POS, "low-frequency position estimate [north, east, heading (wrapped)]", 0.0, 3, ()),
        Port("nu_hat", "output", ("m/s", "m/s", "rad/s"), "low-frequency body velocity estimate [u, v, r]",
             0.0, 3, ()),
        Port("b_hat", "output", ("N", "N", "N.m"), "bias estimate in NED [N, E, yaw]", 0.0, 3, ()),
        Port("eta_w_hat", "output", _POS, "wave-frequency position estimate C_w xi_hat", 0.0, 3, ()),
    )
    STATE = ("x",)

    def reset(self):
        self.x = [0.0] * 6 + [float(v) for v in self.p.eta0] + [0.0] * 6
        self._g = _Gains(self.p)

    def outputs(self, t, u):
        x = self.x
        return np.array([x[6], x[7], _wrap(x[8]), *x[12:15], *x[9:12], *x[3:6]])

    def advance(self, t, dt, u):
        self.x = rk4(rhs, t, self.x, [float(v) for v in u], self._g, dt, self.p.n_sub)
