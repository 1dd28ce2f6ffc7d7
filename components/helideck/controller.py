"""Prescribed-performance backstepping controllers of the active helideck (paper §3, docs/seeds/helideck.md §§3-8, 12).

:class:`HelideckStbPpc` - the paper's controller: saturation-triggered performance boundaries
(docs/seeds/helideck.md §3, paper 6-9), error transformation (§4, paper 10-13), backstepping with the robust term
eta_r (§5, paper 14-15, 30-33), auxiliary dynamic system kappa (§6, paper 18-21), projection
(§7) and a second-order command filter for chi' (§8). The disturbance estimate f_hat comes from the
separate estimator block (:mod:`components.helideck.ade`).

:class:`HelideckConventionalPpc` - the comparison controller of the paper's introduction: fixed
symmetric boundaries rho(t) = (rho_0 - rho_inf) e^{-mu t} + rho_inf, no boundary relaxation, no
ADS, no funnel guard. When input saturation drives the error onto a boundary the transformation
(5) is singular: the block raises BlockError saying so and the run stops.

Per channel i (heave z, roll phi, pitch theta; e = q - q_d):

    rho_l = -(rho_l0 - rho_linf) e^{-mu_l t} - rho_linf - k_xi xi_1a        (6)
    rho_u =  (rho_u0 - rho_uinf) e^{-mu_u t} + rho_uinf + k_xi xi_1b        (7)
    xi_1' = w xi_2,  xi_2' = -2 zeta w xi_2 - w xi_1 + w iota min(|dtau|, dtau_cap),
            iota = alpha = [dtau < 0] for xi_a,  beta = [dtau > 0] for xi_b     (8-9)
    z_1 = 1/2 ln(rho_u (e - rho_l) / (-rho_l (rho_u - e)))    (zero-preserving; or paper (10))
    P = (rho_u - rho_l) / (2 (e - rho_l)(rho_u - e)),  Q = ... (docs/seeds/helideck.md §4)
    chi = P^-1 (-K_1 z_1 + Q),  z_2 = q' - chi                                 (14-15)
    tau_c = -P z_1 - K_2 z_2 + K_3 kappa + C(q,q') chi + G + M(q) chi_f' - f_hat - eta_r    (30)
    eta_r = g_r^2 z_2 / (g_r ||z_2|| + max(delta_r, delta_min)),
    g_r' = lambda_r1 Proj(||z_2||, g_r),  delta_r' = -lambda_r2 delta_r              (31-33)
    kappa' = -K_k kappa - h(||kappa||) (|z_2^T dtau| + dtau^T dtau / 2)/||kappa||^2 kappa + dtau - eta_s
    eta_s = g_s^2 kappa / (g_s ||kappa|| + max(delta_s, delta_s_min)), g_s' = lambda_s1 Proj(||kappa||, g_s)
    chi filter: x_1' = w_f x_2,  x_2' = -2 zeta_f w_f x_2 - w_f (x_1 - chi),  chi_f' = w_f x_2

Defaults are the spec's validated ``reconstructed`` configuration (§5.1, §12a): K_1 = diag(1, 1, 1),
K_2 = diag(3000, 1000, 1500), k_xi = [1e-4, 1e-3, 1e-3], dtau_cap = [1800, 40, 40], zero-preserving
transform, funnel guard, delta_min = 1, delta_s_min = 4, gamma_max = 100, w_f = 50, zeta_f = 0.9
[all reconstructed; the paper's printed K_1 = diag(2e4, 1e4, 1e4), K_2 = diag(6, 5, 5) are either
numerically stiff or heave-unstable, docs/seeds/helideck.md §5.1]. Table 5 values are kept where they work.

Co-simulation decomposition (documented deviation from the spec's monolithic RK4): the block
integrates its own 25 states over each communication step with RK4, with q, q', f_hat and the
saturation excess dtau held (zero-order hold). The spec's reference evaluates the saturation inside
every RK4 stage; here dtau is the value the saturation block produced at the start of the step
(read only in ``advance``, so tau_c does not depend on it and the loop controller -> saturation
-> controller has no algebraic part).

Hold-lead compensation [co-simulation deviation, ``hold_lead``]: tau_c is held by the plant over
the next step, which acts like a delay of half a step. Near a boundary the barrier term P z_1 is a
very stiff, lightly damped spring (at 98 % of the heave funnel ~7.8e6 N/m with damping ratio
~0.03, omega*h ~ 0.15), and a held spring loses damping ~omega*h/2: the co-simulated loop then
oscillated and diverged at the second SS4 landing, where the monolithic RK4 reference (saturation
and feedback inside every stage) stays inside the funnel. Evaluating the feedback that goes into
tau_c at the predicted error e + (h/2) e' restores exactly the lost damping of a held spring (the
discrete loop is then neutral for an undamped spring and stable with any damping). The logged
z_1, chi, z_2 and the internal dynamics use the measured e. ``hold_lead = 0`` is the literal law.

ADS integration [spec deviation, ``ads_integrator``]: at the onset of a saturation the radial
term (|z_2^T dtau| + dtau^T dtau/2)/||kappa||^2 of (18) makes the kappa equation extremely stiff
(~1e6-1e9 1/s for ||kappa|| between kappa_a and kappa_b). Its exact solution from kappa = 0 settles
within a few ms on ||kappa|| just above kappa_a (where h(||kappa||) takes over) and stays there
while the saturation lasts; explicit RK4 at 1 ms instead throws kappa out of the band, towards the
outer branch ||kappa|| ~ |dtau|/2 (tens of N m at t = 0; the spec's reference shows max ||kappa|| ~ 71
there, this block with ``ads_integrator = 0`` 67) and, under a long heave saturation, into
sign-flipping spikes whose K_3 kappa drives tau_c the wrong way (the SS4 +-9 kN run diverged that
way). The default ``ads_integrator = 1`` integrates kappa exactly for its coefficients evaluated
implicitly at the end-of-step radius (:mod:`components.helideck.ads`); the other
states keep RK4, using kappa at the stage times from the same solution. ``ads_integrator = 0``
reproduces the spec's RK4 reference.

Initialisation from the first measurement [reconstructed, docs/seeds/helideck.md §12]: the block does not know q(0)
before the master delivers it, so at the first communication point it (a) relaxes the violated side
of each funnel ("admissibility = relax": rho(0) = e(0)/(1 - margin), margin 0.1, i.e.
rho_u,2/3(0) = 0.556 rad for e(0) = 0.5 rad) and (b) sets the chi filter to x_1(0) = chi(0). Both
are a function of the state and that first input only, so ``outputs`` computes them without
committing and ``advance`` commits them.

Funnel guard [reconstructed, docs/seeds/helideck.md §12]: when a new measurement places e outside
[guard_lo, guard_hi] of the funnel width, the corresponding xi_1 is increased so that e sits at
guard_target of the width from the relaxed bound. The reference applies it after each RK4 step;
here it is applied when the new q arrives (same instant, the next communication point), again
computed identically in ``outputs`` and committed in ``advance``. ``n_guard`` counts the
communication points at which it acted.

State ``x`` (25 floats): [xi_1a, xi_2a, xi_1b, xi_2b] x 3 channels, kappa (3), g_s, delta_s, g_r,
delta_r, chi-filter x_1 (3), x_2 (3); plus ``pending`` (first-sample initialisation due) and
``n_guard``.
"""
from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from components.core.block import Block, BlockError, Port
from components.helideck.ads import kappa_exponential
from components.helideck.dynamics import coriolis, inertia
from components.helideck.ppc_params import HelideckConventionalPpcParams, HelideckStbPpcParams

