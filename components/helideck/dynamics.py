"""Rigid-body model of the 3-DOF active helideck (AHS) platform, as pure float functions.

Li, Hu, Du, "Adaptive antidisturbance stabilization of active helideck systems with prescribed
performance via saturation-triggered boundaries", J. Mar. Sci. Eng. 13 (2025) 1949, eq. (1) and
Appendix A; spec ``helideck_stb_ppc.md`` §1.

    M(q) q'' + C(q, q') q' + G = tau + f,      q = [z, phi, theta]  (NED, z positive down)

    M = [[m_p, 0, 0], [0, m22, m23], [0, m23, m33]]
    m22 = I_y cos^2 phi + I_z sin^2 phi
    m23 = (I_y - I_z) cos phi cos theta sin phi
    m33 = I_z cos^2 phi cos^2 theta + I_y cos^2 theta sin^2 phi + I_x sin^2 theta

The 2x2 rotational block is implemented exactly as printed (docs/seeds/helideck.md §1 note: it is the quadrotor
(pitch, yaw) block relabelled, not the physical roll/pitch inertia); ``rigid=True`` selects
J = [[I_x, 0], [0, I_y cos^2 phi + I_z sin^2 phi]] for sensitivity studies.

Coriolis matrix [reconstructed, docs/seeds/helideck.md §1.1]: by default the Christoffel symbols of the printed M,
C_kj = sum_i 1/2 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) q'_i, so that M' - 2C is skew-symmetric
(the property the paper's proof uses; the printed C is symmetric with C22 = m22', C33 = m33' and
does not have it). ``paper_c=True`` gives the printed entries.

Gravity [reconstructed, docs/seeds/helideck.md §1.2]: G = [gravity_sign * m_p g, 0, 0] with gravity_sign = -1 for
z down (the weight acts in +z, so it is -m_p g on the left-hand side).

Everything works on plain floats (hot path of three blocks); only the heave row/column is trivial,
so the functions return the rotational 2x2 entries. :class:`NominalModelParams` is the model the
controllers and the disturbance estimator assume (the plant has its own, perturbed, parameters).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from components.core.block import ParameterError, param

__all__ = ["NominalModelParams", "inertia", "inertia_partials", "coriolis", "solve_acc"]


@dataclass(frozen=True)
class NominalModelParams:
    """The platform model of paper eq. (1) with Table 1's constants, one definition: the plant's
    (which adds its perturbation, :class:`~components.helideck.plant.HelideckPlantParams`) and the
    nominal model of the controllers and the estimator."""

    m_p: float = param(300.0, "kg", "mass of the supporting surface m_p (paper Table 1)")
    I_x: float = param(10.59, "kg.m2", "moment of inertia about the body x axis I_x (Table 1)")
    I_y: float = param(10.59, "kg.m2", "moment of inertia about the body y axis I_y (Table 1)")
    I_z: float = param(19.85, "kg.m2", "moment of inertia about the body z axis I_z (Table 1)")
    g: float = param(9.8, "m/s2", "gravity acceleration g (Table 1)")
    gravity_sign: float = param(-1.0, "1", "sign of G_1 = gravity_sign * m_p * g on the left-hand side "
                                "(-1: z positive down, docs/seeds/helideck.md §1.2 [reconstructed])")
    rigid_body_inertia: bool = param(False, "", "false: the paper's printed inertia block (default); "
                                     "true: J = [[I_x,0],[0,I_y cos^2 phi + I_z sin^2 phi]] (docs/seeds/helideck.md §1)")
    paper_coriolis: bool = param(False, "", "false: Christoffel C of the printed M (default, M'-2C skew); "
                                 "true: the paper's printed C entries (docs/seeds/helideck.md §1.1)")

    def __post_init__(self):
        for name in ("m_p", "I_x", "I_y", "I_z"):
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise ParameterError(f"{name}: expected a finite value > 0, got {v!r}")
        if not (self.g >= 0 and math.isfinite(self.g)):
            raise ParameterError(f"g: expected a finite value >= 0, got {self.g!r}")
        if self.gravity_sign not in (-1.0, 1.0):
            raise ParameterError(f"gravity_sign: expected -1 or +1, got {self.gravity_sign!r}")


def inertia(phi: float, theta: float, Ix: float, Iy: float, Iz: float, rigid: bool = False):
    """Rotational block of M(q): returns (m22, m23, m33)."""
    sp, cp = math.sin(phi), math.cos(phi)
    if rigid:
        return Ix, 0.0, Iy * cp * cp + Iz * sp * sp
    st, ct = math.sin(theta), math.cos(theta)
    m22 = Iy * cp * cp + Iz * sp * sp
    m23 = (Iy - Iz) * cp * ct * sp
    m33 = Iz * cp * cp * ct * ct + Iy * ct * ct * sp * sp + Ix * st * st
    return m22, m23, m33


def inertia_partials(phi: float, theta: float, Ix: float, Iy: float, Iz: float, rigid: bool = False):
    """Partial derivatives of the rotational block (docs/seeds/helideck.md §1.1).

    Returns (A11, A12, A22, B11, B12, B22) with A = dM/dphi, B = dM/dtheta (entries [1,1] <-> m22,
    [1,2] <-> m23, [2,2] <-> m33).
    """
    sp, cp = math.sin(phi), math.cos(phi)
    if rigid:
        return 0.0, 0.0, (Iz - Iy) * 2.0 * sp * cp, 0.0, 0.0, 0.0
    st, ct = math.sin(theta), math.cos(theta)
    s2p = 2.0 * sp * cp
    A11 = (Iz - Iy) * s2p
    A12 = (Iy - Iz) * (cp * cp - sp * sp) * ct
    A22 = 2.0 * (Iy - Iz) * sp * cp * ct * ct
    B12 = -(Iy - Iz) * cp * sp * st
    B22 = 2.0 * (Ix - Iy * sp * sp - Iz * cp * cp) * st * ct
    return A11, A12, A22, 0.0, B12, B22


def coriolis(phi: float, theta: float, dphi: float, dtheta: float, Ix: float, Iy: float, Iz: float,
             rigid: bool = False, paper_c: bool = False):
    """Rotational block of C(q, q'): returns (c22, c23, c32, c33) (heave row/column are zero)."""
    if paper_c and not rigid:
        sp, cp = math.sin(phi), math.cos(phi)
        st, ct = math.sin(theta), math.cos(theta)
        s2p = 2.0 * sp * cp
        c22 = (Iz - Iy) * dphi * s2p
        c23 = (Iz - Iy) * (dtheta * ct * s2p / 2.0 + dphi * cp * sp * st)
        c33 = (2.0 * (Ix - Iy * sp * sp - Iz * cp * cp) * dtheta * st * ct
               + 2.0 * (Iy - Iz) * dphi * cp * ct * sp * ct)
        return c22, c23, c23, c33
    A11, A12, A22, B11, B12, B22 = inertia_partials(phi, theta, Ix, Iy, Iz, rigid)
    # Christoffel symbols of the first kind contracted with q' (coordinates 1 = phi, 2 = theta).
    c22 = 0.5 * (A11 * dphi + B11 * dtheta)
    c23 = 0.5 * B11 * dphi + 0.5 * (2.0 * B12 - A22) * dtheta
    c32 = 0.5 * (2.0 * A12 - B11) * dphi + 0.5 * A22 * dtheta
    c33 = 0.5 * (A22 * dphi + B22 * dtheta)
    return c22, c23, c32, c33


def solve_acc(m22: float, m23: float, m33: float, r2: float, r3: float):
    """Solve [[m22, m23], [m23, m33]] [a2, a3] = [r2, r3] (Cramer's rule; M is positive definite)."""
    det = m22 * m33 - m23 * m23
    return (m33 * r2 - m23 * r3) / det, (m22 * r3 - m23 * r2) / det
