"""Prescribed-performance pieces as pure functions (docs/seeds/helideck.md §§3, 4, 6, 7): the unit-test oracles.

* :func:`boundaries` - saturation-triggered boundaries rho_l, rho_u and their rates (paper 6-7),
* :func:`transform` - error transformation z_1, P, Q (paper 10-13), optionally zero-preserving,
* :func:`smoothstep` - h(s) of the auxiliary dynamic system (paper 18),
* :func:`proj` / :func:`proj_scalar` - smooth projection operator (docs/seeds/helideck.md §7 [reconstructed:
  Pomet-Praly / Lavretsky-Wise], property (theta - theta*)^T (Proj(y, theta) - y) <= 0),
* :func:`xi_filter_rhs` - the saturation-triggered second-order filter (paper 8).

The controller inlines the same formulas on plain floats for speed; the tests check both agree.
"""
from __future__ import annotations


import numpy as np

__all__ = ["boundaries", "transform", "smoothstep", "smoothstep_deriv", "proj", "proj_scalar", "xi_filter_rhs"]


def boundaries(t, rho_l0, rho_linf, mu_l, rho_u0, rho_uinf, mu_u, k_xi, omega, xi1a, xi2a, xi1b, xi2b):
    """Saturation-triggered boundaries (docs/seeds/helideck.md §3).

    rho_l = -(rho_l0 - rho_linf) e^{-mu_l t} - rho_linf - k_xi xi_1a
    rho_u =  (rho_u0 - rho_uinf) e^{-mu_u t} + rho_uinf + k_xi xi_1b
    Returns (rho_l, rho_u, rho_l', rho_u'); works on floats or arrays.
    """
    el = np.exp(-mu_l * t)
    eu = np.exp(-mu_u * t)
    rl = -(rho_l0 - rho_linf) * el - rho_linf - k_xi * xi1a
    ru = (rho_u0 - rho_uinf) * eu + rho_uinf + k_xi * xi1b
    drl = mu_l * (rho_l0 - rho_linf) * el - k_xi * omega * xi2a
    dru = -mu_u * (rho_u0 - rho_uinf) * eu + k_xi * omega * xi2b
    return rl, ru, drl, dru


def transform(e, rl, ru, drl, dru, zero_preserving=True):
    """Error transformation (docs/seeds/helideck.md §4): returns (z_1, P, Q) with z_1' = P e' - Q.

    Paper (10): z_1 = 1/2 ln((e - rho_l)/(rho_u - e)); zero-preserving [reconstructed]:
    z_1 = 1/2 ln(rho_u (e - rho_l) / (-rho_l (rho_u - e))), so that z_1 = 0 <=> e = 0.
    """
    a = e - rl
    b = ru - e
    z1 = 0.5 * np.log(a / b)
    P = (ru - rl) / (2.0 * a * b)
    Q = 0.5 * (drl / a + dru / b)
    if zero_preserving:
        z1 = z1 + 0.5 * np.log(ru / (-rl))
        Q = Q - 0.5 * (dru / ru - drl / rl)
    return z1, P, Q


def smoothstep(s, ka, kb):
    """h(s) = 3 x^2 - 2 x^3, x = (s - ka)/(kb - ka), clipped to [0, 1] outside (ka, kb)."""
    x = min(max((s - ka) / (kb - ka), 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


def smoothstep_deriv(s, ka, kb):
    x = (s - ka) / (kb - ka)
    if x <= 0.0 or x >= 1.0:
        return 0.0
    return 6.0 * x * (1.0 - x) / (kb - ka)


def proj(y, theta, theta_max, eps=0.1):
    """Smooth projection Proj(y, theta) keeping ||theta|| <= theta_max (docs/seeds/helideck.md §7); vectors."""
    y = np.asarray(y, dtype=float)
    theta = np.asarray(theta, dtype=float)
    tm2 = theta_max * theta_max
    f = ((1.0 + eps) * float(theta @ theta) - tm2) / (eps * tm2)
    grad = 2.0 * (1.0 + eps) * theta / (eps * tm2)
    yg = float(y @ grad)
    if f > 0.0 and yg > 0.0:
        return y - grad * (yg / float(grad @ grad)) * f
    return y


def proj_scalar(y, theta, theta_max, eps=0.1):
    """Scalar projection (the gradient direction is +-1): y (1 - f) when active."""
    tm2 = theta_max * theta_max
    f = ((1.0 + eps) * theta * theta - tm2) / (eps * tm2)
    if f > 0.0 and y * theta > 0.0:
        return y * (1.0 - f)
    return y


def xi_filter_rhs(xi1, xi2, u, omega, zeta, literal=False):
    """Saturation-triggered filter (docs/seeds/helideck.md §3): xi1' = w xi2, xi2' = -2 zeta w xi2 - w xi1 + w u.

    Unit DC gain from u (= iota |dtau|) to xi1. ``literal``: xi2' = -zeta w xi2 - w (xi1 - u).
    """
    d = zeta if literal else 2.0 * zeta
    return omega * xi2, -d * omega * xi2 - omega * xi1 + omega * u
