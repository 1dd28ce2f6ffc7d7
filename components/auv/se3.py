"""Tracking errors on SE(3) and their kinematics (spec auv_gnppc.md §2), in plain floats.

Group error h = g_d^-1 g = (R_e, b_e) with R_e = R_d^T R and b_e = R_d^T (b - b_d); attitude error
in exponential coordinates Theta = log(R_e)^v; configuration error e = [Theta; b_e]. Velocity
error xi_e = xi - Ad_{h^-1} xi_d = [Omega - R_e^T Omega_d ; nu - R_e^T (nu_d + Omega_d x b_e)].

    e_dot = G(e) xi_e,   G(e) = blkdiag(A(Theta), R_e)
    A(Theta) = I + 1/2 Theta^x + (1/th^2 - (1 + cos th) / (2 th sin th)) (Theta^x)^2
             (inverse right Jacobian of SO(3)); A^-1 = J_r(Theta).

The error definitions are the spec's [reconstructed] decoupled choice (paper refers to [14]).
Matrices are passed as flat row-major sequences of 9 floats and vectors as sequences of floats:
these functions sit in the controller's per-sample path, where numpy on 3-vectors is slower.
"""
from __future__ import annotations

import math

__all__ = [
    "so3_log", "so3_exp_list", "A_coeff", "Jr_coeff", "apply_A", "apply_At", "apply_Jr",
    "tracking_errors", "mat_T_mul",
]

_SMALL = 1e-4        # below this angle the series expansions are exact to double precision
_NEAR_PI = 3.0       # above this angle the axis is taken from the symmetric part of R


def mat_T_mul(A, B) -> list:
    """A^T B for 3x3 matrices given row-major (9 floats each)."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = A
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = B
    return [
        a0 * b0 + a3 * b3 + a6 * b6, a0 * b1 + a3 * b4 + a6 * b7, a0 * b2 + a3 * b5 + a6 * b8,
        a1 * b0 + a4 * b3 + a7 * b6, a1 * b1 + a4 * b4 + a7 * b7, a1 * b2 + a4 * b5 + a7 * b8,
        a2 * b0 + a5 * b3 + a8 * b6, a2 * b1 + a5 * b4 + a8 * b7, a2 * b2 + a5 * b5 + a8 * b8,
    ]


def so3_exp_list(wx: float, wy: float, wz: float) -> list:
    """exp(w^x) = I + a w^x + b (w^x)^2 (Rodrigues), row-major 9 floats; a = sin(th)/th and
    b = (1 - cos th)/th^2, by their series below th^2 = 1e-12.

    Used by the controller-side tests and by the plant's attitude step, so it is written for the
    plant's floats: each product w_i w_j is formed once and then scaled by b."""
    xx, yy, zz = wx * wx, wy * wy, wz * wz
    th2 = xx + yy + zz
    if th2 < 1e-12:
        a = 1.0 - th2 / 6.0
        b = 0.5 - th2 / 24.0
    else:
        th = math.sqrt(th2)
        a = math.sin(th) / th
        b = (1.0 - math.cos(th)) / th2
    xy, xz, yz = wx * wy, wx * wz, wy * wz
    return [
        1.0 - b * (yy + zz), -a * wz + b * xy, a * wy + b * xz,
        a * wz + b * xy, 1.0 - b * (xx + zz), -a * wx + b * yz,
        -a * wy + b * xz, a * wx + b * yz, 1.0 - b * (xx + yy),
    ]


