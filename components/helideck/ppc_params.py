"""Parameters of the helideck PPC controllers (:mod:`components.helideck.controller`, which
explains each mechanism): the nominal model, the funnels, the backstepping and robust-term gains,
and for the saturation-triggered controller the boundary filters, the ADS and the guards.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from components.core.block import ParameterError, check_count, param
from components.helideck.dynamics import NominalModelParams

__all__ = ["HelideckStbPpcParams", "HelideckConventionalPpcParams"]


def _vec3(name, v, positive=False, nonneg=False):
    if len(v) != 3 or not all(math.isfinite(float(x)) for x in v):
        raise ParameterError(f"{name}: expected 3 finite values, got {v!r}")
    if positive and not all(float(x) > 0 for x in v):
        raise ParameterError(f"{name}: expected 3 values > 0, got {v!r}")
    if nonneg and not all(float(x) >= 0 for x in v):
        raise ParameterError(f"{name}: expected 3 values >= 0, got {v!r}")


def _pos(name, v, allow_zero=False):
    ok = (v >= 0) if allow_zero else (v > 0)
    if not (ok and math.isfinite(v)):
        raise ParameterError(f"{name}: expected a finite value {'>= 0' if allow_zero else '> 0'}, got {v!r}")


@dataclass(frozen=True)
class _PpcCommonParams(NominalModelParams):
    """Parameters shared by the saturation-triggered and the conventional PPC controllers."""

    q_d: tuple = param((0.0, 0.0, 0.0), "", "desired [z (m), phi (rad), theta (rad)] (paper: 0)")
    mu_l: tuple = param((0.5, 0.5, 0.5), "1/s", "decay rates mu_l,i of the lower boundaries (Table 5)")
    mu_u: tuple = param((0.5, 0.5, 0.5), "1/s", "decay rates mu_u,i of the upper boundaries (Table 5)")
    rho_l0: tuple = param((2.01, 0.05, 0.05), "", "|rho_l,i(0)| before relaxation [m, rad, rad] (Table 5)")
    rho_u0: tuple = param((2.01, 0.05, 0.05), "", "rho_u,i(0) before relaxation [m, rad, rad] (Table 5)")
    rho_linf: tuple = param((0.01, 0.005, 0.005), "", "|rho_l,i(inf)| [m, rad, rad] (Table 5)")
    rho_uinf: tuple = param((0.01, 0.005, 0.005), "", "rho_u,i(inf) [m, rad, rad] (Table 5)")
    k1: tuple = param((1.0, 1.0, 1.0), "1/s", "K_1 diagonal (docs/seeds/helideck.md §5.1 reconstructed; paper prints 2e4, 1e4, 1e4)")
    k2: tuple = param((3000.0, 1000.0, 1500.0), "", "K_2 diagonal [N.s/m, N.m.s/rad, N.m.s/rad] "
                      "(docs/seeds/helideck.md §5.1 reconstructed; paper prints 6, 5, 5)")
    lambda_r1: float = param(10.0, "1/s", "adaptation gain lambda_r,1 of gamma_r (Table 5)")
    lambda_r2: float = param(2.0, "1/s", "decay rate lambda_r,2 of delta_r (Table 5)")
    gamma_r0: float = param(0.0, "", "gamma_r(0) [reconstructed]")
    delta_r0: float = param(1.0, "", "delta_r(0) > 0 [reconstructed]")
    gamma_r_max: float = param(100.0, "", "projection bound of gamma_r [reconstructed]")
    delta_min: float = param(1.0, "", "floor of delta_r inside eta_r (31) [reconstructed]")
    proj_eps: float = param(0.1, "1", "projection band epsilon (docs/seeds/helideck.md §7)")
    omega_f: float = param(50.0, "rad/s", "natural frequency w_f of the chi command filter (docs/seeds/helideck.md §8)")
    zeta_f: float = param(0.9, "1", "damping zeta_f of the chi command filter")
    n_sub: int = param(1, "1", "RK4 sub-steps per communication step")
    hold_lead: float = param(5e-4, "s", "hold-lead compensation: tau_c is evaluated at the predicted error "
                             "e + hold_lead*e' (half the communication step compensates the zero-order hold "
                             "of tau_c; 0 = the literal law) [co-simulation deviation, see docstring]")

    def __post_init__(self):
        super().__post_init__()
        for name in ("q_d", "mu_l", "mu_u", "k1", "k2"):
            _vec3(name, getattr(self, name), nonneg=name not in ("q_d",))
        for name in ("rho_l0", "rho_u0", "rho_linf", "rho_uinf", "k1"):
            _vec3(name, getattr(self, name), positive=True)
        for i in range(3):
            if self.rho_l0[i] < self.rho_linf[i] or self.rho_u0[i] < self.rho_uinf[i]:
                raise ParameterError(f"rho_l0/rho_u0: expected rho_0 >= rho_inf in every channel, got rho_l0 = "
                                     f"{self.rho_l0}, rho_linf = {self.rho_linf}, rho_u0 = {self.rho_u0}, "
                                     f"rho_uinf = {self.rho_uinf}")
        for name in ("delta_r0", "gamma_r_max", "omega_f", "zeta_f"):
            _pos(name, getattr(self, name))
        for name in ("lambda_r1", "lambda_r2", "gamma_r0", "delta_min", "hold_lead"):
            _pos(name, getattr(self, name), allow_zero=True)
        if not (0.0 < self.proj_eps < 1.0):
            raise ParameterError(f"proj_eps: expected a value in (0, 1), got {self.proj_eps!r}")
        if self.gamma_r0 > self.gamma_r_max:
            raise ParameterError(f"gamma_r0: expected <= gamma_r_max = {self.gamma_r_max}, got {self.gamma_r0!r}")
        check_count("n_sub", self.n_sub)


@dataclass(frozen=True)
class HelideckStbPpcParams(_PpcCommonParams):
    k3: tuple = param((8.0, 5.0, 5.0), "1", "K_3 diagonal: anti-windup gain on kappa (Table 5)")
    omega_xi: tuple = param((1.0, 1.0, 1.0), "rad/s", "natural frequency w_i of the xi filters (Table 5)")
    zeta_xi: tuple = param((1.1, 1.1, 1.1), "1", "damping zeta_i of the xi filters (Table 5)")
    k_xi: tuple = param((1e-4, 1e-3, 1e-3), "", "boundary relaxation per unit xi [m/N, rad/(N.m), rad/(N.m)] "
                        "[reconstructed; paper: 1]")
    dtau_cap: tuple = param((1800.0, 40.0, 40.0), "", "cap of |dtau_i| at the xi filter input [N, N.m, N.m] "
                            "[reconstructed]")
    literal_filter: bool = param(False, "", "xi filter xi_2' = -zeta w xi_2 - w(xi_1 - u) (the printed form) "
                                 "instead of the unit-DC-gain 2 zeta w form")
    zero_preserving: bool = param(True, "", "zero-preserving transformation (z_1 = 0 <=> e = 0) instead of (10)")
    k_kappa: tuple = param((7.0, 5.0, 5.0), "1/s", "K_kappa diagonal of the ADS (Table 5)")
    lambda_s1: float = param(10.0, "1/s", "adaptation gain lambda_s,1 of gamma_s (Table 5)")
    lambda_s2: float = param(2.0, "1/s", "decay rate lambda_s,2 of delta_s (Table 5)")
    kappa_a: float = param(0.01, "", "inner radius kappa_a of the ADS switching band (Table 5)")
    kappa_b: float = param(0.1, "", "outer radius kappa_b of the ADS switching band (Table 5)")
    gamma_s0: float = param(0.0, "", "gamma_s(0) [reconstructed]")
    delta_s0: float = param(1.0, "", "delta_s(0) > 0 [reconstructed]")
    gamma_s_max: float = param(100.0, "", "projection bound of gamma_s [reconstructed]; RK4 needs "
                               "dt (max K_kappa + gamma_s_max^2/delta_s_min) < 2.785 (docs/seeds/helideck.md §6)")
    delta_s_min: float = param(4.0, "", "floor of delta_s inside eta_s (19) [reconstructed, docs/seeds/helideck.md §6]")
    funnel_guard: bool = param(True, "", "relax the funnel when e comes within guard_lo/guard_hi of a bound")
    guard_lo: float = param(0.005, "1", "guard threshold: lowest admitted (e - rho_l)/(rho_u - rho_l)")
    guard_hi: float = param(0.995, "1", "guard threshold: highest admitted (e - rho_l)/(rho_u - rho_l)")
    guard_target: float = param(0.02, "1", "after a guard action e sits this fraction of the width from the bound")
    admissibility_relax: bool = param(True, "", "relax the violated side at the first sample so that e(0) is "
                                      "admissible (docs/seeds/helideck.md §12)")
    admissibility_margin: float = param(0.1, "1", "e(0) = (1 - margin) rho(0) on a relaxed side")
    ads_integrator: int = param(1, "1", "integration of the ADS state kappa: 0 = RK4 with the other states (as "
                                "the spec's reference; unstable at the onset of saturation), 1 = exponential, implicit in ||kappa|| "
                                "(stable for any stiffness)")

    def __post_init__(self):
        super().__post_init__()
        for name in ("k3", "omega_xi", "zeta_xi", "k_xi", "dtau_cap", "k_kappa"):
            _vec3(name, getattr(self, name), nonneg=True)
        _vec3("omega_xi", self.omega_xi, positive=True)
        for name in ("lambda_s1", "lambda_s2", "gamma_s0", "delta_s_min"):
            _pos(name, getattr(self, name), allow_zero=True)
        for name in ("delta_s0", "gamma_s_max"):
            _pos(name, getattr(self, name))
        if not (0.0 <= self.kappa_a < self.kappa_b):
            raise ParameterError(f"kappa_a, kappa_b: expected 0 <= kappa_a < kappa_b, got {self.kappa_a}, {self.kappa_b}")
        if self.gamma_s0 > self.gamma_s_max:
            raise ParameterError(f"gamma_s0: expected <= gamma_s_max = {self.gamma_s_max}, got {self.gamma_s0!r}")
        if not (0.0 < self.guard_lo < self.guard_target < 0.5 < self.guard_hi < 1.0
                and self.guard_target > 1.0 - self.guard_hi):
            raise ParameterError(f"guard_lo, guard_target, guard_hi: expected 0 < guard_lo < guard_target < 0.5 < "
                                 f"guard_hi < 1 and guard_target > 1 - guard_hi, got {self.guard_lo}, "
                                 f"{self.guard_target}, {self.guard_hi}")
        if self.ads_integrator not in (0, 1):
            raise ParameterError(f"ads_integrator: expected 0 (RK4) or 1 (implicit exponential), got "
                                 f"{self.ads_integrator!r}")
        if not (0.0 < self.admissibility_margin < 1.0):
            raise ParameterError(f"admissibility_margin: expected a value in (0, 1), got {self.admissibility_margin!r}")
        if (self.funnel_guard or self.admissibility_relax) and not all(k > 0 for k in self.k_xi):
            raise ParameterError(f"k_xi: expected 3 values > 0 with funnel_guard or admissibility_relax on "
                                 f"(the relaxation acts through k_xi xi_1), got {self.k_xi!r}")


@dataclass(frozen=True)
class HelideckConventionalPpcParams(_PpcCommonParams):
    # The roll/pitch funnels start wide enough for e(0) = 0.5 rad (docs/seeds/helideck.md §12 "widen_rho0"): the
    # conventional PPC has no relaxation mechanism, so with the Table 5 value 0.05 rad it would be
    # singular at t = 0 - a trivial failure that says nothing about saturation.
    rho_l0: tuple = param((2.01, 0.6, 0.6), "", "rho_l,i(0) magnitude [m, rad, rad] (docs/seeds/helideck.md §12 widen_rho0)")
    rho_u0: tuple = param((2.01, 0.6, 0.6), "", "rho_u,i(0) [m, rad, rad] (docs/seeds/helideck.md §12 widen_rho0)")
