"""Prescribed performance: bounds, the predefined-time injection and the error transformations.

Spec auv_gnppc.md §3, §4.1 and §6. Every transformation produces the triple (eps, Xi, phi) with

    eps_dot = Xi (e_dot - phi),     Xi = diag(Xi_i) > 0                      (docs/seeds/auv.md §3.4, "(41)")

so that the backstepping law (46)-(64) is the same for all of them; only this block differs
between the proposed method and the comparison methods (docs/seeds/auv.md §6, §8 item 12).

* :class:`ProposedTransform` (§3.3, [reconstructed]): horizontal shear of the graph of T0 by
  the skew angle beta. With kappa = tan(beta), intermediate variable chi = T0^-1(eps) and

      z = chi + kappa eps          (relation between the auxiliary quantities)

  eps = T(z) is defined on all of R, dT/dz = r(chi) = 1/(T0^-1'(eps) + kappa) in
  [1/(T0'(0)^-1 + kappa), cot(beta)]: nonsingular for every z. ``variant="rotation"`` is the
  spec's alternative reading (graph rotated by -beta), monotone only for beta < atan(T0'(0)).
* :class:`GlobalBoundTransform` (method 1, ref [29], [reconstructed]): classical T0 with the
  global bound rho_g = coth(kappa t + iota) - 1 + rho_inf.
* :class:`ShiftedTransform` (method 2, ref [33], [reconstructed]): classical T0 with the
  shifting function phi(t) that starts near 0.

The classical T0 is a * artanh(z) (a = 1 is the spec's 1/2 ln((1+z)/(1-z)) default, a = 2 the
variant without the 1/2). It is singular for |z| >= 1: the comparison transforms raise
:class:`SingularTransformation` (a BlockError) saying which component, when and how far.

The predefined-time injection (§4.1, [reconstructed] constants):

    Phi_p(x; T) = pi/(p T) (c1 sig^(1-p)(x) + c2 sig^(1+p)(x)),
    c1 = 2^(p/2 - 1),  c2 = n^(p/2) 2^(-1 - p/2),  n = 6,

gives V_dot <= -(pi/(p T)) (V^(1-p/2) + V^(1+p/2)) for x_dot = -Phi_p(x), V = x^T x / 2.
"""
from __future__ import annotations

import math
from typing import Literal

from components.core.block import BlockError

__all__ = [
    "SingularTransformation", "ExpBound", "CothBound", "ShiftFunction", "PhiP",
    "shear_inverse", "shear_solve", "rotation_solve", "ProposedTransform", "GlobalBoundTransform",
    "ShiftedTransform",
]


class SingularTransformation(BlockError):
    """The classical transformation T0 was evaluated at |z| >= 1 (the PPC singularity)."""


# --------------------------------------------------------------------------------------------
# Performance functions
# --------------------------------------------------------------------------------------------
class ExpBound:
    """rho(t) = (rho0 - rho_inf) exp(-l t) + rho_inf (docs/seeds/auv.md §3.1)."""

    __slots__ = ("rho0", "rho_inf", "l")

    def __init__(self, rho0: float, rho_inf: float, l: float) -> None:  # noqa: E741 - l as in the paper
        self.rho0, self.rho_inf, self.l = float(rho0), float(rho_inf), float(l)

    def __call__(self, t: float) -> tuple[float, float]:
        """(rho(t), rho_dot(t))."""
        d = (self.rho0 - self.rho_inf) * math.exp(-self.l * t)
        return d + self.rho_inf, -self.l * d


class CothBound:
    """rho_g(t) = coth(kappa t + iota) - 1 + rho_inf (method 1, docs/seeds/auv.md §6; huge at t = 0)."""

    __slots__ = ("kappa", "iota", "rho_inf")

    def __init__(self, kappa: float, iota: float, rho_inf: float) -> None:
        self.kappa, self.iota, self.rho_inf = float(kappa), float(iota), float(rho_inf)

    def __call__(self, t: float) -> tuple[float, float]:
        x = self.kappa * t + self.iota
        # coth - 1 = 2 / (exp(2x) - 1), written so that it stays accurate for large x
        em = math.expm1(2.0 * x)
        cm1 = 2.0 / em
        sh = math.sinh(x)
        return cm1 + self.rho_inf, -self.kappa / (sh * sh)