__all__ = ["HelideckStbPpc", "HelideckConventionalPpc", "HelideckStbPpcParams", "HelideckConventionalPpcParams"]

_FORCE = ("N", "N.m", "N.m")
_POS = ("m", "rad", "rad")
_VEL = ("m/s", "rad/s", "rad/s")
_CH = ("heave", "roll", "pitch")
NX = 25
KAPPA_FLUSH = 1e-30  # ||kappa|| below this (unsaturated) is set to exactly 0 [N, N m]
LEAD_CLAMP = 1e-3   # the predicted error of the hold-lead compensation stays this far inside the funnel
I_KAPPA, I_GS, I_DS, I_GR, I_DR, I_X1, I_X2 = 12, 15, 16, 17, 18, 19, 22


_OUTPUTS = (
    Port("tau_c", "output", _FORCE, "commanded input [F_z (N, +down), M_phi (N.m), M_theta (N.m)] (30)", 0.0, 3,
         ("q", "qdot", "f_hat")),
    Port("z2", "output", _VEL, "backstepping error z_2 = q' - chi [m/s, rad/s, rad/s] (15)", 0.0, 3, ("q", "qdot")),
    Port("e", "output", _POS, "stabilisation error e = q - q_d [m, rad, rad]", 0.0, 3, ("q",)),
    Port("rho_l", "output", _POS, "lower performance boundary rho_l (negative) [m, rad, rad] (6)", 0.0, 3, ("q",)),
    Port("rho_u", "output", _POS, "upper performance boundary rho_u (positive) [m, rad, rad] (7)", 0.0, 3, ("q",)),
    Port("z1", "output", "1", "transformed error z_1 [heave, roll, pitch] (10)", 0.0, 3, ("q",)),
    Port("chi", "output", _VEL, "intermediate control (virtual velocity) chi [m/s, rad/s, rad/s] (14)", 0.0, 3,
         ("q",)),
    Port("kappa", "output", _FORCE, "ADS state kappa [N, N.m, N.m] (18); zero for the conventional PPC", 0.0, 3, ()),
    Port("gamma_hat", "output", "", "adaptive bounds [gamma_s (ADS), gamma_r (robust term)]", 0.0, 2, ()),
    Port("relax_l", "output", _POS, "saturation-triggered relaxation k_xi xi_1a of rho_l [m, rad, rad]", 0.0, 3,
         ("q",)),
    Port("relax_u", "output", _POS, "saturation-triggered relaxation k_xi xi_1b of rho_u [m, rad, rad]", 0.0, 3,
         ("q",)),
    Port("n_guard", "output", "1", "number of communication points at which the funnel guard acted", 0.0, 1,
         ("q",)),
)

