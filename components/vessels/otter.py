"""Maritime Robotics Otter USV (L = 2.0 m, two propellers): Fossen's 6-DOF model.

Fossen (2021) Ch. 6-7 and 13; the data (mass and payload, pontoon geometry, propeller
coefficients from bollard-pull tests, "best practice" added mass and damping) are those of the
published model in Fossen's MSS toolbox and PythonVehicleSimulator (``otter.py``, MIT).

    nu' = nu_c' + M^-1 (tau + g_0 + tau_cf - D nu_r - d_N - C nu_r - G eta),   C = C_RB(nu) + C_A(nu_r)

with nu_r = nu - nu_c, the current's body-frame acceleration nu_c' = [r v_c, -r u_c, 0, 0, 0, 0]
(an irrotational current constant in NED), and, as the published model writes it, the Coriolis
matrices applied to the relative velocity:

* M = M_RB + M_A; M_RB = H(r_g)^T blockdiag(m_tot I, I_g) H(r_g) at the CG of hull and payload,
  M_A = diag(0.1 m, 1.5 m, m, 0.2 I_x, 0.8 I_y, 1.7 I_z);
* C_RB = H(r_g)^T blockdiag(m_tot S(omega), -S(I_g omega)) H(r_g), C_A(nu_r) Kirchhoff form;
* D = diag(X_u, Y_v, Z_w, K_p, M_q, N_r): X_u from the bollard pull at full speed, Y_v and N_r from
  time constants, Z_w, K_p, M_q from relative damping ratios at the natural frequencies;
  d_N = 10 N_r |r_r| r_r in yaw;
* tau_cf: cross-flow drag by strip theory (21 strips), Hoerner's 2-D drag curve (Fossen eq. 6.121);
* G: the pontoons' restoring matrix, moved from the centre of flotation to CO; g_0 the payload's
  weight at r_p;
* thrust_i = k_pos |n_i| n_i for n_i > 0, k_neg |n_i| n_i otherwise; tau = [T_1 + T_2, 0, 0, 0, 0,
  y_p (T_1 - T_2)] (left propeller 1 at y = -y_p, right 2 at +y_p), shaft speeds T_n n' = n_c - n.

| port | dir | size | unit | meaning |
|---|---|---|---|---|
| n_c | in | 2 | rad/s | commanded shaft speeds [left, right] |
| V_c | in | 1 | m/s | current speed |
| beta_c | in | 1 | rad | current direction (towards) |
| eta | out | 6 | m, rad | NED pose (state only) |
| nu | out | 6 | m/s, rad/s | body velocities (state only) |
| n | out | 2 | rad/s | actual shaft speeds (state only) |

State: ``eta``, ``nu``, ``n`` (:mod:`components.vessels.vessel`, also for ``integrator``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from components.core.block import Port, check_positive, param
from components.vessels.kinematics import coriolis_from_mass, current_in_body, hmtrx, rzyx, smtrx
from components.vessels.vessel import (CURRENT_INPUTS, INTEGRATOR_DOC, RK4, ETA_DESC, ETA_UNITS, NU_DESC, NU_UNITS, ThrusterVessel,
                                       check_integrator, check_vector)

_ZERO6 = (0.0,) * 6
# Hoerner's 2-D cross-flow drag coefficient against B/(2T), digitised (Fossen 2021, Fig. 6.7; MSS Hoerner.m)
_HOERNER_X = (0.0109, 0.1766, 0.3530, 0.4519, 0.4728, 0.4929, 0.4933, 0.5585, 0.6464, 0.8336,
              0.9880, 1.3081, 1.6392, 1.8600, 2.3129, 2.6000, 3.0088, 3.4508, 3.7379, 4.0031)
_HOERNER_CD = (1.9661, 1.9657, 1.8976, 1.7872, 1.5837, 1.2786, 1.2108, 1.0836, 0.9986, 0.8796,
               0.8284, 0.7599, 0.6914, 0.6571, 0.6307, 0.5962, 0.5868, 0.5859, 0.5599, 0.5593)
RHO_CROSSFLOW = 1026.0  # kg/m3: the published cross-flow routine's own water density
STRIPS = 20


def hoerner(b: float, t: float) -> float:
    """Hoerner's 2-D cross-flow drag coefficient of a section of beam ``b`` and draft ``t``."""
    return float(np.interp(b / (2.0 * t), _HOERNER_X, _HOERNER_CD))


def crossflow_drag(length: float, beam: float, draft: float, v_r: float, r_r: float) -> tuple[float, float]:
    """Sway force and yaw moment of the cross-flow drag, by strip theory over STRIPS + 1 stations
    x in [-L/2, L/2] of width L/STRIPS: Y = -sum 0.5 rho T C_d |v + x r| (v + x r) dx, N likewise
    with the arm x (Fossen 2021, eq. 6.121)."""
    dx = length / STRIPS
    x = -0.5 * length + dx * np.arange(STRIPS + 1)
    w = v_r + x * r_r
    f = -0.5 * RHO_CROSSFLOW * draft * hoerner(beam, draft) * np.abs(w) * w * dx
    return float(np.sum(f)), float(np.sum(x * f))