class ShiftFunction:
    """phi(t) = phi0 + (1 - phi0)(1 - ((T - t)/T)^n) for t < T, 1 afterwards (method 2, §6)."""

    __slots__ = ("phi0", "T", "n")

    def __init__(self, phi0: float, T: float, n: float) -> None:
        self.phi0, self.T, self.n = float(phi0), float(T), float(n)

    def __call__(self, t: float) -> tuple[float, float]:
        """(phi(t), phi_dot(t))."""
        if t >= self.T:
            return 1.0, 0.0
        s = (self.T - t) / self.T
        return (self.phi0 + (1.0 - self.phi0) * (1.0 - s ** self.n),
                (1.0 - self.phi0) * self.n * s ** (self.n - 1.0) / self.T)


class PhiP:
    """The predefined-time injection Phi_p(x; T) per element (see module docstring)."""

    __slots__ = ("k1", "k2", "a1", "a2", "p", "T", "n")

    def __init__(self, p: float, T: float, n: int = 6) -> None:
        k = math.pi / (p * T)
        self.p, self.T, self.n = float(p), float(T), int(n)
        self.k1 = k * 2.0 ** (0.5 * p - 1.0)
        self.k2 = k * n ** (0.5 * p) * 2.0 ** (-1.0 - 0.5 * p)
        self.a1, self.a2 = 1.0 - p, 1.0 + p

    def __call__(self, x: float) -> float:
        ax = abs(x)
        if ax == 0.0:
            return 0.0
        v = self.k1 * ax ** self.a1 + self.k2 * ax ** self.a2
        return v if x > 0.0 else -v

    def vec(self, xs) -> list:
        k1, k2, a1, a2 = self.k1, self.k2, self.a1, self.a2
        out = []
        for x in xs:
            ax = abs(x)
            v = k1 * ax ** a1 + k2 * ax ** a2 if ax > 0.0 else 0.0
            out.append(v if x >= 0.0 else -v)
        return out


# --------------------------------------------------------------------------------------------
# Scalar transformation maths
# --------------------------------------------------------------------------------------------
def shear_inverse(eps: float, kappa: float, a: float = 1.0) -> float:
    """T^-1(eps) = tanh(eps/a) + kappa eps (the explicit relation z = chi + kappa eps)."""
    return math.tanh(eps / a) + kappa * eps


def shear_solve(z: float, kappa: float, a: float = 1.0) -> tuple[float, float]:
    """eps = T(z): the real root of tanh(eps/a) + kappa eps - z = 0; returns (eps, chi).

    Safeguarded Newton (docs/seeds/auv.md §3.3): start at z/(1/a + kappa), keep the bracket
    [(z - 1)/kappa, (z + 1)/kappa] and bisect if a step leaves it. f is odd and strictly
    increasing with f' in [kappa, 1/a + kappa], so the root is unique.
    """
    lo, hi = (z - 1.0) / kappa, (z + 1.0) / kappa
    eps = z / (1.0 / a + kappa)
    for _ in range(60):
        chi = math.tanh(eps / a)
        f = chi + kappa * eps - z
        if f > 0.0:
            hi = eps
        elif f < 0.0:
            lo = eps
        else:
            return eps, chi
        step = f / ((1.0 - chi * chi) / a + kappa)
        new = eps - step
        if not (lo < new < hi):
            new = 0.5 * (lo + hi)
        if abs(new - eps) <= 1e-15 * (1.0 + abs(eps)):
            eps = new
            break
        eps = new
    return eps, math.tanh(eps / a)


def rotation_solve(z: float, beta: float, a: float = 1.0) -> tuple[float, float, float]:
    """Rotation variant (docs/seeds/auv.md §3.3 alternative): eps and its slope for the graph of T0 rotated.

    Parametrised by u in (-1, 1), v = T0(u) = a artanh(u):
    z = u cos(beta) + v sin(beta), eps = -u sin(beta) + v cos(beta). Since u = tanh(v/a),
    z / cos(beta) = tanh(v/a) + v tan(beta): the same scalar equation as the shear.
    Returns (eps, u, d eps/d z).
    """
    cb, sb = math.cos(beta), math.sin(beta)
    v, u = shear_solve(z / cb, sb / cb, a)
    du = (1.0 - u * u) / a
    return -u * sb + v * cb, u, (cb - sb * du) / (cb * du + sb)


def _t0(z: float, a: float, what: str, i: int, t: float) -> tuple[float, float]:
    """Classical T0(z) = a artanh z and T0'(z) = a/(1 - z^2); singular for |z| >= 1."""
    if not (-1.0 < z < 1.0):
        raise SingularTransformation(
            f"{what}: classical PPC transformation singular, |z[{i + 1}]| = {abs(z):.6g} >= 1 "
            f"at t = {t:.6g} s (error reached the performance bound)")
    return a * math.atanh(z), a / (1.0 - z * z)


