"""Nonlinear PID for dynamic positioning by pole placement, with a low-pass set-point filter.

Fossen (2021) Ch. 15.3 (MIMO nonlinear PID, eq. 15.77) with the gains of the pole-placement
rules for the diagonal parts of the vessel's mass and damping matrices, as in Fossen's MSS
``DPpolePlacement`` (and PythonVehicleSimulator, MIT):

    K_p = W^2 M_d,   K_d = 2 Z W M_d - D_d,   K_i = (1/10) W K_p,     W = diag(w_n), Z = diag(zeta)
    e = eta - eta_d  (heading error wrapped to [-pi, pi))
    tau = -R(psi)^T K_p e - K_d nu - R(psi)^T K_i z,       z' = e
    eta_d' = (eta_ref - eta_d) / T_f,   T_f,i = filter_factor / w_n,i

eta = [x, y, psi] (NED), nu = [u, v, r] (body). The integral state z and the filtered set-point
eta_d are updated by forward Euler at the communication step, as the published controller does.

| port | dir | size | unit | meaning |
|---|---|---|---|---|
| eta | in | 3 | m, m, rad | measured [x, y, psi] |
| nu | in | 3 | m/s, m/s, rad/s | measured [u, v, r] |
| eta_ref | in | 3 | m, m, rad | set-point [x_ref, y_ref, psi_ref] |
| tau | out | 3 | N, N, N.m | commanded [X, Y, N] (feedthrough from eta and nu) |
| eta_d | out | 3 | m, m, rad | filtered set-point (state only) |

State: ``eta_d`` (3), ``z`` (3, integral of the error).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from components.core.block import Block, Port, check_positive, param
from components.vessels.kinematics import ssa
from components.vessels.vessel import check_vector

_POSE = ("m", "m", "rad")
_VEL = ("m/s", "m/s", "rad/s")
_FORCE = ("N", "N", "N.m")


@dataclass(frozen=True)
class DpPidParams:
    M_diag: tuple = param((6764400.0, 11341200.0, 4452378192.0), "",
                          "diagonal of the vessel's mass matrix [M_11 (kg), M_22 (kg), M_66 (kg.m2)] "
                          "(default: the supply vessel)")
    D_diag: tuple = param((77071.05342208935, 254678.92792830087, 385007267.6231961), "",
                          "diagonal of its linear damping [D_11 (N.s/m), D_22 (N.s/m), D_66 (N.m.s/rad)]")
    w_n: tuple = param((0.1, 0.1, 0.2), "rad/s", "closed-loop natural frequencies [surge, sway, yaw]")
    zeta: tuple = param((1.0, 1.0, 1.0), "1", "closed-loop relative damping ratios")
    ki_ratio: float = param(0.1, "1", "K_i = ki_ratio W K_p")
    filter_factor: float = param(5.0, "1", "set-point filter time constants T_f = filter_factor / w_n")
    eta_d0: tuple = param((0.0, 0.0, 0.0), "", "initial filtered set-point [x (m), y (m), psi (rad)]")

    def __post_init__(self):
        for name in ("M_diag", "D_diag", "w_n", "zeta", "eta_d0"):
            check_vector(name, getattr(self, name), 3)
        check_positive("M_diag", self.M_diag)
        check_positive("D_diag", self.D_diag, allow_zero=True)
        check_positive("w_n", self.w_n)
        check_positive("zeta", self.zeta)
        check_positive("ki_ratio", self.ki_ratio, allow_zero=True)
        check_positive("filter_factor", self.filter_factor)


class DpPid(Block):
    """Fossen's nonlinear DP PID by pole placement with set-point filter (states ``eta_d``, ``z``)."""

    DESCRIPTION = "Nonlinear PID for DP by pole placement (Fossen 2021, eq. 15.77) with a low-pass set-point filter"
    Params = DpPidParams
    INPUTS = (
        Port("eta", "input", _POSE, "measured NED pose [x, y, psi]", 0.0, 3),
        Port("nu", "input", _VEL, "measured body velocities [u, v, r]", 0.0, 3),
        Port("eta_ref", "input", _POSE, "set-point [x_ref, y_ref, psi_ref]", 0.0, 3),
    )
    OUTPUTS = (
        Port("tau", "output", _FORCE, "commanded generalised force [X, Y, N] in body axes", 0.0, 3, ("eta", "nu")),
        Port("eta_d", "output", _POSE, "filtered set-point [x_d, y_d, psi_d]", 0.0, 3, ()),
    )
    STATE = ("eta_d", "z")

    def reset(self):
        p = self.p
        w, zeta = np.diag(p.w_n), np.diag(p.zeta)
        m_d, d_d = np.diag(p.M_diag), np.diag(p.D_diag)
        self.Kp = w @ w @ m_d
        self.Kd = 2.0 * zeta @ w @ m_d - d_d
        self.Ki = p.ki_ratio * w @ self.Kp
        self.T_f = p.filter_factor / np.array(p.w_n)
        self.eta_d = np.array(p.eta_d0, dtype=float)
        self.z = np.zeros(3)

    def _error(self, eta: np.ndarray) -> np.ndarray:
        e = eta - self.eta_d
        e[2] = ssa(e[2])
        return e

    def outputs(self, t, u):
        u = np.asarray(u, dtype=float)
        eta, nu = u[0:3], u[3:6]
        c, s = np.cos(eta[2]), np.sin(eta[2])
        rt = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        tau = -(rt @ self.Kp) @ self._error(eta) - self.Kd @ nu - (rt @ self.Ki) @ self.z
        return np.concatenate((tau, self.eta_d))

    def advance(self, t, dt, u):
        u = np.asarray(u, dtype=float)
        e = self._error(u[0:3])
        self.eta_d = self.eta_d + dt * (u[6:9] - self.eta_d) / self.T_f
        self.z = self.z + dt * e
