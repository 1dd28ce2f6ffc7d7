"""Heading autopilot: PID by pole placement with a third-order reference model (Fossen 2021, Ch. 15.3 and 12.1).

For the yaw model m r' + d r + k psi = tau_N (a first-order Nomoto model with m = T/K, d = 1/K),
pole placement at the natural frequency w_n with relative damping zeta gives (MSS
``PIDpolePlacement``; PythonVehicleSimulator, MIT)

    K_p = m w_n^2 - k,   K_d = 2 zeta w_n m - d,   K_i = (w_n / 10) K_p
    tau_N = -K_p (psi - psi_d) - K_d (r - r_d) - K_i z,   z' = psi - psi_d

and the reference model (a low-pass filter of third order, Fossen eq. 12.12, velocity limited)

    j_d = w_d^3 (psi_ref - psi_d) - (2 zeta_d + 1) w_d^2 r_d - (2 zeta_d + 1) w_d a_d
    psi_d+ = psi_d + h r_d,   r_d+ = sat(r_d + h a_d, r_max),   a_d+ = a_d + h j_d

all states updated by forward Euler at the communication step h, as the published autopilot
does. The error is not wrapped (as published): psi and psi_ref are continuous angles.

| port | dir | unit | meaning |
|---|---|---|---|
| psi | in | rad | measured heading |
| r | in | rad/s | measured yaw rate |
| psi_ref | in | rad | heading set-point |
| tau_N | out | N.m | commanded yaw moment (feedthrough from psi and r) |
| psi_d, r_d, a_d | out | rad, rad/s, rad/s2 | reference model states (state only) |

State: ``z`` (integral), ``x_d`` = [psi_d, r_d, a_d].
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import Block, Port, check_finite_number, check_positive, param


@dataclass(frozen=True)
class HeadingPpParams:
    m: float = param(41.4, "kg.m2", "moment of inertia in yaw with added mass m = T/K (default: the Otter)")
    d: float = param(41.4, "N.m.s/rad", "linear yaw damping d = 1/K")
    k: float = param(0.0, "N.m/rad", "yaw spring stiffness k")
    w_n: float = param(2.5, "rad/s", "closed-loop natural frequency w_n")
    zeta: float = param(1.0, "1", "closed-loop relative damping ratio")
    ki_ratio: float = param(0.1, "1", "K_i = ki_ratio w_n K_p")
    w_d: float = param(0.5, "rad/s", "reference model natural frequency w_d")
    zeta_d: float = param(1.0, "1", "reference model relative damping ratio")
    r_max: float = param(10.0 * math.pi / 180.0, "rad/s", "reference model yaw-rate limit")

    def __post_init__(self):
        for name in ("m", "w_n", "zeta", "w_d", "zeta_d", "r_max"):
            check_positive(name, getattr(self, name))
        check_positive("ki_ratio", self.ki_ratio, allow_zero=True)
        check_finite_number("d", self.d)
        check_finite_number("k", self.k)


class HeadingPpAutopilot(Block):
    """Heading PID by pole placement with a third-order reference model (states ``z``, ``x_d``)."""

    DESCRIPTION = "Heading autopilot: PID by pole placement (Fossen 2021, Ch. 15.3) with a 3rd-order reference model"
    Params = HeadingPpParams
    INPUTS = (
        Port("psi", "input", "rad", "measured heading psi", 0.0),
        Port("r", "input", "rad/s", "measured yaw rate r", 0.0),
        Port("psi_ref", "input", "rad", "heading set-point psi_ref", 0.0),
    )
    OUTPUTS = (
        Port("tau_N", "output", "N.m", "commanded yaw moment", 0.0, 1, ("psi", "r")),
        Port("psi_d", "output", "rad", "reference model heading psi_d", 0.0, 1, ()),
        Port("r_d", "output", "rad/s", "reference model yaw rate r_d", 0.0, 1, ()),
        Port("a_d", "output", "rad/s2", "reference model yaw acceleration a_d", 0.0, 1, ()),
    )
    STATE = ("z", "x_d")

    def reset(self):
        p = self.p
        self.Kp = p.m * p.w_n ** 2 - p.k
        self.Kd = p.m * 2.0 * p.zeta * p.w_n - p.d
        self.Ki = p.ki_ratio * p.w_n * self.Kp
        self.z = 0.0
        self.x_d = [0.0, 0.0, 0.0]

    def outputs(self, t, u):
        psi_d, r_d, a_d = self.x_d
        tau = -self.Kp * (float(u[0]) - psi_d) - self.Kd * (float(u[1]) - r_d) - self.Ki * self.z
        return np.array([tau, psi_d, r_d, a_d])

    def advance(self, t, dt, u):
        p = self.p
        psi_d, r_d, a_d = self.x_d
        self.z += dt * (float(u[0]) - psi_d)
        c = 2.0 * p.zeta_d + 1.0
        j_d = p.w_d ** 3 * (float(u[2]) - psi_d) - c * p.w_d ** 2 * r_d - c * p.w_d * a_d
        r_new = min(max(r_d + dt * a_d, -p.r_max), p.r_max)
        self.x_d = [psi_d + dt * r_d, r_new, a_d + dt * j_d]
