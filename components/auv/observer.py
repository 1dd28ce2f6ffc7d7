"""Predefined-time Luenberger-type disturbance observer (spec auv_gnppc.md §4.4, paper eqs. 55-56).

[reconstructed] on the nominal model M0 xi_dot = F0(g, xi) + tau_a + Delta:

    M0 z_o_dot = F0(g, xi) + tau_a + Delta_hat                                          (55)
    Delta_hat  = M0 [L e_o + Phi_po(e_o; T_o)],   e_o = xi - z_o                        (56)

so e_o_dot = M0^-1 (Delta - Delta_hat): Delta_hat -> Delta once the fast e_o dynamics settle
(practical predefined-time convergence, docs/seeds/auv.md §4.4 note). No disturbance bound is needed.
z_o is initialised with the first measured xi (e_o(0) = 0, Delta_hat(0) = 0).

Sampled use: ``advance`` holds g, xi and tau_a (ZOH) over the step, evaluates F0 once and
integrates z_o with ``n_sub`` explicit Euler sub-steps. The default ``n_sub = 1`` is the discrete
observer at the controller's sample (paper: fixed-step discrete at 0.01 s). It equals the
continuous observer driven by the model-predicted xi(t) = xi_k + (t - t_k) M0^-1 (F0 + tau_a +
Delta_hat) (e_o then stays constant over the step), whereas sub-steps with xi held attract z_o
to a stale xi; the spec's checks were measured with n_sub = 1. tau_a should be the *applied* (saturated)
wrench, i.e. the saturation block's output. Delta_hat depends on the current xi (feedthrough)
but not on tau_a, so the loop observer -> controller -> saturation -> observer has no algebraic
loop.

| port      | dir | size | unit         | meaning                                                 |
|-----------|-----|------|--------------|---------------------------------------------------------|
| R         | in  | 9    | 1            | measured attitude body->NED, row-major                  |
| xi        | in  | 6    | rad/s, m/s   | measured body velocity [Omega; nu]                      |
| tau_a     | in  | 6    | N.m x3, N x3 | applied (saturated) wrench                              |
| delta_hat | out | 6    | N.m x3, N x3 | estimate of the lumped uncertainty Delta (feedthrough xi)|
| e_o       | out | 6    | rad/s, m/s   | observer error xi - z_o (feedthrough xi)                |

State: ``_z`` (6 floats), ``_started`` (bool).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from components.core.block import Block, BlockError, ParameterError, Port, check_count, check_positive, param

from .model import ModelParams, RigidBody, check_nominal_factor, nominal_factor_param
from .ppc import PhiP

__all__ = ["AuvObserver"]

_W = "[torque Mx, My, Mz (N.m); force Fx, Fy, Fz (N)] in body axes"
_V = "[p, q, r (rad/s); u, v, w (m/s)] body axes"
WRENCH_UNITS = ("N.m",) * 3 + ("N",) * 3
VEL_UNITS = ("rad/s",) * 3 + ("m/s",) * 3


class AuvObserver(Block):
    """Predefined-time disturbance observer on the nominal AUV model."""

    DESCRIPTION = "Predefined-time Luenberger-type disturbance observer of the AUV lumped uncertainty (eqs. 55-56)"

    @dataclass(frozen=True)
    class Params(ModelParams):
        nominal_factor: float = nominal_factor_param()
        L: tuple = param((10.0,) * 6, "1/s", "observer gains L (diagonal, order of xi); keep L*dt << 2")
        p_o: float = param(0.3, "1", "predefined-time exponent p_o in (0, 1)")
        T_o: float = param(1.0, "s", "observer predefined time T_o [reconstructed]")
        n_sub: int = param(1, "1", "explicit Euler sub-steps of z_o per communication step (1: discrete observer)")

        def __post_init__(self) -> None:
            super().__post_init__()
            check_nominal_factor(self.nominal_factor)
            if len(self.L) != 6:
                raise ParameterError(f"L: expected 6 diagonal gains, got {len(self.L)}")
            check_positive("L", self.L)
            if not (0.0 < self.p_o < 1.0):
                raise ParameterError(f"p_o: expected a value in (0, 1), got {self.p_o!r}")
            check_positive("T_o", self.T_o)
            check_count("n_sub", self.n_sub)

    INPUTS = (
        Port("R", "input", "1", "measured attitude R (body->NED), row-major R11,R12,...,R33", size=9,
             start=(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)),
        Port("xi", "input", VEL_UNITS, "measured body velocity xi = [Omega; nu] " + _V, size=6),
        Port("tau_a", "input", WRENCH_UNITS, "applied (saturated) control wrench tau_a, " + _W, size=6),
    )
    OUTPUTS = (
        Port("delta_hat", "output", WRENCH_UNITS,
             "estimate of the lumped uncertainty Delta = (M0 - M) xi_dot + F - F0 + tau_d, " + _W, size=6,
             depends_on=("xi",)),
        Port("e_o", "output", VEL_UNITS, "observer error e_o = xi - z_o, " + _V, size=6, depends_on=("xi",)),
    )
    STATE = ("_z", "_started")

    def reset(self) -> None:
        p = self.p
        self._nom = RigidBody(p, p.nominal_factor)
        self._phi = PhiP(p.p_o, p.T_o, 6)
        self._z = [0.0] * 6
        self._started = False
        self._y = np.zeros(12)

    def outputs(self, t: float, u: np.ndarray) -> np.ndarray:
        y = self._y
        xi = u[9:15].tolist()
        if not self._started:
            y[:] = 0.0
            return y.copy()
        z, L, phi, M0 = self._z, self.p.L, self._phi, self._nom.M
        for i in range(6):
            eo = xi[i] - z[i]
            y[6 + i] = eo
            y[i] = M0[i] * (L[i] * eo + phi(eo))
        return y.copy()

    def advance(self, t: float, dt: float, u: np.ndarray) -> None:
        uu = u.tolist()
        R, xi, tau = uu[0:9], uu[9:15], uu[15:21]
        if not self._started:
            self._z = list(xi)
            self._started = True
        nom = self._nom
        F0 = nom.forces(R[6:9], xi)
        Mi = nom.Minv
        a = [Mi[i] * (F0[i] + tau[i]) for i in range(6)]
        L, phi = self.p.L, self._phi
        k1, k2, a1, a2 = phi.k1, phi.k2, phi.a1, phi.a2
        n = self.p.n_sub
        h = dt / n
        z = list(self._z)
        for i in range(6):
            zi, xii, ai, Li = z[i], xi[i], a[i], L[i]
            for _ in range(n):
                eo = xii - zi
                ae = abs(eo)
                if ae > 0.0:
                    ph = k1 * ae ** a1 + k2 * ae ** a2
                    if eo < 0.0:
                        ph = -ph
                else:
                    ph = 0.0
                zi += h * (ai + Li * eo + ph)
            z[i] = zi
        if not all(v == v and abs(v) < 1e300 for v in z):
            raise BlockError(f"observer state not finite at t = {t + dt:.6g} s")
        self._z = z