# --------------------------------------------------------------------------------------------
# The (eps, Xi, phi) blocks
# --------------------------------------------------------------------------------------------
def bounds(att, pos, t: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(rho, rho_dot) of the 6-vector e = [Theta; b_e] at time t: the attitude bound ``att`` on
    the first three components, the position bound ``pos`` on the last three (each a callable
    t -> (rho, rho_dot), as ExpBound and CothBound are)."""
    ra, rda = att(t)
    rp, rdp = pos(t)
    return (ra, ra, ra, rp, rp, rp), (rda, rda, rda, rdp, rdp, rdp)


class ProposedTransform:
    """Proposed globally nonsingular transformation (docs/seeds/auv.md §3.3-3.4): z = e/rho, eps = T(z).

    Xi_i = r(chi_i)/rho_i, phi_i = rho_dot_i z_i. ``variant`` "shear" (default) or "rotation".
    """

    name = "proposed"

    def __init__(self, att: ExpBound, pos: ExpBound, beta: float, a: float = 1.0,
                 variant: Literal["shear", "rotation"] = "shear") -> None:
        self.att, self.pos, self.beta, self.a, self.variant = att, pos, float(beta), float(a), variant
        self.kappa = math.tan(self.beta)
        if variant not in ("shear", "rotation"):
            raise ValueError(f"variant: expected 'shear' or 'rotation', got {variant!r}")

    def __call__(self, t: float, e) -> tuple[list, list, list, list, tuple]:
        """(z, eps, Xi, phi, rho) for the 6-vector e = [Theta; b_e] at time t.

        rho is the effective envelope on e (|e_i| < rho_i is |z_i| < 1), for plots and checks.
        """
        rho, rhod = bounds(self.att, self.pos, t)
        kappa, a = self.kappa, self.a
        z, eps, Xi, phi = [], [], [], []
        rot = self.variant == "rotation"
        for i in range(6):
            zi = e[i] / rho[i]
            if rot:
                ei, _, r = rotation_solve(zi, self.beta, a)
            else:
                ei, chi = shear_solve(zi, kappa, a)
                r = 1.0 / ((1.0 - chi * chi) / a + kappa)
            z.append(zi)
            eps.append(ei)
            Xi.append(r / rho[i])
            phi.append(rhod[i] * zi)
        return z, eps, Xi, phi, rho


class GlobalBoundTransform:
    """Method 1 (ref [29], docs/seeds/auv.md §6): z = e/rho_g with a huge initial bound, eps = T0(z)."""

    name = "method 1 (global bound)"

    def __init__(self, att: CothBound, pos: CothBound, a: float = 1.0) -> None:
        self.att, self.pos, self.a = att, pos, float(a)

    def __call__(self, t: float, e):
        rho, rhod = bounds(self.att, self.pos, t)
        z, eps, Xi, phi = [], [], [], []
        for i in range(6):
            zi = e[i] / rho[i]
            ei, d = _t0(zi, self.a, self.name, i, t)
            z.append(zi)
            eps.append(ei)
            Xi.append(d / rho[i])
            phi.append(rhod[i] * zi)
        return z, eps, Xi, phi, rho


class ShiftedTransform:
    """Method 2 (ref [33], docs/seeds/auv.md §6): z = phi(t) e / rho, eps = T0(z), phi(0) = phi0 small."""

    name = "method 2 (shifting function)"

    def __init__(self, att: ExpBound, pos: ExpBound, shift: ShiftFunction, a: float = 1.0) -> None:
        self.att, self.pos, self.shift, self.a = att, pos, shift, float(a)

    def __call__(self, t: float, e):
        rho, rhod = bounds(self.att, self.pos, t)
        ph, phd = self.shift(t)
        z, eps, Xi, phi = [], [], [], []
        for i in range(6):
            zi = ph * e[i] / rho[i]
            ei, d = _t0(zi, self.a, self.name, i, t)
            z.append(zi)
            eps.append(ei)
            Xi.append(d * ph / rho[i])
            phi.append((rhod[i] * zi - phd * e[i]) / ph)
        # the constraint |phi e| < rho is |e| < rho/phi: report that effective bound
        return z, eps, Xi, phi, tuple(r / ph for r in rho)
