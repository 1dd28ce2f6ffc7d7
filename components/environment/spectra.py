"""Spectra and stochastic processes shared by the environment blocks (FMI-free, vectorised).

* JONSWAP wave spectrum (Hasselmann et al. 1973, in the form of DNV-RP-C205) on the modified
  Pierson-Moskowitz (ITTC) form of :func:`components.helideck.waves.ittc_spectrum`:

      S_J(w) = c(gamma) S_PM(w) gamma^exp(-(w - w_p)^2 / (2 sigma^2 w_p^2)),
      sigma = 0.07 (w <= w_p), 0.09 (w > w_p),

  with c(gamma) chosen so that m0 = int S_J dw = H_s^2 / 16 exactly (by quadrature; gamma = 1 is
  the PM spectrum, whose m0 is H_s^2/16 in closed form, so c(1) = 1 without quadrature). DNV's
  closed form A_gamma = 1 - 0.287 ln(gamma) approximates the same factor.
* NORSOK N-003 wind (Froya) gust spectrum of the 1-hour mean U0 at 10 m:

      S(f) = 320 (U0/10)^2 (z/10)^0.45 / (1 + f~^n)^(5/(3n)),  f~ = 172 f (z/10)^(2/3) (U0/10)^-0.75,
      n = 0.468,   [S] = (m/s)^2/Hz, f in Hz;

  mean profile U(z) = U0 (1 + C ln(z/10)), C = 5.73e-2 sqrt(1 + 0.148 U0).
* A first-order Gauss-Markov process x' = -mu x + w, stationary variance sigma^2, advanced by its
  exact discretisation x+ = a x + sigma sqrt(1 - a^2) N(0, 1), a = exp(-mu dt): its variance is
  sigma^2 at every step size (the oracle of the tests).
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from components.helideck.waves import ittc_spectrum

__all__ = ["jonswap", "jonswap_factor", "norsok_wind", "norsok_mean", "harmonics_log", "gauss_markov_step"]


def _peak_shape(w, wp: float, gamma: float):
    w = np.asarray(w, dtype=float)
    sigma = np.where(w <= wp, 0.07, 0.09)
    return gamma ** np.exp(-((w - wp) ** 2) / (2.0 * sigma * sigma * wp * wp))


@lru_cache(maxsize=64)
def jonswap_factor(gamma: float) -> float:
    """c(gamma) making int_0^inf S_J dw = H_s^2/16 (1.0 for gamma = 1, the PM spectrum).

    Composite Simpson on [0.2, 20] w_p (below, S_PM < 1e-130 of its peak) plus the tail beyond
    20 w_p in closed form, where the peak factor is 1 to double precision and int_W^inf S_PM dw =
    (H_s^2/16)(1 - exp(-1.25 (w_p/W)^4)). Not scipy.integrate: loaded inside an FMU, its QUADPACK
    extension crashes a plain C host at exit (docs/fmi-notes.md).
    """
    if gamma == 1.0:
        return 1.0
    # shape only: H_s = 4 (m0 of S_PM = 1) and w_p = 1; the integral scales as H_s^2 and not with w_p
    w = np.linspace(0.2, 20.0, 200_001)
    f = ittc_spectrum(w, 4.0, 1.0) * _peak_shape(w, 1.0, gamma)
    h = w[1] - w[0]
    simpson = h / 3.0 * (f[0] + f[-1] + 4.0 * f[1:-1:2].sum() + 2.0 * f[2:-1:2].sum())
    return 1.0 / (float(simpson) + (1.0 - math.exp(-1.25 / 20.0 ** 4)))


def jonswap(w, hs: float, wp: float, gamma: float = 3.3):
    """JONSWAP spectrum S(w) [m^2 s] at angular frequencies ``w`` [rad/s]; peak ``wp`` [rad/s]."""
    s = ittc_spectrum(w, hs, wp)
    if gamma == 1.0:
        return s
    return jonswap_factor(float(gamma)) * s * _peak_shape(w, wp, gamma)


def norsok_mean(u0: float, z: float) -> float:
    """NORSOK 1-hour mean wind speed at height ``z`` [m] from U0 at 10 m [m/s]."""
    return u0 * (1.0 + 5.73e-2 * math.sqrt(1.0 + 0.148 * u0) * math.log(z / 10.0))


def norsok_wind(f, u0: float, z: float):
    """NORSOK (Froya) gust spectrum S(f) [(m/s)^2/Hz] at frequencies ``f`` [Hz]."""
    f = np.asarray(f, dtype=float)
    n = 0.468
    ft = 172.0 * f * (z / 10.0) ** (2.0 / 3.0) * (u0 / 10.0) ** -0.75
    return 320.0 * (u0 / 10.0) ** 2 * (z / 10.0) ** 0.45 / (1.0 + ft ** n) ** (5.0 / (3.0 * n))


def harmonics_log(rng: np.random.Generator, f_min: float, f_max: float, n: int):
    """``n`` frequencies, one drawn uniformly inside each of ``n`` geometric bins of [f_min, f_max],
    with the bin widths and ``n`` phases U[0, 2 pi) (drawn in that order)."""
    edges = np.geomspace(f_min, f_max, n + 1)
    width = np.diff(edges)
    f = edges[:-1] + rng.uniform(size=n) * width
    eps = rng.uniform(0.0, 2.0 * math.pi, size=n)
    return f, width, eps


def gauss_markov_step(x: float, mu: float, sigma: float, dt: float, rng: np.random.Generator) -> float:
    """Exact step of x' = -mu x + w with stationary standard deviation ``sigma`` (one normal draw)."""
    a = math.exp(-mu * dt)
    return a * x + sigma * math.sqrt(max(0.0, 1.0 - a * a)) * float(rng.standard_normal())
