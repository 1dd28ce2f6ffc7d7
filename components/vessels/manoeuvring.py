"""3-DOF manoeuvring model (surge, sway, yaw) with rigid-body and added-mass Coriolis, linear and
quadratic damping, and an irrotational current through the relative velocity (Fossen 2021, Ch. 6.5
and 10.3; eq. 10.5 without the restoring terms of the horizontal plane):

    M_RB nu' + C_RB(nu) nu + M_A nu_r' + C_A(nu_r) nu_r + D nu_r + d_n(nu_r) = tau
    eta' = R(psi) nu,     nu_r = nu - nu_c,     nu_c' = [r v_c, -r u_c, 0]

with eta = [x, y, psi] (eta[1, 2, 6] of Fossen's 6-vectors), nu = [u, v, r] (nu[1, 2, 6]),

    M_RB = [[m, 0, 0], [0, m, m x_g], [0, m x_g, I_z]],   M_A = -[[X_u', 0, 0], [0, Y_v', Y_r'], [0, N_v', N_r']]
    C_RB(nu), C_A(nu_r): the skew-symmetric Kirchhoff form of the (symmetrised) mass matrices
    D = D_lin (3x3, row-major),   d_n = [d_uu |u_r| u_r, d_vv |v_r| v_r, d_rr |r| r]

The state is nu (over ground); nu' = M^-1 (tau - C_RB nu - C_A nu_r - D nu_r - d_n + M_A nu_c').
Without damping, current and force, the kinetic energy (1/2) nu^T (M_RB + M_A) nu is conserved, and
in still water dE/dt = nu^T tau - nu^T (D nu + d_n) (the tests' invariants).
The default numbers are illustrative (a 2 m, 80 kg model-scale boat), not a published vessel's.

| port | dir | size | unit | meaning |
|---|---|---|---|---|
| tau | in | 3 | N, N, N.m | generalised force [X, Y, N] in body axes |
| V_c | in | 1 | m/s | current speed |
| beta_c | in | 1 | rad | current direction (towards) |
| eta | out | 3 | m, m, rad | [x, y, psi] NED (state only) |
| nu | out | 3 | m/s, m/s, rad/s | [u, v, r] body (state only) |

State: ``eta``, ``nu``. ``integrator``: ``"rk4"`` (default, ``n_sub`` sub-steps) or ``"euler"``, the
semi-implicit Euler step of PythonVehicleSimulator (nu first, then eta with the new nu).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from components.core.block import Block, BlockError, ParameterError, Port, check_finite_number, check_positive, param
from components.core.integrate import rk4
from components.vessels.kinematics import coriolis_from_mass, current_in_body
from components.vessels.vessel import CURRENT_INPUTS, EULER, INTEGRATOR_DOC, RK4, check_integrator, check_vector


@dataclass(frozen=True)
class Manoeuvring3Params:
    m: float = param(80.0, "kg", "mass m")
    x_g: float = param(0.0, "m", "longitudinal position of the CG from CO")
    I_z: float = param(20.0, "kg.m2", "moment of inertia about z at CO")
    X_udot: float = param(-8.0, "kg", "added mass X_u' (<= 0)")
    Y_vdot: float = param(-80.0, "kg", "added mass Y_v' (<= 0)")
    Y_rdot: float = param(0.0, "kg.m", "added mass Y_r'")
    N_vdot: float = param(0.0, "kg.m", "added mass N_v' (M_A is symmetrised)")
    N_rdot: float = param(-20.0, "kg.m2", "added inertia N_r' (<= 0)")
    D_lin: tuple = param((40.0, 0.0, 0.0, 0.0, 160.0, 0.0, 0.0, 0.0, 40.0), "",
                         "linear damping matrix D (3x3 row-major; N.s/m, N.s, N.m.s)")
    d_uu: float = param(10.0, "N.s2/m2", "quadratic surge damping d_uu >= 0")
    d_vv: float = param(100.0, "N.s2/m2", "quadratic sway damping d_vv >= 0")
    d_rr: float = param(10.0, "N.m.s2", "quadratic yaw damping d_rr >= 0")
    eta0: tuple = param((0.0, 0.0, 0.0), "", "initial [x (m), y (m), psi (rad)]")
    nu0: tuple = param((0.0, 0.0, 0.0), "", "initial [u (m/s), v (m/s), r (rad/s)]")
    integrator: str = param(RK4, "", INTEGRATOR_DOC)
    n_sub: int = param(1, "1", "RK4 sub-steps per communication step")

    def __post_init__(self):
        check_positive("m", self.m)
        check_positive("I_z", self.I_z)
        for name in ("x_g", "X_udot", "Y_vdot", "Y_rdot", "N_vdot", "N_rdot"):
            check_finite_number(name, getattr(self, name))
        for name in ("d_uu", "d_vv", "d_rr"):
            check_positive(name, getattr(self, name), allow_zero=True)
        check_vector("D_lin", self.D_lin, 9)
        check_vector("eta0", self.eta0, 3)
        check_vector("nu0", self.nu0, 3)
        check_integrator(self.integrator, self.n_sub)
        mass = rigid_body_mass(self) + added_mass(self)
        if np.any(np.linalg.eigvalsh(0.5 * (mass + mass.T)) <= 0.0):
            raise ParameterError(f"M_RB + M_A: expected a positive definite mass matrix, got {mass.tolist()!r}")


def rigid_body_mass(p: Manoeuvring3Params) -> np.ndarray:
    return np.array([[p.m, 0.0, 0.0], [0.0, p.m, p.m * p.x_g], [0.0, p.m * p.x_g, p.I_z]])


def added_mass(p: Manoeuvring3Params) -> np.ndarray:
    return -np.array([[p.X_udot, 0.0, 0.0], [0.0, p.Y_vdot, p.Y_rdot], [0.0, p.N_vdot, p.N_rdot]])


class Manoeuvring3(Block):
    """3-DOF manoeuvring model (states ``eta``, ``nu``)."""

    DESCRIPTION = ("3-DOF manoeuvring model: M_RB + M_A, C_RB(nu) + C_A(nu_r), linear + quadratic damping, "
                   "irrotational current")
    Params = Manoeuvring3Params
    INPUTS = (Port("tau", "input", ("N", "N", "N.m"), "generalised force [X, Y, N] in body axes", 0.0, 3),
              ) + CURRENT_INPUTS
    OUTPUTS = (Port("eta", "output", ("m", "m", "rad"), "NED position and heading [x, y, psi] (state only)", 0.0, 3, ()),
               Port("nu", "output", ("m/s", "m/s", "rad/s"), "body velocities [u, v, r] (state only)", 0.0, 3, ()))
    STATE = ("eta", "nu")

    def reset(self):
        p = self.p
        self.M_RB, self.M_A = rigid_body_mass(p), added_mass(p)
        self.Minv = np.linalg.inv(self.M_RB + self.M_A)
        self.D = np.reshape(p.D_lin, (3, 3))
        self.eta = np.array(p.eta0, dtype=float)
        self.nu = np.array(p.nu0, dtype=float)

    def nu_dot(self, psi: float, nu: np.ndarray, tau: np.ndarray, v_c: float, beta_c: float) -> np.ndarray:
        p = self.p
        u_c, v_cb = current_in_body(v_c, beta_c, psi)
        nu_r = nu - np.array([u_c, v_cb, 0.0])
        dnu_c = np.array([nu[2] * v_cb, -nu[2] * u_c, 0.0])
        d_n = np.array([p.d_uu * abs(nu_r[0]) * nu_r[0], p.d_vv * abs(nu_r[1]) * nu_r[1], p.d_rr * abs(nu_r[2]) * nu_r[2]])
        f = (tau - coriolis_from_mass(self.M_RB, nu) @ nu - coriolis_from_mass(self.M_A, nu_r) @ nu_r
             - self.D @ nu_r - d_n + self.M_A @ dnu_c)
        return self.Minv @ f

    @staticmethod
    def eta_dot(psi: float, nu: np.ndarray) -> np.ndarray:
        c, s = np.cos(psi), np.sin(psi)
        return np.array([c * nu[0] - s * nu[1], s * nu[0] + c * nu[1], nu[2]])

    def _rhs(self, t, x, u, p):
        x = np.asarray(x)
        return np.concatenate((self.eta_dot(x[2], x[3:6]), self.nu_dot(x[2], x[3:6], u[0:3], u[3], u[4])))

    def outputs(self, t, u):
        return np.concatenate((self.eta, self.nu))

    def advance(self, t, dt, u):
        u = np.asarray(u, dtype=float)
        if self.p.integrator == EULER:
            nu = self.nu + dt * self.nu_dot(self.eta[2], self.nu, u[0:3], u[3], u[4])
            self.eta = self.eta + dt * self.eta_dot(self.eta[2], nu)
            self.nu = nu
        else:
            x = np.array(rk4(self._rhs, t, np.concatenate((self.eta, self.nu)).tolist(), u, None, dt, self.p.n_sub), dtype=float)
            self.eta, self.nu = x[0:3], x[3:6]
        if not (np.all(np.isfinite(self.eta)) and np.all(np.isfinite(self.nu))):
            raise BlockError(f"the state is no longer finite at t = {t + dt:g} s (eta = {self.eta}, nu = {self.nu})")
