"""Irregular waves on a vessel in DP: JONSWAP/PM sea, first-order motion through RAOs, mean drift.

Sea (:mod:`components.environment.spectra`): a JONSWAP spectrum S(w) (gamma = 1: Pierson-Moskowitz)
of significant height H_s and peak frequency w_p, long-crested (``n_dir = 1``) or spread as
cos^{2s} over ``n_dir`` directions (:func:`components.helideck.waves.spreading`). ``n_freq``
frequencies on [w_min_factor w_p, w_max_factor w_p], one drawn uniformly inside each bin, then the
phases eps ~ U[0, 2 pi), all from ``PCG64(seed)`` at reset: the same seed gives a bit-identical
sea at any step size. Amplitudes a_jk = sqrt(2 S(w_j) D(psi_k) dw dpsi) (a_j = sqrt(2 S dw) when
long-crested), so the elevation at the origin

    zeta(t) = sum_jk a_jk cos(w_j t + eps_jk)

has variance sum a^2/2 = m0 of the discretised band, and H_s = 4 sqrt(m0).

``beta_wave`` is the direction the waves travel *towards* (NED, from north; MSS's convention);
each component meets the ship at the relative direction beta_rel = beta_jk - psi (0 = following
sea, pi/2 = waves travelling to starboard, pi = head sea), read from the heading input ``psi``.

First-order wave-frequency motion (Fossen 2021, wave-induced motion through motion RAOs, as MSS ``waveMotionRAO``), zero speed (the
encounter frequency is the wave frequency), at the motion reference point, no spatial phase (the
ship stays near the origin):

    xi_d(t) = Re sum_jk H_d(w_j, beta_rel) a_jk exp(i (w_j t + eps_jk)),   d = 1..6

with H_d the MSS supply-vessel RAOs (:mod:`components.environment.rao`). The horizontal part in
NED, to be added to a low-frequency position, is eta_wf = [R(psi) [xi_1, xi_2], xi_6].

Second-order mean drift (Faltinsen 1990, Sea Loads on Ships and Offshore Structures; the MSS ``driftfrc`` QTFs D_d per squared amplitude):

    tau_drift_d = sum_jk a_jk^2 D_d(w_j, beta_rel),   d = surge, sway, yaw   (body axes)

i.e. 2 int S(w) D_d(w) dw: the mean of the second-order difference-frequency load. The
slowly varying part (Newman's approximation) is not modelled.

| port | dir | size | unit | meaning |
|---|---|---|---|---|
| psi | in | 1 | rad | vessel heading (NED) |
| zeta | out | 1 | m | wave elevation at the origin (+up) |
| xi | out | 6 | m, m, m, rad, rad, rad | first-order motion [surge, sway, heave, roll, pitch, yaw], body axes |
| eta_wf | out | 3 | m, m, rad | first-order motion in NED [north, east, yaw] |
| tau_drift | out | 3 | N, N, N.m | mean wave drift load [X, Y, N], body axes |

zeta depends on time only; the others on psi. No state (a function of time and heading).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import Block, ParameterError, Port, check_count, check_finite_number, param
from components.environment.rao import at_frequencies, heading_interp, supply_tables
from components.environment.spectra import jonswap
from components.helideck.waves import spreading

_MOTION = ("m", "m", "m", "rad", "rad", "rad")


def sea_components(hs: float, wp: float, gamma: float, beta: float, s: float, n_freq: int, n_dir: int,
                   seed: int, w_min_factor: float, w_max_factor: float):
    """The discretised sea: (w, direction, amplitude, phase), each (n_freq * n_dir,), zero amplitudes dropped.

    The RNG draws the in-bin frequencies first, then the phases (n_freq x n_dir, row-major).
    """
    rng = np.random.Generator(np.random.PCG64(seed))
    w_lo, w_hi = w_min_factor * wp, w_max_factor * wp
    dw = (w_hi - w_lo) / n_freq
    w = w_lo + (np.arange(n_freq) + rng.uniform(size=n_freq)) * dw
    eps = rng.uniform(0.0, 2.0 * math.pi, size=(n_freq, n_dir))
    if n_dir == 1:
        psi = np.array([beta])
        dens = np.ones(1)
    else:
        dpsi = math.pi / n_dir
        psi = beta + (np.arange(n_dir) - 0.5 * (n_dir - 1)) * dpsi
        dens = spreading(psi, beta, s) * dpsi
    a = np.sqrt(2.0 * jonswap(w, hs, wp, gamma)[:, None] * dens[None, :] * dw)
    W, B = np.meshgrid(w, psi, indexing="ij")
    keep = (a > 0).ravel()
    return W.ravel()[keep], B.ravel()[keep], a.ravel()[keep], eps.ravel()[keep]


@dataclass(frozen=True)
class WavesParams:
    hs: float = param(2.5, "m", "significant wave height H_s >= 0")
    omega_p: float = param(0.6, "rad/s", "spectral peak frequency w_p (T_p = 2 pi / w_p)")
    gamma: float = param(3.3, "1", "JONSWAP peak enhancement gamma in [1, 10] (1: Pierson-Moskowitz)")
    beta_wave: float = param(math.pi, "rad", "mean direction the waves travel towards (NED, from north)")
    spreading: float = param(2.0, "1", "spreading exponent s of cos^{2s} (used when n_dir > 1), s >= 1")
    n_freq: int = param(100, "1", "number of frequency bins on [w_min_factor w_p, w_max_factor w_p]")
    n_dir: int = param(1, "1", "number of directions (1: long-crested; else spaced pi/n_dir about beta_wave)")
    w_min_factor: float = param(0.5, "1", "lowest frequency of the discretisation / w_p")
    w_max_factor: float = param(4.0, "1", "highest frequency of the discretisation / w_p")
    seed: int = param(1, "1", "seed of the PCG64 generator (in-bin frequencies, then phases)")
    drift: bool = param(True, "", "output the mean drift load (false: tau_drift = 0)")

    def __post_init__(self):
        for name in ("hs", "omega_p", "gamma", "beta_wave", "spreading", "w_min_factor", "w_max_factor"):
            check_finite_number(name, getattr(self, name))
        if self.hs < 0:
            raise ParameterError(f"hs: expected a wave height >= 0 m, got {self.hs!r}")
        if not self.omega_p > 0:
            raise ParameterError(f"omega_p: expected a peak frequency > 0 rad/s, got {self.omega_p!r}")
        if not 1.0 <= self.gamma <= 10.0:
            raise ParameterError(f"gamma: expected a peak enhancement in [1, 10], got {self.gamma!r}")
        if self.spreading < 1.0:
            raise ParameterError(f"spreading: expected s >= 1, got {self.spreading!r}")
        if not 0 < self.w_min_factor < self.w_max_factor:
            raise ParameterError(f"w_min_factor, w_max_factor: expected 0 < w_min_factor < w_max_factor, got "
                                 f"{self.w_min_factor!r}, {self.w_max_factor!r}")
        check_count("n_freq", self.n_freq)
        check_count("n_dir", self.n_dir)
        check_count("seed", self.seed, 0)


class Waves(Block):
    """Wave elevation, first-order RAO motion and mean drift of the MSS supply vessel (no state)."""

    DESCRIPTION = ("Irregular waves (JONSWAP/PM, seeded): elevation, first-order motion through the MSS "
                   "supply-vessel RAOs, second-order mean drift [X, Y, N]")
    Params = WavesParams
    DATA_FILES = ("helideck/data",)   # the MSS supply vessel's RAOs and drift (supply.mat), its licence
    INPUTS = (Port("psi", "input", "rad", "vessel heading (NED)", 0.0),)
    OUTPUTS = (
        Port("zeta", "output", "m", "wave elevation at the origin (+up)", 0.0, 1, ()),
        Port("xi", "output", _MOTION, "first-order wave motion [surge, sway, heave (+down), roll, pitch, yaw], "
             "body axes", 0.0, 6, ("psi",)),
        Port("eta_wf", "output", ("m", "m", "rad"), "first-order wave motion in NED [north, east, yaw]",
             0.0, 3, ("psi",)),
        Port("tau_drift", "output", ("N", "N", "N.m"), "second-order mean wave drift load [X, Y, N], body axes",
             0.0, 3, ("psi",)),
    )
    STATE = ()

    def reset(self):
        p = self.p
        w, beta, a, eps = sea_components(p.hs, p.omega_p, p.gamma, p.beta_wave, p.spreading, p.n_freq, p.n_dir,
                                         p.seed, p.w_min_factor, p.w_max_factor)
        self.components = (w, beta, a, eps)
        wt, head, motion, wd, drift = supply_tables()
        self._d_head = float(head[1] - head[0])
        self._motion = at_frequencies(motion, wt, w) * (a * np.exp(1j * eps))[:, None]   # (6, N, 37)
        self._drift = at_frequencies(drift, wd, w) * (a * a)[:, None]                    # (3, N, 37)
        self._w, self._beta, self._c = w, beta, a * np.exp(1j * eps)
        self._psi = None
        self._key = None

    def _at_heading(self, psi: float):
        if psi != self._psi:
            beta_rel = self._beta - psi
            self._h = heading_interp(self._motion, beta_rel, self._d_head)              # (6, N)
            self._f = heading_interp(self._drift, beta_rel, self._d_head).sum(axis=1)   # (3,)
            self._psi = psi
        return self._h, self._f

    def outputs(self, t, u):
        psi = float(u[0])
        if (t, psi) != self._key:
            h, f = self._at_heading(psi)
            e = np.exp(1j * self._w * t)
            xi = (h @ e).real
            zeta = float((self._c @ e).real)
            c, s = math.cos(psi), math.sin(psi)
            eta = [c * xi[0] - s * xi[1], s * xi[0] + c * xi[1], xi[5]]
            drift = f if self.p.drift else np.zeros(3)
            self._y = np.concatenate([[zeta], xi, eta, drift])
            self._key = (t, psi)
        return self._y.copy()

    def advance(self, t, dt, u):
        pass
