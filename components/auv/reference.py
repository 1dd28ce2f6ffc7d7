"""Desired trajectory g_d(t) = (R_d, b_d) with its body velocities (spec auv_gnppc.md §5.2).

[reconstructed] helix in NED (paper: a desired position is given and the desired attitude is
derived from it; Cases 1-3 share it):

    b_d(t) = b_c + [r sin(w t), r - r cos(w t), c t]          (r radius, w turn rate, c climb rate)

Attitude aligned with the path tangent: yaw psi_d = atan2(y_dot, x_dot) = w t (+ psi_c when
w < 0 the helix turns the other way), pitch theta_d = -atan2(z_dot, |(x_dot, y_dot)|) constant,
roll 0, R_d = R_z(psi_d) R_y(theta_d). Left-trivialised velocity xi_d = [Omega_d; nu_d]:

    Omega_d = R_y(theta_d)^T [0, theta_dot, psi_dot] = [-w sin theta_d, 0, w cos theta_d]
    nu_d    = R_d^T b_d_dot = [sqrt(r^2 w^2 + c^2), 0, 0]

and, because speed, climb and turn rate are constant, Omega_d_dot = nu_d_dot = 0. Every output
depends on time only (no inputs).

| port       | size | unit            | meaning                                               |
|------------|------|-----------------|-------------------------------------------------------|
| R_d        | 9    | 1               | desired rotation body->NED, row-major                 |
| b_d        | 3    | m               | desired NED position                                  |
| xi_d       | 6    | rad/s, m/s      | desired body velocity [Omega_d; nu_d]                 |
| xi_d_dot   | 6    | rad/s2, m/s2    | its time derivative in the desired body frame         |
| euler_d    | 3    | rad             | Z-Y-X Euler angles of R_d (roll, pitch, yaw)          |
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import Block, ParameterError, Port, check_finite, param

from .model import grid_time

__all__ = ["AuvReference"]

_VEL = "[p, q, r (rad/s); u, v, w (m/s)] in the desired body frame"


class AuvReference(Block):
    """Helical reference with tangent-aligned attitude and analytic derivatives (docs/seeds/auv.md §5.2)."""

    DESCRIPTION = "Helical SE(3) reference trajectory with tangent attitude and its body velocities (docs/seeds/auv.md §5.2)"

    @dataclass(frozen=True)
    class Params:
        radius: float = param(4.0, "m", "helix radius r [reconstructed]")
        turn_rate: float = param(0.1, "rad/s", "helix angular rate w (yaw rate of the tangent) [reconstructed]")
        climb_rate: float = param(0.1, "m/s", "constant descent rate c along NED down (z_d = c t) [reconstructed]")
        b_c: tuple = param((0.0, 0.0, 0.0), "m", "offset of the helix start point in NED (north, east, down)")

        def __post_init__(self) -> None:
            check_finite("radius", self.radius)
            if self.radius < 0.0:
                raise ParameterError(f"radius: expected a value >= 0, got {self.radius!r}")
            check_finite("turn_rate", self.turn_rate)
            check_finite("climb_rate", self.climb_rate)
            if len(self.b_c) != 3:
                raise ParameterError(f"b_c: expected 3 values, got {len(self.b_c)}")
            check_finite("b_c", self.b_c)
            if self.radius * self.turn_rate == 0.0:
                raise ParameterError("radius, turn_rate: expected a non-zero horizontal speed r*w "
                                     f"(the tangent heading is undefined), got r={self.radius}, w={self.turn_rate}")

    INPUTS = ()
    OUTPUTS = (
        Port("R_d", "output", "1", "desired attitude R_d (body->NED), row-major R11,R12,...,R33", size=9,
             start=(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), depends_on=()),
        Port("b_d", "output", "m", "desired NED position (north, east, down)", size=3, depends_on=()),
        Port("xi_d", "output", ("rad/s",) * 3 + ("m/s",) * 3,
             "desired body velocity xi_d = [Omega_d; nu_d], xi_d^ = g_d^-1 g_d_dot, " + _VEL, size=6,
             depends_on=()),
        Port("xi_d_dot", "output", ("rad/s2",) * 3 + ("m/s2",) * 3,
             "time derivative of xi_d [Omega_d_dot; nu_d_dot] in the desired body frame", size=6, depends_on=()),
        Port("euler_d", "output", "rad", "Z-Y-X Euler angles of R_d (roll, pitch, yaw)", size=3, depends_on=()),
    )
    STATE = ()

    def reset(self) -> None:
        p = self.p
        r, w, c = p.radius, p.turn_rate, p.climb_rate
        hs = abs(r * w)
        self._theta = -math.atan2(c, hs)
        # heading of (x_dot, y_dot) = r w (cos wt, sin wt): psi = w t, plus pi when r w < 0
        self._psi0 = 0.0 if r * w > 0 else math.pi
        st, ct = math.sin(self._theta), math.cos(self._theta)
        self._xi_d = (-w * st, 0.0, w * ct, math.hypot(hs, c), 0.0, 0.0)
        self._y = np.zeros(self.n_outputs())

    def outputs(self, t: float, u: np.ndarray) -> np.ndarray:
        t = grid_time(t)
        p = self.p
        r, w, c = p.radius, p.turn_rate, p.climb_rate
        y = self._y
        s, co = math.sin(w * t), math.cos(w * t)
        psi = w * t + self._psi0
        cp, sp = math.cos(psi), math.sin(psi)
        th = self._theta
        ct, st = math.cos(th), math.sin(th)
        # R_z(psi) R_y(theta)
        y[0:9] = (cp * ct, -sp, cp * st, sp * ct, cp, sp * st, -st, 0.0, ct)
        y[9] = p.b_c[0] + r * s
        y[10] = p.b_c[1] + r - r * co
        y[11] = p.b_c[2] + c * t
        y[12:18] = self._xi_d
        y[18:24] = 0.0
        y[24] = 0.0
        y[25] = th
        y[26] = math.atan2(sp, cp)
        return y.copy()

    def advance(self, t: float, dt: float, u: np.ndarray) -> None:
        pass