def so3_log(R) -> tuple[float, float, float, float]:
    """Theta = log(R)^v and theta = |Theta| for a rotation matrix (row-major 9 floats).

    theta = arccos((tr R - 1)/2) in [0, pi]; series for small theta; near pi the axis comes
    from the symmetric part (R + R^T)/2 - cos(theta) I = (1 - cos theta) k k^T, signed by the
    skew part. Returns (Tx, Ty, Tz, theta).
    """
    r0, r1, r2, r3, r4, r5, r6, r7, r8 = R
    c = 0.5 * (r0 + r4 + r8 - 1.0)
    c = 1.0 if c > 1.0 else (-1.0 if c < -1.0 else c)
    th = math.acos(c)
    vx, vy, vz = 0.5 * (r7 - r5), 0.5 * (r2 - r6), 0.5 * (r3 - r1)   # sin(th) * axis
    if th < _SMALL:
        f = 1.0 + th * th / 6.0
        return f * vx, f * vy, f * vz, th
    if th < _NEAR_PI:
        f = th / math.sin(th)
        return f * vx, f * vy, f * vz, th
    one_c = 1.0 - c
    d0, d1, d2 = (r0 - c) / one_c, (r4 - c) / one_c, (r8 - c) / one_c   # k_i^2
    if d0 >= d1 and d0 >= d2:
        kx = math.sqrt(max(d0, 0.0))
        ky = 0.5 * (r1 + r3) / one_c / kx
        kz = 0.5 * (r2 + r6) / one_c / kx
    elif d1 >= d2:
        ky = math.sqrt(max(d1, 0.0))
        kx = 0.5 * (r1 + r3) / one_c / ky
        kz = 0.5 * (r5 + r7) / one_c / ky
    else:
        kz = math.sqrt(max(d2, 0.0))
        kx = 0.5 * (r2 + r6) / one_c / kz
        ky = 0.5 * (r5 + r7) / one_c / kz
    n = math.sqrt(kx * kx + ky * ky + kz * kz)
    if kx * vx + ky * vy + kz * vz < 0.0:
        n = -n
    return th * kx / n, th * ky / n, th * kz / n, th


def A_coeff(th: float) -> float:
    """c(th) = 1/th^2 - (1 + cos th)/(2 th sin th) = 1/th^2 - cot(th/2)/(2 th) of A(Theta)."""
    if th < 1e-3:
        return 1.0 / 12.0 + th * th / 720.0
    return 1.0 / (th * th) - 0.5 / (th * math.tan(0.5 * th))


def Jr_coeff(th: float) -> tuple[float, float]:
    """(a, b) of J_r(Theta) = I - a Theta^x + b (Theta^x)^2."""
    if th < 1e-3:
        t2 = th * th
        return 0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0
    t2 = th * th
    return (1.0 - math.cos(th)) / t2, (th - math.sin(th)) / (t2 * th)


def _cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


def apply_A(T, c, v) -> tuple[float, float, float]:
    """A(Theta) v = v + 1/2 Theta x v + c Theta x (Theta x v)."""
    tx, ty, tz = T
    ux, uy, uz = _cross(tx, ty, tz, v[0], v[1], v[2])
    wx, wy, wz = _cross(tx, ty, tz, ux, uy, uz)
    return v[0] + 0.5 * ux + c * wx, v[1] + 0.5 * uy + c * wy, v[2] + 0.5 * uz + c * wz


def apply_At(T, c, v) -> tuple[float, float, float]:
    """A(Theta)^T v = v - 1/2 Theta x v + c Theta x (Theta x v)."""
    tx, ty, tz = T
    ux, uy, uz = _cross(tx, ty, tz, v[0], v[1], v[2])
    wx, wy, wz = _cross(tx, ty, tz, ux, uy, uz)
    return v[0] - 0.5 * ux + c * wx, v[1] - 0.5 * uy + c * wy, v[2] - 0.5 * uz + c * wz


def apply_Jr(T, ab, v) -> tuple[float, float, float]:
    """J_r(Theta) v = v - a Theta x v + b Theta x (Theta x v) (= A(Theta)^-1 v)."""
    a, b = ab
    tx, ty, tz = T
    ux, uy, uz = _cross(tx, ty, tz, v[0], v[1], v[2])
    wx, wy, wz = _cross(tx, ty, tz, ux, uy, uz)
    return v[0] - a * ux + b * wx, v[1] - a * uy + b * wy, v[2] - a * uz + b * wz


