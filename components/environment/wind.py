"""Wind on a surface vessel: NORSOK mean and gust spectrum, Blendermann (1994) load coefficients.

Wind speed at the height ``z`` of the lateral area's centroid (NORSOK N-003,
:mod:`components.environment.spectra`):

    V_w(t) = U(z) + sum_k a_k cos(2 pi f_k t + eps_k),   a_k = sqrt(2 S(f_k) df_k)

over ``n_freq`` geometric bins of [f_min, f_max] (one frequency drawn inside each, then the
phases, from ``PCG64(seed)`` at reset): a function of time only, the same at any step size.
``gust = false`` leaves the mean U(z) alone.

Relative wind (Fossen 2021, wind forces and moments): the wind comes *from* beta_w (NED, clockwise from north),
so its body-frame velocity is u_w = -V_w cos(beta_w - psi), v_w = -V_w sin(beta_w - psi) and

    u_rw = u - u_w,  v_rw = v - v_w,  V_rw = sqrt(u_rw^2 + v_rw^2),  gamma_rw = -atan2(v_rw, u_rw)

(gamma_rw = 0: wind on the bow; > 0: wind from port). Loads (Blendermann 1994, "Parameter
identification of wind loads on ships", J. Wind Eng. Ind. Aerodyn. 51, 339-351; also in Fossen 2021
and MSS ``blendermann94``), with q = rho_a V_rw^2 / 2 and, for |gamma| in [0, pi], odd in gamma:

    CD_lAF = CD_lAF(0) if |gamma| <= pi/2 else CD_lAF(pi),   CD_l = CD_lAF A_Fw / A_Lw
    den = 1 - (delta/2) (1 - CD_l / CD_t) sin^2(2 gamma)
    C_X = -CD_lAF cos(gamma) / den,   C_Y = CD_t sin(gamma) / den
    C_N = (s_L / L_oa - 0.18 (|gamma| - pi/2)) C_Y
    tau_wind = q [C_X A_Fw, C_Y A_Lw, C_N A_Lw L_oa]

The default coefficients are Blendermann's "offshore supply vessel" row (CD_t 0.90, CD_lAF(0)
0.55, CD_lAF(pi) 0.80, delta 0.55; the roll factor kappa is not used in 3 DOF); the default
areas are illustrative values for a 76 m supply vessel, to be set for a given ship.

| port | dir | size | unit | meaning |
|---|---|---|---|---|
| psi | in | 1 | rad | vessel heading |
| nu | in | 3 | m/s, m/s, rad/s | vessel body velocity [u, v, r] (r unused) |
| tau_wind | out | 3 | N, N, N.m | wind load [X, Y, N] in body axes |
| V_w | out | 1 | m/s | wind speed at z (mean plus gust) |
| V_rw | out | 1 | m/s | relative wind speed |
| gamma_rw | out | 1 | rad | relative wind angle of attack |

V_w depends on time only; the other outputs on psi and nu. No state.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import Block, ParameterError, Port, check_count, check_finite_number, param
from components.environment.spectra import harmonics_log, norsok_mean, norsok_wind

RHO_AIR = 1.225   # kg/m3, ISA sea level


def blendermann(gamma: float, cd_t: float, cd_l_bow: float, cd_l_stern: float, delta: float,
                a_fw: float, a_lw: float, s_l: float, l_oa: float) -> tuple[float, float, float]:
    """Blendermann (1994) coefficients (C_X, C_Y, C_N) at the relative wind angle ``gamma`` [rad]."""
    g = math.atan2(math.sin(gamma), math.cos(gamma))
    ag = abs(g)
    cd_laf = cd_l_bow if ag <= 0.5 * math.pi else cd_l_stern
    cd_l = cd_laf * a_fw / a_lw
    den = 1.0 - 0.5 * delta * (1.0 - cd_l / cd_t) * math.sin(2.0 * g) ** 2
    cx = -cd_laf * math.cos(g) / den
    cy = cd_t * math.sin(g) / den
    cn = (s_l / l_oa - 0.18 * (ag - 0.5 * math.pi)) * cy
    return cx, cy, cn


@dataclass(frozen=True)
class WindParams:
    U10: float = param(10.0, "m/s", "1-hour mean wind speed U0 at 10 m above the sea")
    beta_w: float = param(0.0, "rad", "direction the wind comes from (NED, clockwise from north)")
    z: float = param(10.0, "m", "height of the lateral area's centroid above the sea (the wind's height)")
    gust: bool = param(True, "", "add the NORSOK gust spectrum (false: mean wind only)")
    n_freq: int = param(200, "1", "number of gust harmonics (geometric bins of [f_min, f_max])")
    f_min: float = param(1.0 / 3600.0, "Hz", "lowest gust frequency (default: the 1-hour averaging period)")
    f_max: float = param(0.5, "Hz", "highest gust frequency")
    seed: int = param(1, "1", "seed of the PCG64 generator (in-bin frequencies, then phases)")
    rho_a: float = param(RHO_AIR, "kg/m3", "air density")
    A_Fw: float = param(300.0, "m2", "frontal projected area above water")
    A_Lw: float = param(800.0, "m2", "lateral projected area above water")
    L_oa: float = param(76.2, "m", "length overall")
    s_L: float = param(0.0, "m", "longitudinal position of A_Lw's centroid, forward of the midship section")
    CD_t: float = param(0.90, "1", "transverse drag coefficient (Blendermann 1994: offshore supply vessel)")
    CD_lAF_bow: float = param(0.55, "1", "longitudinal coefficient CD_lAF(0), wind from ahead (supply vessel)")
    CD_lAF_stern: float = param(0.80, "1", "longitudinal coefficient CD_lAF(pi), wind from astern (supply vessel)")
    delta: float = param(0.55, "1", "cross-force parameter delta (supply vessel)")

    def __post_init__(self):
        for name in ("U10", "beta_w", "z", "f_min", "f_max", "rho_a", "A_Fw", "A_Lw", "L_oa", "s_L", "CD_t",
                     "CD_lAF_bow", "CD_lAF_stern", "delta"):
            check_finite_number(name, getattr(self, name))
        for name in ("U10", "rho_a", "A_Fw", "A_Lw", "L_oa", "CD_t"):
            if not getattr(self, name) > 0:
                raise ParameterError(f"{name}: expected a value > 0, got {getattr(self, name)!r}")
        if not self.z >= 1.0:
            raise ParameterError(f"z: expected a height >= 1 m (the NORSOK profile is logarithmic), got {self.z!r}")
        if not 0 < self.f_min < self.f_max:
            raise ParameterError(f"f_min, f_max: expected 0 < f_min < f_max, got {self.f_min!r}, {self.f_max!r}")
        check_count("n_freq", self.n_freq)
        check_count("seed", self.seed, 0)


class Wind(Block):
    """Wind speed (NORSOK mean + gusts) and its Blendermann load on the vessel (no state)."""

    DESCRIPTION = "Wind: NORSOK mean and gust spectrum (seeded), Blendermann (1994) loads [X, Y, N] on a vessel"
    Params = WindParams
    INPUTS = (
        Port("psi", "input", "rad", "vessel heading (NED)", 0.0),
        Port("nu", "input", ("m/s", "m/s", "rad/s"), "vessel body velocity [u, v, r] (r unused)", 0.0, 3),
    )
    OUTPUTS = (
        Port("tau_wind", "output", ("N", "N", "N.m"), "wind load in body axes [X, Y, N]", 0.0, 3, ("psi", "nu")),
        Port("V_w", "output", "m/s", "wind speed at height z (mean plus gust)", 0.0, 1, ()),
        Port("V_rw", "output", "m/s", "relative wind speed", 0.0, 1, ("psi", "nu")),
        Port("gamma_rw", "output", "rad", "relative wind angle of attack (0: on the bow, > 0: from port)",
             0.0, 1, ("psi", "nu")),
    )
    STATE = ()

    def reset(self):
        p = self.p
        self.mean = norsok_mean(p.U10, p.z)
        rng = np.random.Generator(np.random.PCG64(p.seed))
        f, df, eps = harmonics_log(rng, p.f_min, p.f_max, p.n_freq)
        self.amplitudes = np.sqrt(2.0 * norsok_wind(f, p.U10, p.z) * df) if p.gust else np.zeros(p.n_freq)
        self.omega = 2.0 * math.pi * f
        self.phases = eps

    def speed(self, t):
        """Wind speed V_w at time(s) ``t`` [s] (vectorised)."""
        t = np.asarray(t, dtype=float)
        return self.mean + np.cos(np.multiply.outer(t, self.omega) + self.phases) @ self.amplitudes

    def outputs(self, t, u):
        p = self.p
        vw = float(self.speed(t)) if p.gust else self.mean
        d = p.beta_w - float(u[0])
        u_rw = float(u[1]) + vw * math.cos(d)
        v_rw = float(u[2]) + vw * math.sin(d)
        v_r = math.hypot(u_rw, v_rw)
        gamma = -math.atan2(v_rw, u_rw)
        cx, cy, cn = blendermann(gamma, p.CD_t, p.CD_lAF_bow, p.CD_lAF_stern, p.delta, p.A_Fw, p.A_Lw, p.s_L, p.L_oa)
        q = 0.5 * p.rho_a * v_r * v_r
        return np.array([q * cx * p.A_Fw, q * cy * p.A_Lw, q * cn * p.A_Lw * p.L_oa, vw, v_r, gamma])

    def advance(self, t, dt, u):
        pass
