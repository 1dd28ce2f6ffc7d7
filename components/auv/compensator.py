"""Predefined-time anti-saturation auxiliary system (spec auv_gnppc.md §4.5, paper eqs. 62-63).

[reconstructed]:

    lambda_dot = -Psi_lambda(lambda) + M0^-1 Delta_tau,  lambda(0) = 0                  (62)
    Psi_lambda = K_lambda lambda + Phi_p(lambda; T_lambda)                                (63)

driven by the saturation error Delta_tau = sat(tau_c) - tau_c (the generic saturation block's
``delta`` output). When saturation ends (Delta_tau = 0), lambda returns to 0 within the
predefined time T_lambda. M0 is the nominal inertia (``nominal_factor`` x the ODIN values).
Both outputs are functions of the state only, so the controller (which reads lambda and
Psi_lambda) and the saturation block may be stepped before it in the same sample: the spec's
update order (tau_c, then sat, then Delta_tau, then integrate lambda).

Integration: ``n_sub`` explicit Euler sub-steps per communication step with Delta_tau held
(default 1: the discrete compensator at the controller's sample, like the observer).

| port        | dir | size | unit           | meaning                                        |
|-------------|-----|------|----------------|------------------------------------------------|
| delta_tau   | in  | 6    | N.m x3, N x3   | sat(tau_c) - tau_c                             |
| lambda      | out | 6    | rad/s, m/s     | compensator state (order and units of xi)      |
| psi_lambda  | out | 6    | rad/s2, m/s2   | K_lambda lambda + Phi_p(lambda; T_lambda)      |

State: ``_lam`` (6 floats).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from components.core.block import Block, ParameterError, Port, check_count, check_positive, param

from .model import InertiaParams, RigidBody, check_nominal_factor, nominal_factor_param
from .ppc import PhiP

__all__ = ["AuvCompensator"]

_V = "[p, q, r (rad/s); u, v, w (m/s)] body axes"


class AuvCompensator(Block):
    """Predefined-time saturation compensator lambda (eqs. 62-63)."""

    DESCRIPTION = "Predefined-time anti-saturation auxiliary system of the AUV PPC controller (eqs. 62-63)"

    @dataclass(frozen=True)
    class Params(InertiaParams):
        nominal_factor: float = nominal_factor_param()
        k_lambda: tuple = param((1.0,) * 6, "1/s", "gains K_lambda (diagonal, order of xi)")
        T_lambda: float = param(2.0, "s", "compensator predefined time T_lambda [reconstructed]")
        p: float = param(0.3, "1", "predefined-time exponent p in (0, 1)")
        n_sub: int = param(1, "1", "explicit Euler sub-steps per communication step (1: discrete at the sample)")

        def __post_init__(self) -> None:
            super().__post_init__()
            check_nominal_factor(self.nominal_factor)
            if len(self.k_lambda) != 6:
                raise ParameterError(f"k_lambda: expected 6 diagonal gains, got {len(self.k_lambda)}")
            check_positive("k_lambda", self.k_lambda)
            check_positive("T_lambda", self.T_lambda)
            if not (0.0 < self.p < 1.0):
                raise ParameterError(f"p: expected a value in (0, 1), got {self.p!r}")
            check_count("n_sub", self.n_sub)

    INPUTS = (
        Port("delta_tau", "input", ("N.m",) * 3 + ("N",) * 3,
             "saturation error sat(tau_c) - tau_c, [torque (N.m); force (N)] body axes", size=6),
    )
    OUTPUTS = (
        Port("lambda", "output", ("rad/s",) * 3 + ("m/s",) * 3, "compensator state lambda, " + _V, size=6,
             depends_on=()),
        Port("psi_lambda", "output", ("rad/s2",) * 3 + ("m/s2",) * 3,
             "Psi_lambda = K_lambda lambda + Phi_p(lambda; T_lambda), order of xi", size=6, depends_on=()),
    )
    STATE = ("_lam",)

    def reset(self) -> None:
        p = self.p
        self._Minv = RigidBody(p, p.nominal_factor).Minv
        self._phi = PhiP(p.p, p.T_lambda, 6)
        self._lam = [0.0] * 6
        self._y = np.zeros(12)

    def outputs(self, t: float, u: np.ndarray) -> np.ndarray:
        y = self._y
        lam, k, phi = self._lam, self.p.k_lambda, self._phi
        for i in range(6):
            y[i] = lam[i]
            y[6 + i] = k[i] * lam[i] + phi(lam[i])
        return y.copy()

    def advance(self, t: float, dt: float, u: np.ndarray) -> None:
        d = u.tolist()
        lam = self._lam
        if not any(d) and not any(lam):
            return  # lambda stays at the origin: skip the arithmetic (the common unsaturated case)
        k, phi, Mi = self.p.k_lambda, self._phi, self._Minv
        k1, k2, a1, a2 = phi.k1, phi.k2, phi.a1, phi.a2
        n = self.p.n_sub
        h = dt / n
        out = []
        for i in range(6):
            li, ki, fi = lam[i], k[i], Mi[i] * d[i]
            for _ in range(n):
                al = abs(li)
                if al > 0.0:
                    ph = k1 * al ** a1 + k2 * al ** a2
                    if li < 0.0:
                        ph = -ph
                else:
                    ph = 0.0
                li += h * (fi - ki * li - ph)
            out.append(li)
        self._lam = out
