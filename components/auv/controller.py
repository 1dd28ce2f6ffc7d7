"""Predefined-time prescribed-performance backstepping controller on SE(3) (docs/seeds/auv.md §2-§4, §6).

Paper: An, Liao, Jia, Jiang, "Globally nonsingular prescribed performance control of an AUV on
SE(3)...", J. Mar. Sci. Eng. 2026 (eqs. (46), (54), (64)). All formulas are the spec's
[reconstructed] ones (the article's equations were lost), structure as the paper describes:

1. tracking errors e = [Theta; b_e], xi_e, Psi_dot = d/dt Ad_{h^-1} xi_d            (docs/seeds/auv.md §2)
2. error transformation -> (z, eps, Xi, phi) with eps_dot = Xi (G(e) xi_e - phi)   (docs/seeds/auv.md §3, §6)
   ``method`` 0 = proposed skew-mapped T (never singular), 1 = global bound [29],
   2 = shifting function [33]; methods 1/2 raise BlockError when |z_i| >= 1 (singularity).
3. virtual law    alpha = G^-1 [phi - Xi^-1 (K1 eps + Phi_p(eps; T_c))]                      (46)
4. S = xi_e - alpha - lambda, alpha_dot from a dirty-derivative filter (tau_f)              (§4.3)
5. tau_c = -F0 - Delta_hat + M0 [Psi_dot + alpha_dot - Psi_lambda - K2 S - Phi_p(S; T_c)
                                 - gamma G^T Xi eps]                                        (64)

F0, M0 are the nominal model (``nominal_factor`` x the ODIN parameters, paper: 1.2).
Delta_hat comes from the predefined-time observer (auv_observer), lambda and
Psi_lambda = K_lambda lambda + Phi_p(lambda; T_lambda) from the anti-saturation compensator
(auv_compensator), which integrates lambda_dot = -Psi_lambda + M0^-1 (sat(tau_c) - tau_c).

alpha_dot filter [reconstructed, docs/seeds/auv.md §4.3]: alpha_f_dot = (alpha - alpha_f)/tau_f,
alpha_dot = (alpha - alpha_f)/tau_f, alpha_f(0) = alpha(0), discretised at the controller's
sample like the rest of the discrete controller side (paper: fixed-step discrete Simulink at
0.01 s). ``alpha_filter = 0`` (default): forward Euler alpha_f += (dt/tau_f)(alpha - alpha_f),
exact on ramps. ``alpha_filter = 1``: exact zero-order-hold solution
alpha_f <- alpha + (alpha_f - alpha) exp(-dt/tau_f), which over-estimates a ramp's slope by
~18 % at dt/tau_f = 1/3. Measured effect on the spec's checks (forward Euler, observer with one
Euler step): Case 1 IC3 reaches |b_e| < 1e-3 m at 2.8 s (exact ZOH: 3.03 s, misses the 3 s check);
Case 3 RMSE_R of the proposed method 4.9 % above the best (exact ZOH: 1 %).

State: ``_alpha_f`` (6 floats), ``_started`` (bool: alpha_f initialised from the first sample).
The transformation is the attribute ``transform`` (an object with ``__call__(t, e) -> (z, eps,
Xi, phi, rho)``): swapping it is the only difference between the three methods (docs/seeds/auv.md §8 item 12).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import Block, BlockError, ParameterError, Port, check_positive, param

from .model import ModelParams, RigidBody, check_nominal_factor, grid_time, nominal_factor_param
from .ppc import (CothBound, ExpBound, GlobalBoundTransform, PhiP, ProposedTransform, ShiftedTransform,
                  ShiftFunction)
from .se3 import A_coeff, Jr_coeff, apply_At, apply_Jr, tracking_errors

__all__ = ["AuvController", "make_transform"]

_W = "[torque Mx, My, Mz (N.m); force Fx, Fy, Fz (N)] in body axes"
_V = "[p, q, r (rad/s); u, v, w (m/s)] body axes"
_E = "[Theta_x, Theta_y, Theta_z (rad); b_e,x, b_e,y, b_e,z (m)]"
WRENCH_UNITS = ("N.m",) * 3 + ("N",) * 3
VEL_UNITS = ("rad/s",) * 3 + ("m/s",) * 3
ERR_UNITS = ("rad",) * 3 + ("m",) * 3
METHODS = {0: "proposed", 1: "method 1", 2: "method 2"}


def make_transform(p) -> ProposedTransform | GlobalBoundTransform | ShiftedTransform:
    """The (eps, Xi, phi) block the parameters select (method 0, 1 or 2)."""
    a = 1.0 if p.t0_half else 2.0
    att = ExpBound(p.rho0_att, p.rhoinf_att, p.l_att)
    pos = ExpBound(p.rho0_pos, p.rhoinf_pos, p.l_pos)
    if p.method == 0:
        return ProposedTransform(att, pos, p.beta, a, "shear" if p.variant == 0 else "rotation")
    if p.method == 1:
        return GlobalBoundTransform(CothBound(p.m1_kappa_att, p.m1_iota, p.rhoinf_att),
                                    CothBound(p.m1_kappa_pos, p.m1_iota, p.rhoinf_pos), a)
    return ShiftedTransform(att, pos, ShiftFunction(p.m2_phi0, p.m2_T_phi, p.m2_n), a)


class AuvController(Block):
    """Globally nonsingular PPC backstepping law with selectable error transformation."""

    DESCRIPTION = ("Predefined-time PPC backstepping controller of an AUV on SE(3) (An et al., JMSE 2026, "
                   "eqs. 46/54/64) with selectable error transformation: proposed / method 1 / method 2")

    @dataclass(frozen=True)
    class Params(ModelParams):
        nominal_factor: float = nominal_factor_param()
        method: int = param(0, "1", "error transformation: 0 proposed skew-mapped T (docs/seeds/auv.md §3.3), "
                                    "1 global-bound PPC [29], 2 shifting-function PPC [33] (docs/seeds/auv.md §6)")
        beta: float = param(0.17453292519943295, "rad", "skew angle beta of the proposed T (paper Remark 1: 10 deg)")
        variant: int = param(0, "1", "proposed T: 0 horizontal shear (default), 1 rotation of the graph (docs/seeds/auv.md §3.3)")
        t0_half: bool = param(True, "1", "T0 = 1/2 ln((1+z)/(1-z)) if true, ln((1+z)/(1-z)) if false (docs/seeds/auv.md §3.2)")
        rho0_att: float = param(1.5, "rad", "attitude bound rho_R(0) (Case 1) [reconstructed]")
        rhoinf_att: float = param(0.02, "rad", "attitude bound rho_R(inf) [reconstructed]")
        l_att: float = param(0.8, "1/s", "attitude bound decay rate l_R [reconstructed]")
        rho0_pos: float = param(4.0, "m", "position bound rho_b(0) (Case 1) [reconstructed]")
        rhoinf_pos: float = param(0.05, "m", "position bound rho_b(inf) [reconstructed]")
        l_pos: float = param(0.3, "1/s", "position bound decay rate l_b [reconstructed]")
        m1_kappa_att: float = param(0.5, "1/s", "method 1: rate kappa of coth(kappa t + iota), attitude")
        m1_kappa_pos: float = param(0.4, "1/s", "method 1: rate kappa of coth(kappa t + iota), position")
        m1_iota: float = param(0.1, "1", "method 1: offset iota of coth(kappa t + iota)")
        m2_phi0: float = param(0.05, "1", "method 2: shifting function initial value phi0")
        m2_T_phi: float = param(6.0, "s", "method 2: shifting time T_phi")
        m2_n: float = param(3.0, "1", "method 2: shifting exponent n")
        T_c: float = param(4.0, "s", "controller predefined time T_c [reconstructed]")
        p: float = param(0.3, "1", "predefined-time exponent p in (0, 1) (keep <= 0.3 at 0.01 s)")
        k1: tuple = param((0.3,) * 6, "1/s", "virtual-law gains K1 (diagonal, order of e)")
        k2: tuple = param((2.0,) * 6, "1/s", "control-law gains K2 (diagonal, order of xi)")
        gamma: float = param(0.01, "1", "weight gamma of V1 in the cross term (docs/seeds/auv.md §4.3) [reconstructed]")
        tau_f: float = param(0.03, "s", "time constant of the alpha_dot dirty-derivative filter [reconstructed]")
        alpha_filter: int = param(0, "1", "alpha_dot filter discretisation: 0 forward Euler at the sample "
                                          "(default), 1 exact zero-order-hold solution")

        def __post_init__(self) -> None:
            super().__post_init__()
            check_nominal_factor(self.nominal_factor)
            if self.method not in METHODS:
                raise ParameterError(f"method: expected 0 (proposed), 1 or 2, got {self.method!r}")
            if self.alpha_filter not in (0, 1):
                raise ParameterError(f"alpha_filter: expected 0 (forward Euler) or 1 (exact ZOH), "
                                     f"got {self.alpha_filter!r}")
            if self.variant not in (0, 1):
                raise ParameterError(f"variant: expected 0 (shear) or 1 (rotation), got {self.variant!r}")
            if not (0.0 < self.beta < 0.5 * math.pi):
                raise ParameterError(f"beta: expected a skew angle in (0, pi/2) rad, got {self.beta!r}")
            a = 1.0 if self.t0_half else 2.0
            if self.variant == 1 and not self.beta < math.atan(a):
                raise ParameterError(f"beta: expected < atan(T0'(0)) = {math.atan(a):.4f} rad for the rotation "
                                     f"variant (monotone), got {self.beta!r}")
            for what in ("att", "pos"):
                r0, ri, l = getattr(self, f"rho0_{what}"), getattr(self, f"rhoinf_{what}"), getattr(self, f"l_{what}")  # noqa: E741 - l: the paper's decay rate
                check_positive(f"rhoinf_{what}", ri)
                check_positive(f"l_{what}", l)
                if not r0 > ri:
                    raise ParameterError(f"rho0_{what}: expected > rhoinf_{what} = {ri}, got {r0!r}")
            for name in ("m1_kappa_att", "m1_kappa_pos", "m1_iota", "m2_T_phi", "T_c", "gamma", "tau_f"):
                check_positive(name, getattr(self, name))
            if not (0.0 < self.m2_phi0 <= 1.0):
                raise ParameterError(f"m2_phi0: expected a value in (0, 1], got {self.m2_phi0!r}")
            if not self.m2_n >= 1.0:
                raise ParameterError(f"m2_n: expected >= 1, got {self.m2_n!r}")
            if not (0.0 < self.p < 1.0):
                raise ParameterError(f"p: expected a value in (0, 1), got {self.p!r}")
            for name in ("k1", "k2"):
                v = getattr(self, name)
                if len(v) != 6:
                    raise ParameterError(f"{name}: expected 6 diagonal gains, got {len(v)}")
                check_positive(name, v)

    INPUTS = (
        Port("R", "input", "1", "measured attitude R (body->NED), row-major R11,R12,...,R33", size=9,
             start=(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)),
        Port("b", "input", "m", "measured NED position (north, east, down)", size=3),
        Port("xi", "input", VEL_UNITS, "measured body velocity xi = [Omega; nu] " + _V, size=6),
        Port("R_d", "input", "1", "desired attitude R_d (desired body->NED), row-major R11,R12,...,R33", size=9,
             start=(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)),
        Port("b_d", "input", "m", "desired NED position (north, east, down)", size=3),
        Port("xi_d", "input", VEL_UNITS, "desired body velocity xi_d = [Omega_d; nu_d] (xi_d^ = g_d^-1 g_d_dot), "
             "[p, q, r (rad/s); u, v, w (m/s)] in the desired body frame", size=6),
        Port("xi_d_dot", "input", ("rad/s2",) * 3 + ("m/s2",) * 3,
             "time derivative of xi_d [Omega_d_dot; nu_d_dot] in the desired body frame", size=6),
        Port("delta_hat", "input", WRENCH_UNITS, "observer estimate of the lumped uncertainty Delta, " + _W,
             size=6),
        Port("lambda", "input", VEL_UNITS, "anti-saturation compensator state lambda (units of xi), " + _V,
             size=6),
        Port("psi_lambda", "input", ("rad/s2",) * 3 + ("m/s2",) * 3,
             "compensator decay term Psi_lambda = K_lambda lambda + Phi_p(lambda; T_lambda)", size=6),
    )
    _ALL = ("R", "b", "xi", "R_d", "b_d", "xi_d", "xi_d_dot", "delta_hat", "lambda", "psi_lambda")
    _POSE = ("R", "b", "R_d", "b_d")
    OUTPUTS = (
        Port("tau_c", "output", WRENCH_UNITS, "commanded (unsaturated) control wrench tau_c, " + _W, size=6,
             depends_on=_ALL),
        Port("e", "output", ERR_UNITS, "configuration error e = [Theta; b_e] = [log(R_d^T R)^v; R_d^T (b - b_d)] "
             + _E, size=6, depends_on=_POSE),
        Port("rho", "output", ERR_UNITS, "performance envelope on e, order of e: |e_i| < rho_i <=> |z_i| < 1 "
             "(method 1: rho_g(t); method 2: rho(t)/phi(t))", size=6, depends_on=()),
        Port("z", "output", "1", "normalised error z = e/rho (method 2: phi e/rho); |z_i| > 1: outside the "
             "envelope, order of e", size=6,
             depends_on=_POSE),
        Port("eps", "output", "1", "transformed (unconstrained) error eps = T(z) (methods 1/2: T0(z)), order of e",
             size=6, depends_on=_POSE),
        Port("xi_e", "output", VEL_UNITS, "velocity error xi_e = xi - Ad_{h^-1} xi_d, " + _V, size=6,
             depends_on=("R", "b", "xi", "R_d", "b_d", "xi_d")),
    )
    STATE = ("_alpha_f", "_started")

    def reset(self) -> None:
        p = self.p
        self.transform = make_transform(p)
        self._nom = RigidBody(p, p.nominal_factor)
        self._phi = PhiP(p.p, p.T_c, 6)
        self._alpha_f = [0.0] * 6
        self._started = False
        self._key: tuple[float, bytes] | None = None
        self._cached: tuple | None = None
        self._y = np.zeros(self.n_outputs())

    # ---- the law -----------------------------------------------------------------------------
    def _law(self, t: float, u: np.ndarray):
        t = grid_time(t)
        key = (t, u.tobytes())
        if key == self._key:
            return self._cached
        p = self.p
        uu = u.tolist()
        R, b, xi = uu[0:9], uu[9:12], uu[12:18]
        e, th, Re, xi_e, psid = tracking_errors(R, b, xi, uu[18:27], uu[27:30], uu[30:36], uu[36:42])
        z, eps, Xi, ph, rho = self.transform(t, e)
        phi, k1, k2 = self._phi, p.k1, p.k2
        # (46): alpha = G^-1 [phi - Xi^-1 (K1 eps + Phi_p(eps))],  G^-1 = blkdiag(J_r, R_e^T)
        v = [ph[i] - (k1[i] * eps[i] + phi(eps[i])) / Xi[i] for i in range(6)]
        T = e[0:3]
        aO = apply_Jr(T, Jr_coeff(th), v[0:3])
        e0, e1, e2, e3, e4, e5, e6, e7, e8 = Re
        aN = (e0 * v[3] + e3 * v[4] + e6 * v[5], e1 * v[3] + e4 * v[4] + e7 * v[5],
              e2 * v[3] + e5 * v[4] + e8 * v[5])
        alpha = [aO[0], aO[1], aO[2], aN[0], aN[1], aN[2]]
        if self._started:
            af, itf = self._alpha_f, 1.0 / p.tau_f
            alpha_dot = [(alpha[i] - af[i]) * itf for i in range(6)]
        else:
            alpha_dot = [0.0] * 6
        lam, psil, dhat = uu[48:54], uu[54:60], uu[42:48]
        S = [xi_e[i] - alpha[i] - lam[i] for i in range(6)]
        # gamma G^T Xi eps, G^T = blkdiag(A^T, R_e^T)
        w = [Xi[i] * eps[i] for i in range(6)]
        gO = apply_At(T, A_coeff(th), w[0:3])
        gN = (e0 * w[3] + e3 * w[4] + e6 * w[5], e1 * w[3] + e4 * w[4] + e7 * w[5],
              e2 * w[3] + e5 * w[4] + e8 * w[5])
        gte = (gO[0], gO[1], gO[2], gN[0], gN[1], gN[2])
        F0 = self._nom.forces(R[6:9], xi)
        M0, g = self._nom.M, p.gamma
        tau = [-F0[i] - dhat[i] + M0[i] * (psid[i] + alpha_dot[i] - psil[i] - k2[i] * S[i] - phi(S[i])
                                          - g * gte[i]) for i in range(6)]
        out = (tau, e, rho, z, eps, xi_e, alpha)
        self._key, self._cached = key, out
        return out

    def outputs(self, t: float, u: np.ndarray) -> np.ndarray:
        tau, e, rho, z, eps, xi_e, _ = self._law(t, u)
        y = self._y
        y[0:6] = tau
        y[6:12] = e
        y[12:18] = rho
        y[18:24] = z
        y[24:30] = eps
        y[30:36] = xi_e
        return y.copy()

    def advance(self, t: float, dt: float, u: np.ndarray) -> None:
        alpha = self._law(t, u)[6]
        if not self._started:
            self._alpha_f = list(alpha)
            self._started = True
        af = self._alpha_f
        if self.p.alpha_filter == 0:
            g = dt / self.p.tau_f
            if g >= 2.0:
                raise BlockError(f"alpha_dot filter unstable: step {dt} s >= 2 tau_f = {2 * self.p.tau_f} s")
            self._alpha_f = [af[i] + g * (alpha[i] - af[i]) for i in range(6)]
        else:
            g = math.exp(-dt / self.p.tau_f)
            self._alpha_f = [alpha[i] + (af[i] - alpha[i]) * g for i in range(6)]
        # the cache holds alpha_dot computed with the old alpha_f: invalidate it
        self._key = None

    def set_state(self, state) -> None:
        super().set_state(state)
        self._key = None
