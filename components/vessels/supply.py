"""Offshore supply vessel, L = 76.2 m: the 3-DOF DP model of Fossen, Sagatun and Sorensen (1996).

Fossen, Sagatun, Sorensen, "Identification of dynamically positioned ships", Control Engineering
Practice 4(3):369-376, 1996; Fossen (2021) App. D and Ch. 11.2. The data (bis-scaled M'' and
D'', thrust coefficients, thruster positions, limits) are those of the published model, as
Fossen's MSS toolbox and PythonVehicleSimulator (``supply.py``, MIT) give them.

Low-speed (DP) model in surge, sway and yaw, nu3 = [u, v, r], with the current through the
relative velocity nu_r = nu - nu_c (the current's own acceleration is not modelled, as in the
published model):

    M nu3' + D (nu3 - nu_c3) = tau3 + tau_ext,   M = m T^-1 M'' T^-1,   D = m sqrt(g/L) T^-1 D'' T^-1,
    T^-1 = diag(1, 1, L),                        tau3 = B (|n| n),   B = T_cfg diag(K)

with ``tau_ext`` the environment's load (Fossen's tau = tau_thr + tau_env: wind, wave drift, any
other external force) in body axes [X, Y, N], an input that is zero when not connected, and with
six fixed thrusters: two bow and two stern tunnel thrusters (sway force, yaw arms 30, 22,
-22, -30 m; K = 3.2 N/rpm^2, |n| <= 250 rpm: 200 kN each) and two main propellers (surge force,
at y = +-8 m; K = 31.2 N/rpm^2, |n| <= 160 rpm: 799 kN each). Shaft speeds follow
T_n n' = n_c - n (T_n = 1 s). Heave, roll and pitch stay at their initial values (0).

| port | dir | size | unit | meaning |
|---|---|---|---|---|
| n_c | in | 6 | rpm | commanded shaft speeds [bow 1, bow 2, stern 3, stern 4, main right 5, main left 6] |
| V_c | in | 1 | m/s | current speed |
| beta_c | in | 1 | rad | current direction (towards) |
| tau_ext | in | 3 | N, N, N.m | external load [X, Y, N] in body axes, added to the thrust (optional, 0) |
| eta | out | 6 | m, rad | NED pose [x, y, z, phi, theta, psi] (state only) |
| nu | out | 6 | m/s, rad/s | body velocities [u, v, w, p, q, r] (state only) |
| n | out | 6 | rpm | actual shaft speeds (state only) |

State: ``eta``, ``nu``, ``n`` (:mod:`components.vessels.vessel`, also for ``integrator``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import ParameterError, Port, check_positive, param
from components.vessels.kinematics import current_in_body
from components.vessels.vessel import (CURRENT_INPUTS, INTEGRATOR_DOC, RK4, ETA_DESC, ETA_UNITS, NU_DESC, NU_UNITS, ThrusterVessel,
                                       check_integrator, check_vector)

_ZERO6 = (0.0,) * 6


@dataclass(frozen=True)
class SupplyVesselParams:
    m: float = param(6000.0e3, "kg", "mass m")
    L: float = param(76.2, "m", "length between perpendiculars L (bis scaling)")
    g: float = param(9.81, "m/s2", "acceleration of gravity g")
    M_bis: tuple = param((1.1274, 0.0, 0.0, 0.0, 1.8902, -0.0744, 0.0, -0.0744, 0.1278), "1",
                         "bis-scaled mass matrix M'' (rigid body + added mass), 3x3 row-major [surge, sway, yaw]")
    D_bis: tuple = param((0.0358, 0.0, 0.0, 0.0, 0.1183, -0.0124, 0.0, -0.0041, 0.0308), "1",
                         "bis-scaled linear damping matrix D'', 3x3 row-major")
    K: tuple = param((3.2, 3.2, 3.2, 3.2, 31.2, 31.2), "N/rpm2", "thrust coefficients K_i: thrust_i = K_i |n_i| n_i")
    T_cfg: tuple = param((0.0, 0.0, 0.0, 0.0, 1.0, 1.0,
                          1.0, 1.0, 1.0, 1.0, 0.0, 0.0,
                          30.0, 22.0, -22.0, -30.0, -8.0, 8.0), "",
                         "thrust configuration matrix (3x6 row-major): unit force [X, Y] and yaw arm N (m) per thruster")
    n_max: tuple = param((250.0, 250.0, 250.0, 250.0, 160.0, 160.0), "rpm", "shaft speed limits |n_i| <= n_max_i")
    T_n: float = param(1.0, "s", "shaft speed time constant T_n")
    eta0: tuple = param(_ZERO6, "", "initial pose eta(0) [x, y, z (m), phi, theta, psi (rad)]")
    nu0: tuple = param(_ZERO6, "", "initial body velocities nu(0) [u, v, w (m/s), p, q, r (rad/s)]")
    integrator: str = param(RK4, "", INTEGRATOR_DOC)
    n_sub: int = param(1, "1", "RK4 sub-steps per communication step")

    def __post_init__(self):
        for name in ("m", "L", "g", "T_n"):
            check_positive(name, getattr(self, name))
        check_vector("M_bis", self.M_bis, 9)
        check_vector("D_bis", self.D_bis, 9)
        check_positive("K", self.K)
        check_vector("K", self.K, 6)
        check_vector("T_cfg", self.T_cfg, 18)
        check_positive("n_max", self.n_max)
        check_vector("n_max", self.n_max, 6)
        check_vector("eta0", self.eta0, 6)
        check_vector("nu0", self.nu0, 6)
        check_integrator(self.integrator, self.n_sub)
        m_bis = np.reshape(self.M_bis, (3, 3))
        if np.any(np.linalg.eigvalsh(0.5 * (m_bis + m_bis.T)) <= 0.0):
            raise ParameterError(f"M_bis: expected a positive definite mass matrix, got {self.M_bis!r}")


class SupplyVessel(ThrusterVessel):
    """Fossen, Sagatun and Sorensen (1996) supply vessel in DP, six thrusters (states ``eta``, ``nu``, ``n``)."""

    DESCRIPTION = ("Offshore supply vessel L = 76.2 m (Fossen, Sagatun, Sorensen 1996): 3-DOF DP model, "
                   "2 bow + 2 stern tunnel thrusters, 2 main propellers, current, external load tau_ext")
    Params = SupplyVesselParams
    N_PROP = 6
    INPUTS = (Port("n_c", "input", "rpm", "commanded shaft speeds [bow tunnel 1, bow tunnel 2, stern tunnel 3, "
                   "stern tunnel 4, right main 5, left main 6]", 0.0, 6),) + CURRENT_INPUTS + (
        Port("tau_ext", "input", ("N", "N", "N.m"), "external load [X, Y, N] in body axes, added to the thrust "
             "(wind, wave drift, a hawser; 0 when not connected)", 0.0, 3),)
    OPTIONAL_INPUTS = ("tau_ext",)
    OUTPUTS = (
        Port("eta", "output", ETA_UNITS, ETA_DESC, 0.0, 6, ()),
        Port("nu", "output", NU_UNITS, NU_DESC, 0.0, 6, ()),
        Port("n", "output", "rpm", "actual shaft speeds (first-order lag of n_c, limited)", 0.0, 6, ()),
    )

    def reset(self):
        p = self.p
        tinv = np.diag([1.0, 1.0, p.L])
        self.M3 = p.m * tinv @ np.reshape(p.M_bis, (3, 3)) @ tinv
        self.M3inv = np.linalg.inv(self.M3)
        self.D3 = p.m * math.sqrt(p.g / p.L) * tinv @ np.reshape(p.D_bis, (3, 3)) @ tinv
        self.B = np.reshape(p.T_cfg, (3, 6)) @ np.diag(p.K)
        super().reset()

    def limits(self):
        hi = np.array(self.p.n_max, dtype=float)
        return -hi, hi

    def nu_dot(self, eta, nu, n, v_c, beta_c, tau_ext=None):
        u_c, v_cb = current_in_body(v_c, beta_c, eta[5])
        nu3_r = np.array([nu[0] - u_c, nu[1] - v_cb, nu[5]])
        tau3 = self.B @ (np.abs(n) * n)
        if tau_ext is not None and np.any(tau_ext):   # added only when there is one: zero keeps every bit
            tau3 = tau3 + tau_ext
        a = self.M3inv @ (tau3 - self.D3 @ nu3_r)
        return np.array([a[0], a[1], 0.0, 0.0, 0.0, a[2]])