_INPUTS = (
    Port("q", "input", _POS, "measured platform pose, NED [z (m, +down), phi (rad), theta (rad)]", 0.0, 3),
    Port("qdot", "input", _VEL, "measured pose rate [z' (m/s), phi' (rad/s), theta' (rad/s)]", 0.0, 3),
    Port("f_hat", "input", _FORCE, "disturbance estimate f_hat = Theta_hat^T x_hat [N, N.m, N.m] (ADE)", 0.0, 3),
    Port("delta_tau", "input", _FORCE, "saturation excess dtau = tau - tau_c [N, N.m, N.m] from the saturation "
         "block; read only in advance (drives the boundaries and the ADS)", 0.0, 3),
)


class HelideckStbPpc(Block):
    """Adaptive antidisturbance PPC with saturation-triggered boundaries (paper §3; docs/seeds/helideck.md §§3-8)."""

    DESCRIPTION = ("Helideck PPC controller with saturation-triggered boundaries, auxiliary dynamic system "
                   "and backstepping (Li, Hu, Du 2025)")
    Params: ClassVar[type] = HelideckStbPpcParams   # the comparison controller below has its own
    INPUTS = _INPUTS
    OUTPUTS = _OUTPUTS
    STATE = ("x", "pending", "n_guard")
    # Structural switches (the conventional PPC turns them all off).
    TRIGGERED = True

    # ---- set-up -------------------------------------------------------------------------------
    def reset(self):
        p = self.p
        self._configure()
        x = [0.0] * NX
        if self._ads:
            x[I_GS] = float(p.gamma_s0)
            x[I_DS] = float(p.delta_s0)
        x[I_GR] = float(p.gamma_r0)
        x[I_DR] = float(p.delta_r0)
        self.x = x
        self.pending = True
        self.n_guard = 0
        self._last_dtau = [0.0, 0.0, 0.0]   # for the singularity message only (not dynamic state)

    def _configure(self):
        p = self.p
        self._al = [float(a - b) for a, b in zip(p.rho_l0, p.rho_linf)]
        self._au = [float(a - b) for a, b in zip(p.rho_u0, p.rho_uinf)]
        self._rli = [float(v) for v in p.rho_linf]
        self._rui = [float(v) for v in p.rho_uinf]
        self._mul = [float(v) for v in p.mu_l]
        self._muu = [float(v) for v in p.mu_u]
        self._qd = [float(v) for v in p.q_d]
        self._k1 = [float(v) for v in p.k1]
        self._k2 = [float(v) for v in p.k2]
        self._G1 = p.gravity_sign * p.m_p * p.g
        if self.TRIGGERED:
            self._ads = True
            self._kx = [float(v) for v in p.k_xi]
            self._w = [float(v) for v in p.omega_xi]
            self._kxw = [k * w for k, w in zip(self._kx, self._w)]
            self._dz = [(1.0 if p.literal_filter else 2.0) * z * w for z, w in zip(p.zeta_xi, p.omega_xi)]
            self._cap = [float(v) for v in p.dtau_cap]
            self._k3 = [float(v) for v in p.k3]
            self._kk = [float(v) for v in p.k_kappa]
            self._zp = bool(p.zero_preserving)
            self._guard_on = bool(p.funnel_guard)
            self._relax0 = bool(p.admissibility_relax)
        else:
            self._ads = False
            self._kx = [0.0, 0.0, 0.0]
            self._kxw = [0.0, 0.0, 0.0]
            self._k3 = [0.0, 0.0, 0.0]
            self._zp = True     # symmetric fixed funnels: identical to (5)/(10)
            self._guard_on = False
            self._relax0 = False

    # ---- the funnel and the intermediate control ------------------------------------------------
    def _exps(self, t):
        return ([math.exp(-m * t) for m in self._mul], [math.exp(-m * t) for m in self._muu])

    def _funnel(self, t, x, q, qdot, el, eu, full, lead=0.0):
        """Per channel: rho_l, rho_u, z_1, P, chi, z_2 (lists of 3). Raises BlockError when singular.

        ``lead`` > 0 evaluates the transformation at the predicted error e + lead e' (hold-lead
        compensation of the tau_c output, see the module docstring), its normalised position in
        the funnel clamped to [LEAD_CLAMP, 1 - LEAD_CLAMP].
        """
        rl_, ru_, z1_, P_, chi_, z2_ = [0.0] * 3, [0.0] * 3, [0.0] * 3, [0.0] * 3, [0.0] * 3, [0.0] * 3
        al, au, rli, rui, kx, kxw = self._al, self._au, self._rli, self._rui, self._kx, self._kxw
        zp = self._zp
        for i in range(3):
            j = 4 * i
            ali = al[i] * el[i]
            aui = au[i] * eu[i]
            rl = -ali - rli[i] - kx[i] * x[j]
            ru = aui + rui[i] + kx[i] * x[j + 2]
            drl = self._mul[i] * ali - kxw[i] * x[j + 1]
            dru = -self._muu[i] * aui + kxw[i] * x[j + 3]
            e = q[i] - self._qd[i]
            a = e - rl
            b = ru - e
            if not (a > 0.0 and b > 0.0):
                raise BlockError(self._singular_message(t, i, e, rl, ru, self._last_dtau[i]))
            if lead:
                w = ru - rl
                s = min(max((a + lead * qdot[i]) / w, LEAD_CLAMP), 1.0 - LEAD_CLAMP)
                a = s * w
                b = w - a
            z1 = 0.5 * math.log(a / b)
            P = (ru - rl) / (2.0 * a * b)
            Q = 0.5 * (drl / a + dru / b)
            if zp:
                z1 += 0.5 * math.log(ru / -rl)
                Q -= 0.5 * (dru / ru - drl / rl)
            chi = (Q - self._k1[i] * z1) / P
            chi_[i] = chi
            z2_[i] = qdot[i] - chi
            if full:
                rl_[i], ru_[i], z1_[i], P_[i] = rl, ru, z1, P
        return rl_, ru_, z1_, P_, chi_, z2_

    def _singular_message(self, t, i, e, rl, ru, dtau):
        what = "conventional PPC" if not self.TRIGGERED else "PPC transformation"
        why = (f"the {_CH[i]} input was saturated at the last step (tau - tau_c = {dtau:.6g})" if dtau
               else f"the {_CH[i]} input was not saturated at the last step")
        return (f"{what} singular at t = {t:.6g} s: the {_CH[i]} error e_{i + 1} = {e:.6g} left the prescribed "
                f"performance funnel (rho_l, rho_u) = ({rl:.6g}, {ru:.6g}), where ln((e - rho_l)/(rho_u - e)) is "
                f"undefined; {why}")

    # ---- first-sample initialisation and funnel guard (computed, not committed, in outputs) -----
    def _effective_state(self, t, q, qdot):
        """State at the communication point t given the new measurement: (x, guard_fired)."""
        x = self.x
        if self.pending:
            x = self._initial_state(t, q, qdot)
        if self._guard_on:
            return self._guarded(t, x, q)
        return x, False

    def _initial_state(self, t, q, qdot):
        p = self.p
        x = list(self.x)
        el, eu = self._exps(t)
        if self._relax0:
            m = 1.0 - p.admissibility_margin
            for i in range(3):
                e = q[i] - self._qd[i]
                rl = -self._al[i] * el[i] - self._rli[i]
                ru = self._au[i] * eu[i] + self._rui[i]
                if e >= m * ru:
                    x[4 * i + 2] = (e / m - ru) / self._kx[i]
                elif e <= m * rl:
                    x[4 * i] = (rl - e / m) / self._kx[i]
        if self._guard_on:
            x, _ = self._guarded(t, x, q)
        chi = self._funnel(t, x, q, qdot, el, eu, False)[4]
        for i in range(3):
            x[I_X1 + i] = chi[i]
            x[I_X2 + i] = 0.0
        return x

    def _guarded(self, t, x, q):
        p = self.p
        el, eu = self._exps(t)
        lo, hi, tg = p.guard_lo, p.guard_hi, p.guard_target
        fired = False
        for i in range(3):
            j = 4 * i
            rl = -self._al[i] * el[i] - self._rli[i] - self._kx[i] * x[j]
            ru = self._au[i] * eu[i] + self._rui[i] + self._kx[i] * x[j + 2]
            e = q[i] - self._qd[i]
            s = (e - rl) / (ru - rl)
            if s > hi:
                if not fired:
                    x, fired = list(x), True
                ru_new = rl + (e - rl) / (1.0 - tg)
                x[j + 2] += (ru_new - ru) / self._kx[i]
            elif s < lo:
                if not fired:
                    x, fired = list(x), True
                rl_new = (e - tg * ru) / (1.0 - tg)
                x[j] += (rl - rl_new) / self._kx[i]
        return x, fired

    # ---- outputs --------------------------------------------------------------------------------
    def outputs(self, t, u):
        uu = u.tolist()
        q, qdot, fh = uu[0:3], uu[3:6], uu[6:9]
        x, fired = self._effective_state(t, q, qdot)
        el, eu = self._exps(t)
        rl, ru, z1, P, chi, z2 = self._funnel(t, x, q, qdot, el, eu, True)
        p = self.p
        lead = p.hold_lead
        if lead:
            # The feedback that the plant holds over the next step, from the predicted error.
            _, _, z1f, Pf, chif, z2f = self._funnel(t, x, q, qdot, el, eu, True, lead)
        else:
            z1f, Pf, chif, z2f = z1, P, chi, z2
        # eta_r (31) with the delta floor.
        nz2 = math.sqrt(z2f[0] * z2f[0] + z2f[1] * z2f[1] + z2f[2] * z2f[2])
        gr = x[I_GR]
        cr = gr * gr / (gr * nz2 + max(x[I_DR], p.delta_min))
        # Nominal model terms C chi + G + M chi_f'.
        ph, th = q[1], q[2]
        m22, m23, m33 = inertia(ph, th, p.I_x, p.I_y, p.I_z, p.rigid_body_inertia)
        c22, c23, c32, c33 = coriolis(ph, th, qdot[1], qdot[2], p.I_x, p.I_y, p.I_z, p.rigid_body_inertia,
                                      p.paper_coriolis)
        wf = p.omega_f
        cf1, cf2, cf3 = wf * x[I_X2], wf * x[I_X2 + 1], wf * x[I_X2 + 2]
        model = (self._G1 + p.m_p * cf1,
                 c22 * chif[1] + c23 * chif[2] + m22 * cf2 + m23 * cf3,
                 c32 * chif[1] + c33 * chif[2] + m23 * cf2 + m33 * cf3)
        k2, k3 = self._k2, self._k3
        tau_c = [-Pf[i] * z1f[i] - k2[i] * z2f[i] + k3[i] * x[I_KAPPA + i] + model[i] - fh[i] - cr * z2f[i]
                 for i in range(3)]
        if not all(math.isfinite(v) for v in tau_c):
            raise BlockError(f"commanded input not finite at t = {t:.6g} s: tau_c = {tau_c}")
        kx = self._kx
        e = [q[i] - self._qd[i] for i in range(3)]
        return np.array(tau_c + z2 + e + rl + ru + z1 + chi
                        + x[I_KAPPA:I_KAPPA + 3] + [x[I_GS], x[I_GR]]
                        + [kx[0] * x[0], kx[1] * x[4], kx[2] * x[8]]
                        + [kx[0] * x[2], kx[1] * x[6], kx[2] * x[10]]
                        + [float(self.n_guard + (1 if fired else 0))])

    # ---- dynamics -------------------------------------------------------------------------------
    def _deriv(self, t, x, q, qdot, dtau, el, eu):
        p = self.p
        chi, z2 = self._funnel(t, x, q, qdot, el, eu, False)[4:]
        d = [0.0] * NX
        if self._ads:
            w, dz, cap = self._w, self._dz, self._cap
            for i in range(3):
                j = 4 * i
                dti = dtau[i]
                ua = ub = 0.0
                if dti < 0.0:
                    ua = min(-dti, cap[i])
                elif dti > 0.0:
                    ub = min(dti, cap[i])
                wi = w[i]
                d[j] = wi * x[j + 1]
                d[j + 1] = -dz[i] * x[j + 1] - wi * x[j] + wi * ua
                d[j + 2] = wi * x[j + 3]
                d[j + 3] = -dz[i] * x[j + 3] - wi * x[j + 2] + wi * ub
            # Auxiliary dynamic system (18)-(21).
            k0, k1_, k2_ = x[I_KAPPA], x[I_KAPPA + 1], x[I_KAPPA + 2]
            nk = math.sqrt(k0 * k0 + k1_ * k1_ + k2_ * k2_)
            gs = x[I_GS]
            cs = gs * gs / (gs * nk + max(x[I_DS], p.delta_s_min))
            ka, kb = p.kappa_a, p.kappa_b
            if nk <= ka:
                extra = 0.0
            else:
                ztd = (abs(z2[0] * dtau[0] + z2[1] * dtau[1] + z2[2] * dtau[2])
                       + 0.5 * (dtau[0] * dtau[0] + dtau[1] * dtau[1] + dtau[2] * dtau[2]))
                if nk < kb:
                    s = (nk - ka) / (kb - ka)
                    extra = s * s * (3.0 - 2.0 * s) * ztd / (nk * nk)
                else:
                    extra = ztd / (nk * nk)
            kk = self._kk
            d[I_KAPPA] = -(kk[0] + extra + cs) * k0 + dtau[0]
            d[I_KAPPA + 1] = -(kk[1] + extra + cs) * k1_ + dtau[1]
            d[I_KAPPA + 2] = -(kk[2] + extra + cs) * k2_ + dtau[2]
            d[I_GS] = p.lambda_s1 * _proj1(nk, gs, p.gamma_s_max, p.proj_eps)
            d[I_DS] = -p.lambda_s2 * x[I_DS]
        nz2 = math.sqrt(z2[0] * z2[0] + z2[1] * z2[1] + z2[2] * z2[2])
        d[I_GR] = p.lambda_r1 * _proj1(nz2, x[I_GR], p.gamma_r_max, p.proj_eps)
        d[I_DR] = -p.lambda_r2 * x[I_DR]
        wf = p.omega_f
        c = 2.0 * p.zeta_f * wf
        for i in range(3):
            d[I_X1 + i] = wf * x[I_X2 + i]
            d[I_X2 + i] = -c * x[I_X2 + i] - wf * (x[I_X1 + i] - chi[i])
        return d

    def _kappa_exponential(self, t, x, q, qdot, dtau, ex, h):
        """ADS step of ``ads_integrator = 1``: (kappa(t + h/2), kappa(t + h)), exponential and
        implicit in ||kappa|| (:func:`components.helideck.ads.kappa_exponential`)."""
        k0 = x[I_KAPPA:I_KAPPA + 3]
        unsaturated = not (dtau[0] or dtau[1] or dtau[2])
        if unsaturated and k0[0] * k0[0] + k0[1] * k0[1] + k0[2] * k0[2] < KAPPA_FLUSH ** 2:
            # Flushed to exactly zero once negligible (the decay from kappa_a takes ~1e5 steps
            # to underflow otherwise).
            return [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        p = self.p
        z2 = ([0.0, 0.0, 0.0] if unsaturated
              else self._funnel(t, x, q, qdot, ex[0], ex[1], False)[5])
        ztd = (abs(z2[0] * dtau[0] + z2[1] * dtau[1] + z2[2] * dtau[2])
               + 0.5 * (dtau[0] * dtau[0] + dtau[1] * dtau[1] + dtau[2] * dtau[2]))
        return kappa_exponential(k0, dtau, ztd, x[I_GS], max(x[I_DS], p.delta_s_min), p.kappa_a, p.kappa_b,
                                 self._kk, h)

    def advance(self, t, dt, u):
        uu = u.tolist()
        q, qdot, dtau = uu[0:3], uu[3:6], uu[9:12]
        x, fired = self._effective_state(t, q, qdot)
        self._last_dtau = dtau
        self.pending = False
        if fired:
            self.n_guard += 1
        n = self.p.n_sub
        h = dt / n
        deriv = self._deriv
        expo = self._ads and self.p.ads_integrator == 1
        for k in range(n):
            ts = t + k * h
            e0 = self._exps(ts)
            em = self._exps(ts + 0.5 * h)
            e1 = self._exps(ts + h)
            h2 = 0.5 * h
            if expo:
                km, k_end = self._kappa_exponential(ts, x, q, qdot, dtau, e0, h)
            k1 = deriv(ts, x, q, qdot, dtau, *e0)
            s2 = [a + h2 * b for a, b in zip(x, k1)]
            if expo:
                s2[I_KAPPA:I_KAPPA + 3] = km
            k2 = deriv(ts + h2, s2, q, qdot, dtau, *em)
            s3 = [a + h2 * b for a, b in zip(x, k2)]
            if expo:
                s3[I_KAPPA:I_KAPPA + 3] = km
            k3 = deriv(ts + h2, s3, q, qdot, dtau, *em)
            s4 = [a + h * b for a, b in zip(x, k3)]
            if expo:
                s4[I_KAPPA:I_KAPPA + 3] = k_end
            k4 = deriv(ts + h, s4, q, qdot, dtau, *e1)
            h6 = h / 6.0
            x = [a + h6 * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]
            if expo:
                x[I_KAPPA:I_KAPPA + 3] = k_end
        p = self.p
        # Numerical guard of the projection (docs/seeds/helideck.md §7): a large step can overshoot the epsilon band.
        x[I_GR] = min(max(x[I_GR], 0.0), p.gamma_r_max)
        if self._ads:
            x[I_GS] = min(max(x[I_GS], 0.0), p.gamma_s_max)
        if not all(math.isfinite(v) for v in x):
            raise BlockError(f"controller state became non-finite at t = {t + dt:.6g} s")
        self.x = x


def _proj1(y, theta, theta_max, eps):
    """Scalar smooth projection (docs/seeds/helideck.md §7), inlined from :func:`components.helideck.funnel.proj_scalar`."""
    tm2 = theta_max * theta_max
    f = ((1.0 + eps) * theta * theta - tm2) / (eps * tm2)
    if f > 0.0 and y * theta > 0.0:
        return y * (1.0 - f)
    return y


class HelideckConventionalPpc(HelideckStbPpc):
    """Conventional PPC (fixed symmetric boundaries, no ADS): the paper's comparison controller.

    Same ports as :class:`HelideckStbPpc` so a scenario can swap it in; ``delta_tau`` is accepted
    and ignored, ``kappa`` stays 0. Raises BlockError when the error reaches a boundary.
    """

    DESCRIPTION = "Helideck conventional PPC (fixed boundaries, no saturation handling): comparison controller"
    Params = HelideckConventionalPpcParams
    TRIGGERED = False
