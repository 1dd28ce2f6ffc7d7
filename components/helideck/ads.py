"""Exponential integration of the helideck PPC's auxiliary dynamic system (ADS), paper (18)-(21).

The controller's ``ads_integrator = 1`` (the default; see :mod:`components.helideck.controller`):
every term of (18)-(19) except dtau is a radial damping, so

    kappa' = -A(||kappa||) kappa + dtau,
    A_i = K_kappa,i + h(r) (|z_2^T dtau| + dtau^T dtau / 2) / r^2 + g_s^2 / (g_s r + delta_s) > 0

(r = ||kappa||; z_2, dtau, g_s, delta_s held over the step). A step of length tau solves
kappa(t + tau) = e^{-A tau} kappa(t) + (1 - e^{-A tau}) A^-1 dtau with A taken at the *end*
radius, a scalar equation in r solved by bracketing and bisection (the root next to the current
radius, so the solution stays on its branch). Exact for constant A and stable for any A tau: at
the onset of a large saturation A reaches ~1e9 1/s near kappa_b, where RK4 at 1 ms turns kappa
into sign-flipping spikes of size ~dtau/2 (the "max ||kappa|| ~ 71" of the spec's reference is
that artefact; the exact solution stays in (kappa_a, kappa_b)). Plain floats, as the controller.
"""
from __future__ import annotations

import math

__all__ = ["kappa_exponential"]


def _norm(v):
    return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


def _kappa_at_radius(k0, dtau, ztd, gs, ds, ka, kb, kk):
    """kappa_at(r, tau): the exponential solution after tau [s] with A evaluated at radius r."""

    def kappa_at(r, tau):
        if r <= ka:
            extra = 0.0
        elif r < kb:
            sx = (r - ka) / (kb - ka)
            extra = sx * sx * (3.0 - 2.0 * sx) * ztd / (r * r)
        else:
            extra = ztd / (r * r)
        c = extra + gs * gs / (gs * r + ds)
        out = [0.0, 0.0, 0.0]
        for i in range(3):
            a = (kk[i] + c) * tau
            ea = math.exp(-a)
            out[i] = ea * k0[i] + ((1.0 - ea) / (kk[i] + c) if a > 1e-12 else tau) * dtau[i]
        return out

    return kappa_at


def _solve(kappa_at, r0, ndt, ka, tau):
    """kappa(t + tau) at the end radius r = ||kappa_at(r, tau)|| next to r0 (bracket, then bisect)."""
    if ndt == 0.0 and r0 <= ka:
        return kappa_at(r0, tau)   # pure decay, A varies slowly with r here
    g0 = _norm(kappa_at(r0, tau)) - r0
    if g0 == 0.0:
        return kappa_at(r0, tau)
    if g0 > 0.0:   # the root lies above r0 (at most r0 + tau ||dtau||): the first one above
        lo, top = r0, r0 + tau * ndt * (1.0 + 1e-12) + 1e-300
        hi = top
        for j in range(-12, 1):
            cand = r0 + (top - r0) * 10.0 ** j
            if _norm(kappa_at(cand, tau)) - cand <= 0.0:
                hi = cand
                break
            lo = cand
    else:          # the root lies in [0, r0): the largest one below
        hi, lo = r0, 0.0
        for j in range(-12, 1):
            cand = r0 * (1.0 - 10.0 ** j)
            if _norm(kappa_at(cand, tau)) - cand >= 0.0:
                lo = cand
                break
            hi = cand
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if _norm(kappa_at(mid, tau)) - mid > 0.0:
            lo = mid
        else:
            hi = mid
    return kappa_at(0.5 * (lo + hi), tau)


def kappa_exponential(k0, dtau, ztd, gs, ds, ka, kb, kk, h):
    """(kappa(t + h/2), kappa(t + h)) from kappa(t) = ``k0`` (lists of 3, [N, N m]).

    ``dtau`` the held saturation excess, ``ztd`` = |z_2^T dtau| + dtau^T dtau / 2, ``gs`` the
    adaptive bound gamma_s, ``ds`` the floored delta_s, ``ka``/``kb`` the switching band, ``kk``
    the K_kappa diagonal, ``h`` the step [s].
    """
    kappa_at = _kappa_at_radius(k0, dtau, ztd, gs, ds, ka, kb, kk)
    r0 = _norm(k0)
    ndt = _norm(dtau)
    return _solve(kappa_at, r0, ndt, ka, 0.5 * h), _solve(kappa_at, r0, ndt, ka, h)
