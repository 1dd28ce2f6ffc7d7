"""Set-point reference model: a third-order low-pass filter per channel (Fossen 2021).

For each of the three channels (north, east, heading) the desired state follows the set-point r
through a first-order low-pass in cascade with a mass-damper-spring (Fossen 2021):

    eta_d / r = omega^3 / ((s + omega)(s^2 + 2 zeta omega s + omega^2))

i.e. eta_d''' + (2 zeta + 1) omega eta_d'' + (2 zeta + 1) omega^2 eta_d' + omega^3 eta_d = omega^3 r,
discretised exactly for the held set-point (the matrix exponential of the augmented system, per
step size), so the step response is the analytic one at every communication point: for zeta = 1,
eta_d(t) = r (1 - e^{-omega t} (1 + omega t + (omega t)^2 / 2)). The set-point r is the input
(a step, a table of set-points, a scenario source); eta_d, its rate and acceleration are the
feed-forward of a DP or heading controller. The heading channel is filtered as given (not wrapped).

| port | dir | size | unit | meaning |
|---|---|---|---|---|
| r | in | 3 | m, m, rad | set-point [north, east, heading] |
| eta_d | out | 3 | m, m, rad | desired position |
| eta_d_dot | out | 3 | m/s, m/s, rad/s | its rate (NED) |
| eta_d_ddot | out | 3 | m/s2, m/s2, rad/s2 | its acceleration (NED) |

Outputs depend on the state only. State: ``x`` (9: [eta_d, eta_d', eta_d''] per channel).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from components.core.block import Block, ParameterError, Port, check_finite, param

_POS = ("m", "m", "rad")


def channel_matrices(omega: float, zeta: float) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of x = [eta_d, eta_d', eta_d''] with x' = A x + B r."""
    w = omega
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-w ** 3, -(2 * zeta + 1) * w * w, -(2 * zeta + 1) * w]])
    return A, np.array([0.0, 0.0, w ** 3])


@dataclass(frozen=True)
class SetpointReferenceParams:
    omega: tuple = param((0.1, 0.1, 0.1), "rad/s", "bandwidth omega > 0 per channel [north, east, heading]")
    zeta: tuple = param((1.0, 1.0, 1.0), "1", "relative damping zeta > 0 per channel")
    eta0: tuple = param((0.0, 0.0, 0.0), "", "initial desired position [m, m, rad] (at rest)")

    def __post_init__(self):
        for name in ("omega", "zeta", "eta0"):
            v = getattr(self, name)
            if len(v) != 3:
                raise ParameterError(f"{name}: expected 3 values (north, east, heading), got {len(v)}")
            check_finite(name, v)
        for name in ("omega", "zeta"):
            if not all(x > 0 for x in getattr(self, name)):
                raise ParameterError(f"{name}: expected values > 0, got {getattr(self, name)!r}")


class SetpointReference(Block):
    """Third-order reference model per channel, exact discretisation (state: ``x``)."""

    DESCRIPTION = "Set-point reference model: third-order low-pass per channel (Fossen 2021), exact steps"
    Params = SetpointReferenceParams
    INPUTS = (Port("r", "input", _POS, "set-point [north, east, heading]", 0.0, 3),)
    OUTPUTS = (
        Port("eta_d", "output", _POS, "desired position [north, east, heading]", 0.0, 3, ()),
        Port("eta_d_dot", "output", ("m/s", "m/s", "rad/s"), "desired velocity in NED", 0.0, 3, ()),
        Port("eta_d_ddot", "output", ("m/s2", "m/s2", "rad/s2"), "desired acceleration in NED", 0.0, 3, ()),
    )
    STATE = ("x",)

    def reset(self):
        self.x = np.zeros(9)
        self.x[0:3] = self.p.eta0
        self._dt = None

    def _discretise(self, dt: float) -> None:
        from scipy.linalg import expm

        self._Ad, self._Bd = [], []
        for i in range(3):
            A, B = channel_matrices(self.p.omega[i], self.p.zeta[i])
            aug = np.zeros((4, 4))
            aug[:3, :3], aug[:3, 3] = A, B
            e = expm(aug * dt)
            self._Ad.append(e[:3, :3])
            self._Bd.append(e[:3, 3])
        self._dt = dt

    def outputs(self, t, u):
        return self.x.copy()

    def advance(self, t, dt, u):
        if dt != self._dt:
            self._discretise(dt)
        x = self.x.copy()
        for i in range(3):
            s = x[[i, 3 + i, 6 + i]]
            s = self._Ad[i] @ s + self._Bd[i] * float(u[i])
            x[i], x[3 + i], x[6 + i] = s
        self.x = x
