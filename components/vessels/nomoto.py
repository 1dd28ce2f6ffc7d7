"""Nomoto yaw models of first and second order (Nomoto et al. 1957; Fossen 2021, Ch. 7.2).

    first order:   T r' + r = K delta,                                psi' = r
    second order:  T1 T2 r'' + (T1 + T2) r' + r = K (delta + T3 delta'),   psi' = r

psi is eta[6] and r is nu[6] of Fossen's vectors: these models have only the yaw DOF. Both are
linear, and the rudder angle is held over a communication step, so each step is the exact
zero-order-hold discretisation x+ = Ad x + Bd delta (the matrix exponential of [[A, B], [0, 0]] h,
computed once per step size); the step responses are then exact at the communication points:

    first order:   r(t) = K d (1 - e^{-t/T}),   psi(t) = K d (t - T (1 - e^{-t/T}))
    second order:  r(t) = K d [1 - (T1 - T3)/(T1 - T2) e^{-t/T1} - (T2 - T3)/(T2 - T1) e^{-t/T2}]

The second-order model is realised with the states [psi, w, w'] where T1 T2 w'' + (T1 + T2) w' +
w = delta and r = K (w + T3 w'), so a jump of delta moves r' but not r (no feedthrough).

| port | dir | unit | meaning |
|---|---|---|---|
| delta | in | rad | rudder angle |
| psi | out | rad | heading eta[6] (state only) |
| r | out | rad/s | yaw rate nu[6] (state only) |

State: ``x`` ([psi, r] or [psi, w, w']). The default constants are illustrative, of the order of
a 160 m cargo ship's, not a published identification: set them for the vessel at hand. The
first-order default is the usual low-frequency approximation T = T1 + T2 - T3 of the second.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from components.core.block import Block, ParameterError, Port, check_finite_number, check_positive, param

_IN = (Port("delta", "input", "rad", "rudder angle delta", 0.0),)
_OUT = (Port("psi", "output", "rad", "heading psi (eta[6])", 0.0, 1, ()),
        Port("r", "output", "rad/s", "yaw rate r (nu[6])", 0.0, 1, ()))


class _LinearYaw(Block):
    """x' = A x + B delta, [psi, r] = C x; exact zero-order hold (state ``x``)."""

    INPUTS = _IN
    OUTPUTS = _OUT
    STATE = ("x",)

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    def reset(self):
        self.A, self.B, self.C, self.x = self.matrices()
        self._dt = None

    def outputs(self, t, u):
        return self.C @ self.x

    def advance(self, t, dt, u):
        if dt != self._dt:
            n = len(self.x)
            aug = np.zeros((n + 1, n + 1))
            aug[:n, :n], aug[:n, n] = self.A, self.B
            e = expm(aug * dt)
            self._ad, self._bd, self._dt = e[:n, :n], e[:n, n], dt
        self.x = self._ad @ self.x + self._bd * float(u[0])


@dataclass(frozen=True)
class Nomoto1Params:
    T: float = param(107.3, "s", "Nomoto time constant T > 0 (default: T1 + T2 - T3 of the second-order defaults)")
    K: float = param(0.185, "1/s", "Nomoto gain K (r = K delta in steady state)")
    psi0: float = param(0.0, "rad", "initial heading")
    r0: float = param(0.0, "rad/s", "initial yaw rate")

    def __post_init__(self):
        check_positive("T", self.T)
        for name in ("K", "psi0", "r0"):
            check_finite_number(name, getattr(self, name))


class Nomoto1(_LinearYaw):
    """First-order Nomoto model T r' + r = K delta (state ``x`` = [psi, r])."""

    DESCRIPTION = "First-order Nomoto yaw model T r' + r = K delta, psi' = r (exact zero-order hold)"
    Params = Nomoto1Params

    def matrices(self):
        p = self.p
        a = np.array([[0.0, 1.0], [0.0, -1.0 / p.T]])
        b = np.array([0.0, p.K / p.T])
        return a, b, np.eye(2), np.array([p.psi0, p.r0])


@dataclass(frozen=True)
class Nomoto2Params:
    T1: float = param(118.0, "s", "time constant T1 > 0")
    T2: float = param(7.8, "s", "time constant T2 > 0")
    T3: float = param(18.5, "s", "zero time constant T3 >= 0")
    K: float = param(0.185, "1/s", "Nomoto gain K")
    psi0: float = param(0.0, "rad", "initial heading")
    r0: float = param(0.0, "rad/s", "initial (steady) yaw rate")

    def __post_init__(self):
        check_positive("T1", self.T1)
        check_positive("T2", self.T2)
        check_positive("T3", self.T3, allow_zero=True)
        for name in ("K", "psi0", "r0"):
            check_finite_number(name, getattr(self, name))
        if self.r0 != 0.0 and self.K == 0.0:
            raise ParameterError(f"r0: expected 0 when K = 0 (no steady yaw rate without gain), got {self.r0!r}")


class Nomoto2(_LinearYaw):
    """Second-order Nomoto model (state ``x`` = [psi, w, w'])."""

    DESCRIPTION = "Second-order Nomoto yaw model T1 T2 r'' + (T1+T2) r' + r = K (delta + T3 delta') (exact ZOH)"
    Params = Nomoto2Params

    def matrices(self):
        p = self.p
        t12 = p.T1 * p.T2
        a = np.array([[0.0, p.K, p.K * p.T3], [0.0, 0.0, 1.0], [0.0, -1.0 / t12, -(p.T1 + p.T2) / t12]])
        b = np.array([0.0, 0.0, 1.0 / t12])
        c = np.array([[1.0, 0.0, 0.0], [0.0, p.K, p.K * p.T3]])
        w0 = p.r0 / p.K if p.K != 0.0 else 0.0
        return a, b, c, np.array([p.psi0, w0, 0.0])
