"""ODIN AUV rigid-body model on SE(3): M, C(xi), D(xi), G(g) (spec auv_gnppc.md §1).

Frames: inertial NED (z down, e3 = [0, 0, 1]) and body-fixed; R maps body to NED, b is the NED
position of the body origin (= centre of gravity, the paper's assumption). Velocities are body
velocities xi = [Omega; nu] (angular first, as in the paper's SE(3) form; docs/seeds/auv.md §1.1), wrenches
tau = [torque; force] in the same order.

    M xi_dot + C(xi) xi + D(xi) xi + G(g) = tau_a + tau_d                      (docs/seeds/auv.md §1.2)

    M     = blkdiag(J, MM),  J = J_b + J_f,  MM = m I + M_f        (all diagonal here)
    -C xi = [ J Omega x Omega + MM nu x nu ;  MM nu x Omega ]      (C skew-symmetric)
    D xi  = [ (D_O1 + D_O2 |Omega|) Omega ; (D_n1 + D_n2 |nu|) nu ]   (element-wise)
    G(g)  = -[ r_B x (-B R^T e3) ; (W - B) R^T e3 ]

``F(g, xi) := -C xi - D xi - G`` so that ``M xi_dot = F + tau``. The controller and the observer
use the nominal model ``factor x`` every parameter (docs/seeds/auv.md §1.3: factor 1.2) and the lumped
uncertainty ``Delta = M0 M^-1 (F + tau_a + tau_d) - F0 - tau_a`` (:func:`lumped_uncertainty`).

Parameter provenance (docs/seeds/auv.md §1.3): m, J_b, M_f, W, B are recalled ODIN values (memory-unverified);
J_f = 0, r_B = 0 and the damping coefficients are reconstructed. All are parameters.

Everything here is plain floats / small numpy arrays and knows nothing about FMI.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import ParameterError, check_finite, check_positive, param

__all__ = [
    "InertiaParams", "ModelParams", "RigidBody", "euler_to_R", "R_to_euler",
    "lumped_uncertainty", "scaled_params", "grid_time",
]


def grid_time(t: float) -> float:
    """``t`` rounded to whole nanoseconds, for the blocks whose outputs depend on time.

    A master computes communication points as t0 + k h, an FMU only knows its previous point plus
    the step size; the two differ by an ulp at about a third of the points (0.01 s steps), and
    the closed loop amplifies that to 1e-11 within a second. Evaluating time functions at the
    nanosecond grid makes the results independent of how an importer forms t.
    """
    return round(t * 1e9) / 1e9


# --------------------------------------------------------------------------------------------
# Parameters (shared by the plant and by the model-based blocks, which add nominal_factor)
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class InertiaParams:
    """Mass and inertia of the ODIN AUV (docs/seeds/auv.md §1.3, paper Table 2 lost; diagonal entries only)."""

    m: float = param(123.8, "kg", "rigid-body mass m [memory-unverified ODIN value]")
    J_b: tuple = param((5.46, 5.29, 5.72), "kg.m2",
                       "rigid-body rotational inertia about the CG, diagonal entries (Jxx, Jyy, Jzz), body axes")
    J_f: tuple = param((0.0, 0.0, 0.0), "kg.m2",
                       "added rotational inertia, diagonal entries (x, y, z) [reconstructed: 0 for a sphere]")
    M_f: tuple = param((62.82, 62.82, 62.82), "kg",
                       "added mass, diagonal entries (surge, sway, heave) [memory-unverified, = rho V / 2 of a sphere]")

    def __post_init__(self) -> None:
        check_positive("m", self.m)
        for name in ("J_b", "J_f", "M_f"):
            v = getattr(self, name)
            if len(v) != 3:
                raise ParameterError(f"{name}: expected 3 diagonal entries, got {len(v)}")
            check_finite(name, v)
        check_positive("J_b", self.J_b)
        check_positive("J_f", self.J_f, allow_zero=True)
        check_positive("M_f", self.M_f, allow_zero=True)


@dataclass(frozen=True)
class ModelParams(InertiaParams):
    """Full ODIN model: inertia plus restoring and damping terms (docs/seeds/auv.md §1.2-1.3)."""

    W: float = param(1215.8, "N", "weight W = m g [memory-unverified]")
    B: float = param(1227.0, "N", "buoyancy B (ODIN slightly positively buoyant) [memory-unverified]")
    r_B: tuple = param((0.0, 0.0, 0.0), "m",
                       "centre of buoyancy in body axes (x, y, z) relative to the CG [reconstructed: 0]")
    D_omega_lin: tuple = param((5.0, 5.0, 5.0), "N.m.s/rad",
                               "linear rotational damping D_Omega1, diagonal (p, q, r) [reconstructed]")
    D_omega_quad: tuple = param((2.0, 2.0, 2.0), "N.m.s2/rad2",
                                "quadratic rotational damping D_Omega2, diagonal (p, q, r) [reconstructed]")
    D_nu_lin: tuple = param((20.0, 20.0, 20.0), "N.s/m",
                            "linear translational damping D_nu1, diagonal (u, v, w) [reconstructed]")
    D_nu_quad: tuple = param((77.0, 77.0, 77.0), "N.s2/m2",
                             "quadratic translational damping D_nu2, diagonal (u, v, w) [reconstructed]")

    def __post_init__(self) -> None:
        super().__post_init__()
        check_positive("W", self.W, allow_zero=True)
        check_positive("B", self.B, allow_zero=True)
        for name in ("r_B", "D_omega_lin", "D_omega_quad", "D_nu_lin", "D_nu_quad"):
            v = getattr(self, name)
            if len(v) != 3:
                raise ParameterError(f"{name}: expected 3 entries, got {len(v)}")
            check_finite(name, v)
        for name in ("D_omega_lin", "D_omega_quad", "D_nu_lin", "D_nu_quad"):
            check_positive(name, getattr(self, name), allow_zero=True)


def nominal_factor_param():
    return param(1.2, "1", "nominal model = nominal_factor x every true parameter (docs/seeds/auv.md §1.3, paper: 1.2)")


def check_nominal_factor(value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ParameterError(f"nominal_factor: expected a finite value > 0, got {value!r}")


# --------------------------------------------------------------------------------------------
# The model as plain floats
# --------------------------------------------------------------------------------------------
class RigidBody:
    """The model's constants as floats, scaled by ``factor`` (1 = true model, 1.2 = nominal).

    ``M`` / ``Minv`` are the 6 diagonal entries [J; MM]; :meth:`forces` evaluates F(g, xi).
    """

    __slots__ = ("J", "MM", "M", "Minv", "W", "B", "rB", "dO1", "dO2", "dn1", "dn2", "factor")

    def __init__(self, p: InertiaParams, factor: float = 1.0) -> None:
        f = float(factor)
        self.factor = f
        self.J = tuple(f * (a + b) for a, b in zip(p.J_b, p.J_f))
        self.MM = tuple(f * (p.m + a) for a in p.M_f)
        self.M = self.J + self.MM
        self.Minv = tuple(1.0 / v for v in self.M)
        if isinstance(p, ModelParams):
            self.W, self.B = f * p.W, f * p.B
            # r_B is a length, not a model coefficient: it is not scaled (the moment r_B x B scales with B).
            self.rB = tuple(p.r_B)
            self.dO1 = tuple(f * v for v in p.D_omega_lin)
            self.dO2 = tuple(f * v for v in p.D_omega_quad)
            self.dn1 = tuple(f * v for v in p.D_nu_lin)
            self.dn2 = tuple(f * v for v in p.D_nu_quad)
        else:   # inertia only: no weight, buoyancy or damping
            self.W = self.B = 0.0
            self.rB = (0.0, 0.0, 0.0)
            self.dO1 = self.dO2 = self.dn1 = self.dn2 = (0.0,) * 3

    def forces(self, g3, xi) -> list:
        """F(g, xi) = -C(xi) xi - D(xi) xi - G(g) as a list of 6 floats.

        ``g3`` is R^T e3 (the third row of R: NED down axis in body coordinates), ``xi`` the six
        body velocities [p, q, r, u, v, w].
        """
        wx, wy, wz, vx, vy, vz = xi
        J0, J1, J2 = self.J
        M0, M1, M2 = self.MM
        hx, hy, hz = J0 * wx, J1 * wy, J2 * wz          # J Omega
        px, py, pz = M0 * vx, M1 * vy, M2 * vz          # MM nu
        d1, d2, n1, n2 = self.dO1, self.dO2, self.dn1, self.dn2
        gx, gy, gz = g3
        net = self.W - self.B
        Bf = self.B
        rx, ry, rz = self.rB
        # restoring moment r_B x (-B g3)
        mx = -Bf * (ry * gz - rz * gy)
        my = -Bf * (rz * gx - rx * gz)
        mz = -Bf * (rx * gy - ry * gx)
        return [
            hy * wz - hz * wy + py * vz - pz * vy - (d1[0] + d2[0] * abs(wx)) * wx + mx,
            hz * wx - hx * wz + pz * vx - px * vz - (d1[1] + d2[1] * abs(wy)) * wy + my,
            hx * wy - hy * wx + px * vy - py * vx - (d1[2] + d2[2] * abs(wz)) * wz + mz,
            py * wz - pz * wy - (n1[0] + n2[0] * abs(vx)) * vx + net * gx,
            pz * wx - px * wz - (n1[1] + n2[1] * abs(vy)) * vy + net * gy,
            px * wy - py * wx - (n1[2] + n2[2] * abs(vz)) * vz + net * gz,
        ]

    # ---- matrix forms, for tests and post-processing (not used in hot loops) -----------------
    def mass_matrix(self) -> np.ndarray:
        return np.diag(self.M)

    def coriolis_matrix(self, xi) -> np.ndarray:
        """C(xi) = [[-(J Omega)^x, -(MM nu)^x], [-(MM nu)^x, 0]] (skew-symmetric)."""
        xi = np.asarray(xi, dtype=float)
        h = np.asarray(self.J) * xi[:3]
        pm = np.asarray(self.MM) * xi[3:]
        C = np.zeros((6, 6))
        C[:3, :3] = -_skew(h)
        C[:3, 3:] = -_skew(pm)
        C[3:, :3] = -_skew(pm)
        return C

    def damping_matrix(self, xi) -> np.ndarray:
        xi = np.asarray(xi, dtype=float)
        d = np.concatenate([np.asarray(self.dO1) + np.asarray(self.dO2) * np.abs(xi[:3]),
                            np.asarray(self.dn1) + np.asarray(self.dn2) * np.abs(xi[3:])])
        return np.diag(d)

    def restoring(self, R) -> np.ndarray:
        """G(g) = -[r_B x (-B R^T e3); (W - B) R^T e3]."""
        g3 = np.asarray(R, dtype=float).reshape(3, 3)[2, :]
        return -np.concatenate([np.cross(self.rB, -self.B * g3), (self.W - self.B) * g3])

    def energy(self, xi) -> float:
        """Kinetic energy (1/2) xi^T M xi [J]."""
        xi = np.asarray(xi, dtype=float)
        return 0.5 * float(np.dot(np.asarray(self.M) * xi, xi))


def _skew(v) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def scaled_params(p: ModelParams, **changes) -> ModelParams:
    """Copy of ``p`` with some fields replaced (convenience for tests: D = G = 0 ...)."""
    import dataclasses
    return dataclasses.replace(p, **changes)


# --------------------------------------------------------------------------------------------
# Attitude helpers
# --------------------------------------------------------------------------------------------
def euler_to_R(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = R_z(yaw) R_y(pitch) R_x(roll) (Z-Y-X convention, body to NED), angles in rad."""
    cf, sf = math.cos(roll), math.sin(roll)
    ct, st = math.cos(pitch), math.sin(pitch)
    cp, sp = math.cos(yaw), math.sin(yaw)
    return np.array([
        [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
        [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
        [-st, ct * sf, ct * cf],
    ])


def R_to_euler(R) -> tuple[float, float, float]:
    """(roll, pitch, yaw) [rad] of R = R_z R_y R_x; pitch in [-pi/2, pi/2]."""
    R = np.asarray(R, dtype=float).reshape(3, 3)
    s = max(-1.0, min(1.0, -R[2, 0]))
    return math.atan2(R[2, 1], R[2, 2]), math.asin(s), math.atan2(R[1, 0], R[0, 0])


# --------------------------------------------------------------------------------------------
# Lumped uncertainty (docs/seeds/auv.md §1.3), for checking the observer against the truth
# --------------------------------------------------------------------------------------------
def lumped_uncertainty(R, xi, tau_a, tau_d, true: ModelParams, factor: float = 1.2) -> np.ndarray:
    """Delta = M0 M^-1 (F + tau_a + tau_d) - F0 - tau_a, sample by sample.

    Parameters
    ----------
    R : (N, 9) rotation matrices body->NED, row-major
    xi : (N, 6) true body velocities [Omega; nu] (rad/s, m/s)
    tau_a : (N, 6) applied (saturated) wrench [N.m x3, N x3]
    tau_d : (N, 6) external disturbance wrench acting on the plant [N.m x3, N x3]
    true : the plant's parameters; factor : nominal factor of the controller's model

    Returns
    -------
    (N, 6) lumped uncertainty Delta [N.m x3, N x3]
    """
    R = np.atleast_2d(np.asarray(R, dtype=float))
    xi = np.atleast_2d(np.asarray(xi, dtype=float))
    tau_a = np.atleast_2d(np.asarray(tau_a, dtype=float))
    tau_d = np.atleast_2d(np.asarray(tau_d, dtype=float))
    plant, nom = RigidBody(true, 1.0), RigidBody(true, factor)
    ratio = np.asarray(nom.M) / np.asarray(plant.M)
    out = np.empty_like(xi)
    for k in range(xi.shape[0]):
        g3 = R[k, 6:9]
        F = np.asarray(plant.forces(g3, xi[k]))
        F0 = np.asarray(nom.forces(g3, xi[k]))
        out[k] = ratio * (F + tau_a[k] + tau_d[k]) - F0 - tau_a[k]
    return out
