"""Line-of-sight path following through waypoints (Fossen 2021, path following), with an optional integral term.

Straight segments between ``n_waypoints`` waypoints (x_k, y_k) (NED). On the segment from
waypoint k to k+1, with path angle pi_p = atan2(y_{k+1} - y_k, x_{k+1} - x_k), the along- and
cross-track errors of the position (x, y) are (Fossen 2021)

    x_e =  (x - x_k) cos pi_p + (y - y_k) sin pi_p
    y_e = -(x - x_k) sin pi_p + (y - y_k) cos pi_p      (> 0: to starboard of the path)

and the desired course is the lookahead-based LOS law, or its integral form ILOS
(Borhaug, Pavlov and Pettersen 2008, IEEE CDC) with kappa > 0:

    chi_d = pi_p - atan((y_e + kappa y_int) / Delta),
    y_int' = Delta y_e / (Delta^2 + (y_e + kappa y_int)^2)

With chi = chi_d and speed U, the kinematics give y_e' = -U y_e / sqrt(Delta^2 + y_e^2) (kappa =
0): y_e -> 0, and along the way sqrt(Delta^2 + y_e^2) - Delta ln((Delta + sqrt(Delta^2 + y_e^2))
/ |y_e|) decreases at exactly the rate U (the tests' oracle). The next segment is taken when the
remaining along-track distance is below ``R_switch`` (the circle of acceptance projected on the
path); the last segment is followed beyond its end. y_int is reset at each switch. For a vessel
without sideslip (a heading autopilot) psi_d = chi_d.

| port | dir | size | unit | meaning |
|---|---|---|---|---|
| eta | in | 3 | m, m, rad | vessel [north, east, heading] (heading unused) |
| psi_d | out | 1 | rad | desired course/heading in (-pi, pi] |
| y_e | out | 1 | m | cross-track error |
| x_e | out | 1 | m | along-track distance from the segment's first waypoint |
| segment | out | 1 | 1 | index of the active segment (1 = waypoints 1 to 2) |

psi_d, y_e and x_e depend on eta; segment on the state. State: ``k`` (segment), ``y_int``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import Block, ParameterError, Port, check_count, check_finite, param

N_WAYPOINTS = 8


@dataclass(frozen=True)
class LosGuidanceParams:
    x_wp: tuple = param((0.0, 100.0, 200.0, 200.0, 200.0, 200.0, 200.0, 200.0), "m",
                        f"waypoints north (the first n_waypoints of {N_WAYPOINTS} are used)")
    y_wp: tuple = param((0.0, 0.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0), "m",
                        f"waypoints east (the first n_waypoints of {N_WAYPOINTS} are used)")
    n_waypoints: int = param(3, "1", f"number of waypoints used, 2 to {N_WAYPOINTS}")
    Delta: float = param(10.0, "m", "lookahead distance Delta > 0")
    R_switch: float = param(5.0, "m", "switch to the next segment when the along-track distance left < R_switch")
    kappa: float = param(0.0, "1", "integral gain kappa >= 0 of ILOS (0: proportional LOS)")

    def __post_init__(self):
        for name in ("x_wp", "y_wp"):
            v = getattr(self, name)
            if len(v) != N_WAYPOINTS:
                raise ParameterError(f"{name}: expected {N_WAYPOINTS} values (pad by repeating), got {len(v)}")
            check_finite(name, v)
        check_count("n_waypoints", self.n_waypoints, 2)
        if self.n_waypoints > N_WAYPOINTS:
            raise ParameterError(f"n_waypoints: expected at most {N_WAYPOINTS}, got {self.n_waypoints!r}")
        for k in range(self.n_waypoints - 1):
            if self.x_wp[k] == self.x_wp[k + 1] and self.y_wp[k] == self.y_wp[k + 1]:
                raise ParameterError(f"x_wp, y_wp: expected distinct consecutive waypoints, waypoints {k + 1} and "
                                     f"{k + 2} coincide")
        if not (self.Delta > 0 and math.isfinite(self.Delta)):
            raise ParameterError(f"Delta: expected a finite lookahead > 0 m, got {self.Delta!r}")
        for name in ("R_switch", "kappa"):
            v = getattr(self, name)
            if not (v >= 0 and math.isfinite(v)):
                raise ParameterError(f"{name}: expected a finite value >= 0, got {v!r}")


class LosGuidance(Block):
    """Waypoint LOS / ILOS guidance: desired course from the cross-track error (state: ``k``, ``y_int``)."""

    DESCRIPTION = "LOS path following through waypoints (lookahead-based), optional integral LOS"
    Params = LosGuidanceParams
    INPUTS = (Port("eta", "input", ("m", "m", "rad"), "vessel [north, east, heading] (heading unused)", 0.0, 3),)
    OUTPUTS = (
        Port("psi_d", "output", "rad", "desired course/heading in (-pi, pi]", 0.0, 1, ("eta",)),
        Port("y_e", "output", "m", "cross-track error (> 0: starboard of the path)", 0.0, 1, ("eta",)),
        Port("x_e", "output", "m", "along-track distance from the segment's first waypoint", 0.0, 1, ("eta",)),
        Port("segment", "output", "1", "active segment (1: waypoints 1 to 2)", 1.0, 1, ()),
    )
    STATE = ("k", "y_int")

    def reset(self):
        self.k = 0
        self.y_int = 0.0

    def _errors(self, k: int, x: float, y: float) -> tuple[float, float, float, float]:
        p = self.p
        dx, dy = p.x_wp[k + 1] - p.x_wp[k], p.y_wp[k + 1] - p.y_wp[k]
        pi_p = math.atan2(dy, dx)
        c, s = math.cos(pi_p), math.sin(pi_p)
        ex, ey = x - p.x_wp[k], y - p.y_wp[k]
        return pi_p, ex * c + ey * s, -ex * s + ey * c, math.hypot(dx, dy)

    def outputs(self, t, u):
        pi_p, x_e, y_e, _ = self._errors(self.k, float(u[0]), float(u[1]))
        chi = pi_p - math.atan((y_e + self.p.kappa * self.y_int) / self.p.Delta)
        return np.array([math.atan2(math.sin(chi), math.cos(chi)), y_e, x_e, float(self.k + 1)])

    def advance(self, t, dt, u):
        p = self.p
        x, y = float(u[0]), float(u[1])
        _, x_e, y_e, length = self._errors(self.k, x, y)
        if p.kappa > 0:
            # integral of the held y_e over the step (explicit: y_e is an input held over dt)
            self.y_int += dt * p.Delta * y_e / (p.Delta ** 2 + (y_e + p.kappa * self.y_int) ** 2)
        if self.k < p.n_waypoints - 2 and length - x_e < p.R_switch:
            self.k += 1
            self.y_int = 0.0
