"""Internal-model adaptive disturbance estimator (ADE) of the active helideck (paper 22-29, 34; docs/seeds/helideck.md §9).

The disturbance f (ship-induced tau_s + landing load + model mismatch) is modelled as the output of
an unknown linear exosystem of dimension 2k = 4 (k = 2 sinusoids). With Omega Hurwitz and
(Omega, L) controllable, x = F zeta obeys x' = Omega x + L f and f = Theta^T x with an unknown
constant Theta (4 x 3). The observer (27) and the adaptation (34):

    x_hat' = Omega x_hat + L (M(q) q'' + C(q, q') q' + G - tau)           (27, tau = applied input)
    f_hat = Theta_hat^T x_hat,   Theta_hat_i' = K_0,i Proj(z_2,i x_hat, Theta_hat_i)      (34)

q'' is not measured; the block uses the standard filtered form [reconstructed, docs/seeds/helideck.md §9] with
xi_o = x_hat - L M(q) q':

    xi_o' = Omega xi_o + Omega L M q' + L (C q' + G - tau - M' q'),    x_hat = xi_o + L M(q) q'

which is exact (the L M q'' terms cancel). With q, q', tau held over a communication step the xi_o
equation is linear with a constant input, so it is integrated exactly (Omega is diagonal); the
Theta_hat law is integrated with RK4 on that exact x_hat(s). The telescoping term L M q' is
evaluated at the current measurement, so the discrete x_hat keeps the exact q'' contribution.

Defaults [reconstructed, docs/seeds/helideck.md §9/§12a]: Omega = -diag(1, 1.5, 2, 2.5) (the printed diag(1,1,1,1) is
not Hurwitz), L = [[1e-2,0,0],[0,1,0],[0,0,1],[1e-2,0,0]] (the printed 3x3 L cannot make (Omega, L)
controllable), K_0,i = [30, 20, 20] I_4 (Table 5), theta_max = 500 per column, adaptation frozen
in channel i while |dtau_i| > 0 (``freeze_on_sat``).

Co-simulation interface: f_hat depends on the current q, q' (through L M(q) q'), which are the
plant's state-only outputs, so it closes no algebraic loop; tau, dtau and z_2 are read only in
``advance``. Initialisation from the first measurement: xi_o(0) = -L M(q(0)) q'(0) (x_hat(0) = 0).

| port | dir | size | unit | meaning |
|---|---|---|---|---|
| q, qdot | in | 3, 3 | m, rad / m/s, rad/s | platform pose and rate |
| tau | in | 3 | N, N.m, N.m | applied (saturated) input |
| delta_tau | in | 3 | N, N.m, N.m | saturation excess tau - tau_c (freezing) |
| z2 | in | 3 | m/s, rad/s, rad/s | controller's backstepping error (adaptation) |
| f_hat | out | 3 | N, N.m, N.m | disturbance estimate (feedthrough from q, qdot) |
| x_hat | out | 4 | mixed | observer state x_hat (feedthrough from q, qdot) |

State: ``xi_o`` (4), ``theta`` (12, column-major: Theta_hat[:, i] = theta[4i:4i+4]), ``pending``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import Block, BlockError, ParameterError, Port, param
from components.helideck.dynamics import NominalModelParams, coriolis, inertia, inertia_partials

_FORCE = ("N", "N.m", "N.m")
NK = 4


@dataclass(frozen=True)
class HelideckAdeParams(NominalModelParams):
    omega: tuple = param((-1.0, -1.5, -2.0, -2.5), "1/s", "diagonal of the Hurwitz matrix Omega (4 x 4) "
                         "[reconstructed; printed diag(1,1,1,1)]")
    L: tuple = param((1e-2, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1e-2, 0.0, 0.0), "",
                     "input matrix L (4 x 3), row-major L11, L12, L13, L21, ..., L43 [reconstructed]; "
                     "columns act on [N, N.m, N.m]")
    k0: tuple = param((30.0, 20.0, 20.0), "", "adaptation gains: K_0,i = k0_i I_4 (Table 5)")
    theta_max: float = param(500.0, "", "projection bound of each column ||Theta_hat_i|| [reconstructed]")
    proj_eps: float = param(0.1, "1", "projection band epsilon (docs/seeds/helideck.md §7)")
    freeze_on_sat: bool = param(True, "", "hold Theta_hat_i while |dtau_i| > 0 [reconstructed]")

    def __post_init__(self):
        super().__post_init__()
        if len(self.omega) != NK or not all(float(v) < 0 and math.isfinite(float(v)) for v in self.omega):
            raise ParameterError(f"omega: expected {NK} finite negative values (Omega Hurwitz), got {self.omega!r}")
        if len(self.L) != 3 * NK or not all(math.isfinite(float(v)) for v in self.L):
            raise ParameterError(f"L: expected {3 * NK} finite values (4 x 3 row-major), got {self.L!r}")
        if len(self.k0) != 3 or not all(float(v) >= 0 and math.isfinite(float(v)) for v in self.k0):
            raise ParameterError(f"k0: expected 3 finite values >= 0, got {self.k0!r}")
        if not (self.theta_max > 0 and math.isfinite(self.theta_max)):
            raise ParameterError(f"theta_max: expected a finite value > 0, got {self.theta_max!r}")
        if not (0.0 < self.proj_eps < 1.0):
            raise ParameterError(f"proj_eps: expected a value in (0, 1), got {self.proj_eps!r}")


def observer_forcing(q, qdot, tau, p, omega, L):
    """(b, LMq') of the filtered observer: xi_o' = Omega xi_o + b, x_hat = xi_o + L M q'.

    b = Omega L M q' + L (C q' + G - tau - M' q'); floats/lists in, lists of 4 out.
    """
    ph, th = q[1], q[2]
    dz, dph, dth = qdot
    m22, m23, m33 = inertia(ph, th, p.I_x, p.I_y, p.I_z, p.rigid_body_inertia)
    c22, c23, c32, c33 = coriolis(ph, th, dph, dth, p.I_x, p.I_y, p.I_z, p.rigid_body_inertia, p.paper_coriolis)
    A11, A12, A22, B11, B12, B22 = inertia_partials(ph, th, p.I_x, p.I_y, p.I_z, p.rigid_body_inertia)
    md11 = A11 * dph + B11 * dth
    md12 = A12 * dph + B12 * dth
    md22 = A22 * dph + B22 * dth
    mq = (p.m_p * dz, m22 * dph + m23 * dth, m23 * dph + m33 * dth)
    g1 = p.gravity_sign * p.m_p * p.g
    r = (g1 - tau[0],
         c22 * dph + c23 * dth - tau[1] - (md11 * dph + md12 * dth),
         c32 * dph + c33 * dth - tau[2] - (md12 * dph + md22 * dth))
    lmq = [L[3 * k] * mq[0] + L[3 * k + 1] * mq[1] + L[3 * k + 2] * mq[2] for k in range(NK)]
    b = [omega[k] * lmq[k] + L[3 * k] * r[0] + L[3 * k + 1] * r[1] + L[3 * k + 2] * r[2] for k in range(NK)]
    return b, lmq


def observer_rhs_qdd(xhat, q, qdot, qddot, tau, p, omega, L):
    """Right-hand side of (27) with a known q'' (test oracle of the filtered form)."""
    ph, th = q[1], q[2]
    m22, m23, m33 = inertia(ph, th, p.I_x, p.I_y, p.I_z, p.rigid_body_inertia)
    c22, c23, c32, c33 = coriolis(ph, th, qdot[1], qdot[2], p.I_x, p.I_y, p.I_z, p.rigid_body_inertia,
                                  p.paper_coriolis)
    g1 = p.gravity_sign * p.m_p * p.g
    r = (p.m_p * qddot[0] + g1 - tau[0],
         m22 * qddot[1] + m23 * qddot[2] + c22 * qdot[1] + c23 * qdot[2] - tau[1],
         m23 * qddot[1] + m33 * qddot[2] + c32 * qdot[1] + c33 * qdot[2] - tau[2])
    return np.array([omega[k] * xhat[k] + L[3 * k] * r[0] + L[3 * k + 1] * r[1] + L[3 * k + 2] * r[2]
                     for k in range(NK)])


class HelideckAde(Block):
    """Internal-model adaptive disturbance estimator, filtered form (paper 27, 34; docs/seeds/helideck.md §9)."""

    DESCRIPTION = "Helideck internal-model adaptive disturbance estimator f_hat = Theta_hat^T x_hat (Li, Hu, Du 2025)"
    Params = HelideckAdeParams
    INPUTS = (
        Port("q", "input", ("m", "rad", "rad"), "platform pose, NED [z (m, +down), phi (rad), theta (rad)]", 0.0, 3),
        Port("qdot", "input", ("m/s", "rad/s", "rad/s"), "pose rate [z' (m/s), phi' (rad/s), theta' (rad/s)]",
             0.0, 3),
        Port("tau", "input", _FORCE, "applied (saturated) input [F_z (N), M_phi (N.m), M_theta (N.m)]; "
             "read only in advance", 0.0, 3),
        Port("delta_tau", "input", _FORCE, "saturation excess tau - tau_c [N, N.m, N.m]; adaptation of channel i "
             "frozen while nonzero; read only in advance", 0.0, 3),
        Port("z2", "input", ("m/s", "rad/s", "rad/s"), "controller backstepping error z_2 = q' - chi; read only "
             "in advance", 0.0, 3),
    )
    OUTPUTS = (
        Port("f_hat", "output", _FORCE, "estimate of the total disturbance f [heave (N), roll (N.m), pitch (N.m)]",
             0.0, 3, ("q", "qdot")),
        Port("x_hat", "output", "", "observer state x_hat = xi_o + L M(q) q' (4 elements; units of L f times s)",
             0.0, 4, ("q", "qdot")),
    )
    STATE = ("xi_o", "theta", "pending")

    def reset(self):
        self.xi_o = [0.0] * NK
        self.theta = [0.0] * (3 * NK)
        self.pending = True
        self._om = [float(v) for v in self.p.omega]
        self._L = [float(v) for v in self.p.L]
        self._dt = None

    def _lmq(self, q, qdot):
        p = self.p
        m22, m23, m33 = inertia(q[1], q[2], p.I_x, p.I_y, p.I_z, p.rigid_body_inertia)
        mq = (p.m_p * qdot[0], m22 * qdot[1] + m23 * qdot[2], m23 * qdot[1] + m33 * qdot[2])
        L = self._L
        return [L[3 * k] * mq[0] + L[3 * k + 1] * mq[1] + L[3 * k + 2] * mq[2] for k in range(NK)]

    def _xi(self, lmq):
        return [-v for v in lmq] if self.pending else self.xi_o

    def outputs(self, t, u):
        uu = u.tolist()
        lmq = self._lmq(uu[0:3], uu[3:6])
        xi = self._xi(lmq)
        xh = [xi[k] + lmq[k] for k in range(NK)]
        th = self.theta
        fh = [th[4 * i] * xh[0] + th[4 * i + 1] * xh[1] + th[4 * i + 2] * xh[2] + th[4 * i + 3] * xh[3]
              for i in range(3)]
        return np.array(fh + xh)

    def advance(self, t, dt, u):
        uu = u.tolist()
        q, qdot, tau, dtau, z2 = uu[0:3], uu[3:6], uu[6:9], uu[9:12], uu[12:15]
        p = self.p
        om = self._om
        b, lmq = observer_forcing(q, qdot, tau, p, om, self._L)
        xi0 = self._xi(lmq)
        self.pending = False
        if dt != self._dt:
            # Exact propagators of xi_o' = Omega xi_o + b over dt/2 and dt (Omega diagonal).
            self._ph = [(math.exp(w * 0.5 * dt), math.expm1(w * 0.5 * dt) / w) for w in om]
            self._pf = [(math.exp(w * dt), math.expm1(w * dt) / w) for w in om]
            self._dt = dt
        xim = [a * xi0[k] + c * b[k] for k, (a, c) in enumerate(self._ph)]
        xi1 = [a * xi0[k] + c * b[k] for k, (a, c) in enumerate(self._pf)]
        x0 = [xi0[k] + lmq[k] for k in range(NK)]
        xm = [xim[k] + lmq[k] for k in range(NK)]
        x1 = [xi1[k] + lmq[k] for k in range(NK)]
        th = self.theta
        new = list(th)
        tm, eps = p.theta_max, p.proj_eps
        for i in range(3):
            if p.freeze_on_sat and dtau[i] != 0.0:
                continue
            g = p.k0[i] * z2[i]
            if g == 0.0:
                continue
            c = th[4 * i:4 * i + 4]
            # RK4 on Theta_hat_i' = K_0 Proj(z_2,i x_hat(s), Theta_hat_i) along the exact x_hat(s).
            k1 = _proj4([g * v for v in x0], c, tm, eps)
            k2 = _proj4([g * v for v in xm], [c[j] + 0.5 * dt * k1[j] for j in range(NK)], tm, eps)
            k3 = _proj4([g * v for v in xm], [c[j] + 0.5 * dt * k2[j] for j in range(NK)], tm, eps)
            k4 = _proj4([g * v for v in x1], [c[j] + dt * k3[j] for j in range(NK)], tm, eps)
            for j in range(NK):
                new[4 * i + j] = c[j] + dt / 6.0 * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j])
        if not (all(math.isfinite(v) for v in new) and all(math.isfinite(v) for v in xi1)):
            raise BlockError(f"disturbance estimator state became non-finite at t = {t + dt:.6g} s")
        self.xi_o = xi1
        self.theta = new


def _proj4(y, th, tmax, eps):
    """Smooth projection (docs/seeds/helideck.md §7) of a 4-vector y at theta (lists); see funnel.proj."""
    n2 = th[0] * th[0] + th[1] * th[1] + th[2] * th[2] + th[3] * th[3]
    tm2 = tmax * tmax
    f = ((1.0 + eps) * n2 - tm2) / (eps * tm2)
    if f <= 0.0:
        return y
    yg = y[0] * th[0] + y[1] * th[1] + y[2] * th[2] + y[3] * th[3]   # y . grad, up to a positive factor
    if yg <= 0.0:
        return y
    s = yg / n2 * f
    return [y[j] - s * th[j] for j in range(NK)]