@dataclass(frozen=True)
class OtterParams:
    m: float = param(55.0, "kg", "hull mass m")
    m_p: float = param(25.0, "kg", "payload mass m_p")
    r_p: tuple = param((0.05, 0.0, -0.35), "m", "payload position r_p in body axes (from CO)")
    r_g: tuple = param((0.2, 0.0, -0.2), "m", "hull CG r_g in body axes (from CO), without the payload")
    L: float = param(2.0, "m", "length L")
    B: float = param(1.08, "m", "beam B")
    rho: float = param(1025.0, "kg/m3", "water density rho")
    g: float = param(9.81, "m/s2", "acceleration of gravity g")
    B_pont: float = param(0.25, "m", "beam of one pontoon")
    y_pont: float = param(0.395, "m", "distance from the centre line to a pontoon's waterline centroid (propeller arm)")
    Cw_pont: float = param(0.75, "1", "waterline area coefficient of a pontoon")
    Cb_pont: float = param(0.4, "1", "block coefficient of a pontoon")
    LCF: float = param(-0.2, "m", "longitudinal centre of flotation from CO")
    T_sway: float = param(1.0, "s", "time constant in sway (sets Y_v = -M_22 / T_sway)")
    T_yaw: float = param(1.0, "s", "time constant in yaw (sets N_r = -M_66 / T_yaw)")
    U_max: float = param(6.0 * 0.5144, "m/s", "maximum forward speed (6 knots; sets X_u from the bollard pull)")
    zeta: tuple = param((0.3, 0.2, 0.4), "1", "relative damping ratios in heave, roll and pitch")
    yaw_quadratic: float = param(10.0, "1", "nonlinear yaw damping factor: d_N = factor * N_r |r| r")
    k_pos: float = param(0.02216 / 2.0, "N.s2/rad2", "thrust coefficient of one propeller, n > 0 (bollard pull)")
    k_neg: float = param(0.01289 / 2.0, "N.s2/rad2", "thrust coefficient of one propeller, n < 0")
    bollard_fwd: float = param(24.4, "kg", "bollard pull of both propellers forward, in kgf (sets n_max and X_u)")
    bollard_rev: float = param(13.6, "kg", "bollard pull of both propellers astern, in kgf (sets n_min)")
    T_n: float = param(0.1, "s", "propeller shaft speed time constant T_n")
    eta0: tuple = param(_ZERO6, "", "initial pose eta(0) [x, y, z (m), phi, theta, psi (rad)]")
    nu0: tuple = param(_ZERO6, "", "initial body velocities nu(0) [u, v, w (m/s), p, q, r (rad/s)]")
    integrator: str = param(RK4, "", INTEGRATOR_DOC)
    n_sub: int = param(1, "1", "RK4 sub-steps per communication step")

    def __post_init__(self):
        for name in ("m", "L", "B", "rho", "g", "B_pont", "y_pont", "Cw_pont", "Cb_pont", "T_sway", "T_yaw",
                     "U_max", "k_pos", "k_neg", "bollard_fwd", "bollard_rev", "T_n"):
            check_positive(name, getattr(self, name))
        check_positive("m_p", self.m_p, allow_zero=True)
        check_positive("yaw_quadratic", self.yaw_quadratic, allow_zero=True)
        check_positive("zeta", self.zeta, allow_zero=True)
        for name, size in (("r_p", 3), ("r_g", 3), ("zeta", 3), ("eta0", 6), ("nu0", 6)):
            check_vector(name, getattr(self, name), size)
        check_integrator(self.integrator, self.n_sub)


