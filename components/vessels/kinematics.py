"""Fossen's kinematics and rigid-body helpers shared by the vessel blocks (NED, z down, SNAME).

eta = [x, y, z, phi, theta, psi] (NED position, zyx Euler angles), nu = [u, v, w, p, q, r] (body
velocities). Fossen (2021), *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2nd ed.:

* R(Theta) = Rz(psi) Ry(theta) Rx(phi)                                   (eq. 2.18)
* T(Theta) maps body rates to Euler-angle rates, singular at theta = +-90 deg   (eq. 2.41)
* eta' = J(eta) nu = blockdiag(R, T) nu                                    (eq. 2.53)
* S(a) b = a x b, the skew-symmetric matrix                                (eq. 2.10)
* H(r) moves a 6-DOF matrix from one point to another: M_CO = H(r)^T M_CG H(r)  (eq. 3.42)
* C_A(nu) of a mass matrix M with the Kirchhoff form (eq. 6.43), as ``coriolis_from_mass``.

Everything here is a pure function of numpy arrays; nothing mutates its arguments.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["ssa", "rzyx", "tzyx", "j_eta", "smtrx", "hmtrx", "coriolis_from_mass", "current_in_body"]


def ssa(angle: float) -> float:
    """The smallest signed angle equal to ``angle`` modulo 2 pi, in [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def rzyx(phi: float, theta: float, psi: float) -> np.ndarray:
    """Body-to-NED rotation R = Rz(psi) Ry(theta) Rx(phi) (3x3)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array([[cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
                     [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
                     [-st, ct * sf, ct * cf]])


def tzyx(phi: float, theta: float) -> np.ndarray:
    """Euler-angle rate matrix T(Theta): Theta' = T omega (3x3); singular at cos(theta) = 0."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    return np.array([[1.0, sf * st / ct, cf * st / ct],
                     [0.0, cf, -sf],
                     [0.0, sf / ct, cf / ct]])


def j_eta(eta: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """eta' = J(eta) nu for the 6-DOF vectors (eq. 2.53)."""
    out = np.empty(6)
    out[0:3] = rzyx(eta[3], eta[4], eta[5]) @ nu[0:3]
    out[3:6] = tzyx(eta[3], eta[4]) @ nu[3:6]
    return out


def smtrx(a) -> np.ndarray:
    """S(a) with S(a) b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def hmtrx(r) -> np.ndarray:
    """H(r) = [[I, S(r)^T], [0, I]] (6x6); H(r)^-1 = H(-r)."""
    h = np.eye(6)
    h[0:3, 3:6] = smtrx(r).T
    return h


def coriolis_from_mass(m: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """C(nu) of the (symmetrised) mass matrix ``m`` in Kirchhoff form; 6x6 for 6 DOF, 3x3 for
    surge, sway and yaw. Skew-symmetric, so nu^T C(nu) nu = 0 (eq. 6.43 and 6.44)."""
    m = 0.5 * (m + m.T)
    if len(nu) == 6:
        a = m[0:3, 0:3] @ nu[0:3] + m[0:3, 3:6] @ nu[3:6]
        b = m[3:6, 0:3] @ nu[0:3] + m[3:6, 3:6] @ nu[3:6]
        c = np.zeros((6, 6))
        c[0:3, 3:6] = -smtrx(a)
        c[3:6, 0:3] = -smtrx(a)
        c[3:6, 3:6] = -smtrx(b)
        return c
    c = np.zeros((3, 3))
    c[0, 2] = -m[1, 1] * nu[1] - m[1, 2] * nu[2]
    c[1, 2] = m[0, 0] * nu[0]
    c[2, 0] = -c[0, 2]
    c[2, 1] = -c[1, 2]
    return c


def current_in_body(v_c: float, beta_c: float, psi: float) -> tuple[float, float]:
    """Body components (u_c, v_c) of an irrotational NED current of speed ``v_c`` [m/s] flowing
    towards the direction ``beta_c`` [rad] (Fossen 2021, eq. 8.5 with the current's direction)."""
    return v_c * math.cos(beta_c - psi), v_c * math.sin(beta_c - psi)