def tracking_errors(R, b, xi, Rd, bd, xid, xiddot):
    """Configuration and velocity errors on SE(3) (docs/seeds/auv.md §2).

    Parameters
    ----------
    R, Rd : 9 floats, rotation body->NED of vehicle and reference, row-major
    b, bd : 3 floats, NED positions [m]
    xi, xid : 6 floats, body velocities [Omega; nu] of vehicle and reference [rad/s, m/s]
    xiddot : 6 floats, [Omega_d_dot; nu_d_dot] (reference body frame) [rad/s2, m/s2]

    Returns
    -------
    e : list of 6 floats [Theta; b_e] (rad, m)
    th : float, |Theta| (rad)
    Re : list of 9 floats, R_e = R_d^T R row-major
    xi_e : list of 6 floats, xi - Ad_{h^-1} xi_d
    psi_dot : list of 6 floats, d/dt Ad_{h^-1} xi_d
    """
    Re = mat_T_mul(Rd, R)
    tx, ty, tz, th = so3_log(Re)
    dx, dy, dz = b[0] - bd[0], b[1] - bd[1], b[2] - bd[2]
    d0, d1, d2, d3, d4, d5, d6, d7, d8 = Rd
    bex = d0 * dx + d3 * dy + d6 * dz
    bey = d1 * dx + d4 * dy + d7 * dz
    bez = d2 * dx + d5 * dy + d8 * dz
    e0, e1, e2, e3, e4, e5, e6, e7, e8 = Re
    Odx, Ody, Odz, ndx, ndy, ndz = xid
    # R_e^T Omega_d
    sOx = e0 * Odx + e3 * Ody + e6 * Odz
    sOy = e1 * Odx + e4 * Ody + e7 * Odz
    sOz = e2 * Odx + e5 * Ody + e8 * Odz
    # w = nu_d + Omega_d x b_e ;  R_e^T w
    cx, cy, cz = _cross(Odx, Ody, Odz, bex, bey, bez)
    wx, wy, wz = ndx + cx, ndy + cy, ndz + cz
    sWx = e0 * wx + e3 * wy + e6 * wz
    sWy = e1 * wx + e4 * wy + e7 * wz
    sWz = e2 * wx + e5 * wy + e8 * wz
    Ox, Oy, Oz, vx, vy, vz = xi
    Oex, Oey, Oez = Ox - sOx, Oy - sOy, Oz - sOz
    nex, ney, nez = vx - sWx, vy - sWy, vz - sWz
    # b_e_dot = R_e nu - w
    bdx = e0 * vx + e1 * vy + e2 * vz - wx
    bdy = e3 * vx + e4 * vy + e5 * vz - wy
    bdz = e6 * vx + e7 * vy + e8 * vz - wz
    aOx, aOy, aOz, anx, any_, anz = xiddot
    # psi_dot_Omega = -Omega_e x (R_e^T Omega_d) + R_e^T Omega_d_dot
    p0, p1, p2 = _cross(Oex, Oey, Oez, sOx, sOy, sOz)
    q0 = e0 * aOx + e3 * aOy + e6 * aOz
    q1 = e1 * aOx + e4 * aOy + e7 * aOz
    q2 = e2 * aOx + e5 * aOy + e8 * aOz
    # w_dot = nu_d_dot + Omega_d_dot x b_e + Omega_d x b_e_dot
    f0, f1, f2 = _cross(aOx, aOy, aOz, bex, bey, bez)
    g0, g1, g2 = _cross(Odx, Ody, Odz, bdx, bdy, bdz)
    wdx, wdy, wdz = anx + f0 + g0, any_ + f1 + g1, anz + f2 + g2
    h0, h1, h2 = _cross(Oex, Oey, Oez, sWx, sWy, sWz)
    psi_dot = [
        -p0 + q0, -p1 + q1, -p2 + q2,
        -h0 + e0 * wdx + e3 * wdy + e6 * wdz,
        -h1 + e1 * wdx + e4 * wdy + e7 * wdz,
        -h2 + e2 * wdx + e5 * wdy + e8 * wdz,
    ]
    return ([tx, ty, tz, bex, bey, bez], th, Re, [Oex, Oey, Oez, nex, ney, nez], psi_dot)