def otter_model(p: OtterParams) -> SimpleNamespace:
    """The constant matrices of the Otter model from its parameters (see the module docstring)."""
    m_tot = p.m + p.m_p
    r_p = np.array(p.r_p, dtype=float)
    r_g = (p.m * np.array(p.r_g, dtype=float) + p.m_p * r_p) / m_tot
    s_g, s_p = smtrx(r_g), smtrx(r_p)
    i_g = p.m * np.diag([(0.4 * p.B) ** 2, (0.25 * p.L) ** 2, (0.25 * p.L) ** 2]) - p.m * s_g @ s_g - p.m_p * s_p @ s_p
    mrb_cg = np.zeros((6, 6))
    mrb_cg[0:3, 0:3] = m_tot * np.eye(3)
    mrb_cg[3:6, 3:6] = i_g
    h_g = hmtrx(r_g)
    m_a = np.diag([0.1 * p.m, 1.5 * p.m, p.m, 0.2 * i_g[0, 0], 0.8 * i_g[1, 1], 1.7 * i_g[2, 2]])
    mass = h_g.T @ mrb_cg @ h_g + m_a
    nabla = m_tot / p.rho
    draft = nabla / (2.0 * p.Cb_pont * p.B_pont * p.L)
    aw = p.Cw_pont * p.L * p.B_pont
    cw = p.Cw_pont
    i_t = 2.0 / 12.0 * p.L * p.B_pont ** 3 * (6.0 * cw ** 3 / ((1.0 + cw) * (1.0 + 2.0 * cw))) + 2.0 * aw * p.y_pont ** 2
    i_l = 0.8 * 2.0 / 12.0 * p.B_pont * p.L ** 3
    kb = (2.5 * draft - 0.5 * nabla / (p.L * p.B_pont)) / 3.0
    kg = draft - r_g[2]
    gm_t, gm_l = kb + i_t / nabla - kg, kb + i_l / nabla - kg
    g33, g44, g55 = p.rho * p.g * 2.0 * aw, p.rho * p.g * nabla * gm_t, p.rho * p.g * nabla * gm_l
    h_f = hmtrx(np.array([p.LCF, 0.0, 0.0]))
    restoring = h_f.T @ np.diag([0.0, 0.0, g33, g44, g55, 0.0]) @ h_f
    w = [math.sqrt(g / mass[i, i]) for i, g in ((2, g33), (3, g44), (4, g55))]
    damping = np.diag([p.bollard_fwd * p.g / p.U_max, mass[1, 1] / p.T_sway,
                       2.0 * p.zeta[0] * w[0] * mass[2, 2], 2.0 * p.zeta[1] * w[1] * mass[3, 3],
                       2.0 * p.zeta[2] * w[2] * mass[4, 4], mass[5, 5] / p.T_yaw])
    n_max = math.sqrt(0.5 * p.bollard_fwd * p.g / p.k_pos)
    n_min = -math.sqrt(0.5 * p.bollard_rev * p.g / p.k_neg)
    return SimpleNamespace(m_tot=m_tot, r_g=r_g, h_g=h_g, i_g=i_g, m_a=m_a, mass=mass, minv=np.linalg.inv(mass),
                           draft=draft, restoring=restoring, damping=damping, n_max=n_max, n_min=n_min,
                           s_p=s_p)


class Otter(ThrusterVessel):
    """Otter USV, 6 DOF, two propellers (states ``eta``, ``nu``, ``n``)."""

    DESCRIPTION = "Otter USV L = 2.0 m (Fossen): 6-DOF model, two propellers, cross-flow drag, current"
    Params = OtterParams
    N_PROP = 2
    INPUTS = (Port("n_c", "input", "rad/s", "commanded propeller shaft speeds [left, right]", 0.0, 2),) + CURRENT_INPUTS
    OUTPUTS = (
        Port("eta", "output", ETA_UNITS, ETA_DESC, 0.0, 6, ()),
        Port("nu", "output", NU_UNITS, NU_DESC, 0.0, 6, ()),
        Port("n", "output", "rad/s", "actual shaft speeds [left, right] (first-order lag of n_c, limited)", 0.0, 2, ()),
    )

    def reset(self):
        self.model = otter_model(self.p)
        super().reset()

    def limits(self):
        return np.full(2, self.model.n_min), np.full(2, self.model.n_max)

    def thrust(self, n: np.ndarray) -> np.ndarray:
        """Propeller thrusts [N] of the (limited) shaft speeds ``n`` [rad/s]."""
        k = np.where(n > 0.0, self.p.k_pos, self.p.k_neg)
        return k * n * np.abs(n)

    def nu_dot(self, eta, nu, n, v_c, beta_c, tau_ext=None):   # no external-load input (tau_ext empty)
        p, md = self.p, self.model
        u_c, v_cb = current_in_body(v_c, beta_c, eta[5])
        nu_r = nu - np.array([u_c, v_cb, 0.0, 0.0, 0.0, 0.0])
        dnu_c = np.array([nu[5] * v_cb, -nu[5] * u_c, 0.0, 0.0, 0.0, 0.0])
        crb_cg = np.zeros((6, 6))
        crb_cg[0:3, 0:3] = md.m_tot * smtrx(nu[3:6])
        crb_cg[3:6, 3:6] = -smtrx(md.i_g @ nu[3:6])
        c = md.h_g.T @ crb_cg @ md.h_g + coriolis_from_mass(md.m_a, nu_r)
        f_p = rzyx(eta[3], eta[4], eta[5]).T @ np.array([0.0, 0.0, p.m_p * p.g])
        g_0 = np.concatenate((f_p, md.s_p @ f_p))
        t1, t2 = self.thrust(n)
        tau = np.array([t1 + t2, 0.0, 0.0, 0.0, 0.0, p.y_pont * (t1 - t2)])
        tau_d = -md.damping @ nu_r
        tau_d[5] -= p.yaw_quadratic * md.damping[5, 5] * abs(nu_r[5]) * nu_r[5]
        y_cf, n_cf = crossflow_drag(p.L, p.B_pont, md.draft, nu_r[1], nu_r[5])
        tau_cf = np.array([0.0, y_cf, 0.0, 0.0, 0.0, n_cf])
        return dnu_c + md.minv @ (tau + tau_d + tau_cf - c @ nu_r - md.restoring @ eta + g_0)
