"""ODIN AUV plant: 6-DOF rigid body on SE(3) (spec auv_gnppc.md §1, paper Section 2 / Table 2).

    R_dot = R Omega^x,   b_dot = R nu,   M xi_dot = F(g, xi) + tau + tau_d        (docs/seeds/auv.md §1.1-1.2)

with F = -C(xi) xi - D(xi) xi - G(g) from :mod:`components.auv.model` (true parameters, no
nominal factor). NED inertial frame (z down); R maps body to NED; xi = [Omega; nu] body angular
then linear velocity; wrenches [torque; force] in body axes.

Integration (docs/seeds/auv.md §1.6 [reconstructed]): ``n_sub`` (default 10) sub-steps per ``advance`` with the
inputs held. Each sub-step is a second-order Lie-group Heun step (RKMK2): predictor with
R (I + h Omega^x), corrector xi += h/2 (a1 + a2), b += h/2 (R nu + R_p nu_p) and the attitude update
R <- R exp(h Omega_bar^x) with Omega_bar = (Omega + Omega_p)/2, so R stays on SO(3); one
Newton-Schulz step per sample keeps |R^T R - I| at round-off (1e-15). Plain floats throughout:
this is the hot path of every AUV run.

| port      | dir | size | unit          | meaning                                                   |
|-----------|-----|------|---------------|-----------------------------------------------------------|
| tau       | in  | 6    | N.m x3, N x3  | applied (saturated) control wrench, body axes             |
| tau_d     | in  | 6    | N.m x3, N x3  | external disturbance wrench, body axes                    |
| xi_noise  | in  | 6    | rad/s, m/s    | additive velocity-measurement noise (only into xi_meas)   |
| R         | out | 9    | 1             | rotation body->NED, row-major R11..R33 (state)            |
| b         | out | 3    | m             | NED position (state)                                      |
| xi        | out | 6    | rad/s, m/s    | true body velocity [p q r u v w] (state)                  |
| xi_meas   | out | 6    | rad/s, m/s    | measured body velocity xi + xi_noise (feedthrough)        |
| euler     | out | 3    | rad           | Z-Y-X Euler angles (roll, pitch, yaw) of R (state)        |

State: ``_R`` (9 floats row-major), ``_b`` (3), ``_xi`` (6).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import Block, BlockError, ParameterError, Port, check_count, check_finite, param

from .model import ModelParams, RigidBody, euler_to_R
from .se3 import so3_exp_list

__all__ = ["AuvPlant"]

WRENCH_UNITS = ("N.m",) * 3 + ("N",) * 3
VEL_UNITS = ("rad/s",) * 3 + ("m/s",) * 3
_WRENCH_LAYOUT = "[torque Mx, My, Mz (N.m); force Fx, Fy, Fz (N)] in body axes (x fwd, y stbd, z down)"
_VEL_LAYOUT = "[p, q, r (rad/s); u, v, w (m/s)] body angular then linear velocity"


class AuvPlant(Block):
    """ODIN 6-DOF AUV on SE(3) with the true parameters (docs/seeds/auv.md §1)."""

    DESCRIPTION = ("ODIN AUV 6-DOF rigid body on SE(3) (An et al., JMSE 2026, Sec. 2; "
                   "M xi_dot + C xi + D xi + G = tau + tau_d), Lie-group integration")

    @dataclass(frozen=True)
    class Params(ModelParams):
        b0: tuple = param((1.0, -1.0, 0.5), "m", "initial NED position b(0) (north, east, down)")
        rpy0: tuple = param((0.17453292519943295, -0.17453292519943295, 0.3490658503988659), "rad",
                            "initial attitude as Z-Y-X Euler angles (roll, pitch, yaw), R = Rz Ry Rx "
                            "(default IC1 = (10, -10, 20) deg)")
        xi0: tuple = param((0.0,) * 6, "",
                           "initial body velocity [p, q, r (rad/s); u, v, w (m/s)] (paper: at rest)")
        n_sub: int = param(10, "1", "integration sub-steps per communication step (spec: >= 10 per 0.01 s)")

        def __post_init__(self) -> None:
            super().__post_init__()
            for name, n in (("b0", 3), ("rpy0", 3), ("xi0", 6)):
                v = getattr(self, name)
                if len(v) != n:
                    raise ParameterError(f"{name}: expected {n} values, got {len(v)}")
                check_finite(name, v)
            check_count("n_sub", self.n_sub)

    INPUTS = (
        Port("tau", "input", WRENCH_UNITS, "applied control wrench tau_a (after saturation) " + _WRENCH_LAYOUT,
             size=6),
        Port("tau_d", "input", WRENCH_UNITS, "external disturbance wrench tau_d " + _WRENCH_LAYOUT, size=6),
        Port("xi_noise", "input", VEL_UNITS,
             "additive measurement noise on the velocity output xi_meas " + _VEL_LAYOUT
             + "; 0 for noise-free measurements", size=6),
    )
    OUTPUTS = (
        Port("R", "output", "1", "attitude: rotation matrix body->NED, row-major R11,R12,R13,R21,...,R33",
             size=9, start=(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), depends_on=()),
        Port("b", "output", "m", "position of the body origin (CG) in NED: north, east, down", size=3,
             depends_on=()),
        Port("xi", "output", VEL_UNITS, "true body velocity xi = [Omega; nu] " + _VEL_LAYOUT, size=6,
             depends_on=()),
        Port("xi_meas", "output", VEL_UNITS,
             "measured body velocity xi + xi_noise " + _VEL_LAYOUT, size=6, depends_on=("xi_noise",)),
        Port("euler", "output", "rad", "Z-Y-X Euler angles of R (roll, pitch, yaw), for display", size=3,
             depends_on=()),
    )
    STATE = ("_R", "_b", "_xi")

    def reset(self) -> None:
        p = self.p
        self._model = RigidBody(p, 1.0)
        self._R = [float(v) for v in euler_to_R(*p.rpy0).ravel()]
        self._b = [float(v) for v in p.b0]
        self._xi = [float(v) for v in p.xi0]
        self._y = np.empty(self.n_outputs())

    def outputs(self, t: float, u: np.ndarray) -> np.ndarray:
        y = self._y
        R = self._R
        y[0:9] = R
        y[9:12] = self._b
        y[12:18] = self._xi
        y[18:24] = self._xi
        y[18:24] += u[12:18]
        y[24] = math.atan2(R[7], R[8])
        y[25] = math.asin(max(-1.0, min(1.0, -R[6])))
        y[26] = math.atan2(R[3], R[0])
        return y.copy()

    def advance(self, t: float, dt: float, u: np.ndarray) -> None:
        # One function of ~75 lines on purpose (the exception to "a function fits on a screen" in
        # components/): its loop runs n_sub times per sample in every AUV run, and a helper call in
        # it would be paid each time. The one call kept is se3's Rodrigues formula, shared rather
        # than written twice (measured: about 5 % of this function's time).
        # tests/auv/test_plant_forces.py checks it against RigidBody.
        uu = u.tolist()
        mod = self._model
        i0, i1, i2, i3, i4, i5 = mod.Minv
        # the wrench held over the step, pre-scaled by M^-1
        T0, T1, T2 = i0 * (uu[0] + uu[6]), i1 * (uu[1] + uu[7]), i2 * (uu[2] + uu[8])
        T3, T4, T5 = i3 * (uu[3] + uu[9]), i4 * (uu[4] + uu[10]), i5 * (uu[5] + uu[11])
        # F(g, xi) of model.RigidBody.forces, inlined (this loop is the hot path of every run)
        J0, J1, J2 = mod.J
        N0, N1, N2 = mod.MM
        a10, a11, a12 = mod.dO1
        a20, a21, a22 = mod.dO2
        c10, c11, c12 = mod.dn1
        c20, c21, c22 = mod.dn2
        net, Bf = mod.W - mod.B, mod.B
        rx, ry, rz = mod.rB
        n = self.p.n_sub
        h = dt / n
        hh = 0.5 * h
        r0, r1, r2, r3, r4, r5, r6, r7, r8 = self._R
        bx, by, bz = self._b
        wx, wy, wz, vx, vy, vz = self._xi
        # Not reformatted: the loop is laid out as the equations, a row per line, continued where long.
        # fmt: off
        for _ in range(n):
            # stage 1 at (R, xi)
            hx, hy, hz = J0 * wx, J1 * wy, J2 * wz
            px, py, pz = N0 * vx, N1 * vy, N2 * vz
            a0 = i0 * (hy * wz - hz * wy + py * vz - pz * vy - (a10 + a20 * abs(wx)) * wx
                       - Bf * (ry * r8 - rz * r7)) + T0
            a1 = i1 * (hz * wx - hx * wz + pz * vx - px * vz - (a11 + a21 * abs(wy)) * wy
                       - Bf * (rz * r6 - rx * r8)) + T1
            a2 = i2 * (hx * wy - hy * wx + px * vy - py * vx - (a12 + a22 * abs(wz)) * wz
                       - Bf * (rx * r7 - ry * r6)) + T2
            a3 = i3 * (py * wz - pz * wy - (c10 + c20 * abs(vx)) * vx + net * r6) + T3
            a4 = i4 * (pz * wx - px * wz - (c11 + c21 * abs(vy)) * vy + net * r7) + T4
            a5 = i5 * (px * wy - py * wx - (c12 + c22 * abs(vz)) * vz + net * r8) + T5
            pwx, pwy, pwz = wx + h * a0, wy + h * a1, wz + h * a2
            pvx, pvy, pvz = vx + h * a3, vy + h * a4, vz + h * a5
            # predictor attitude R (I + h w^x): its third row is g3 + h g3 x w
            gx = r6 + h * (r7 * wz - r8 * wy)
            gy = r7 + h * (r8 * wx - r6 * wz)
            gz = r8 + h * (r6 * wy - r7 * wx)
            # stage 2 at the predictor
            hx, hy, hz = J0 * pwx, J1 * pwy, J2 * pwz
            px, py, pz = N0 * pvx, N1 * pvy, N2 * pvz
            c0 = i0 * (hy * pwz - hz * pwy + py * pvz - pz * pvy - (a10 + a20 * abs(pwx)) * pwx
                       - Bf * (ry * gz - rz * gy)) + T0
            c1 = i1 * (hz * pwx - hx * pwz + pz * pvx - px * pvz - (a11 + a21 * abs(pwy)) * pwy
                       - Bf * (rz * gx - rx * gz)) + T1
            c2 = i2 * (hx * pwy - hy * pwx + px * pvy - py * pvx - (a12 + a22 * abs(pwz)) * pwz
                       - Bf * (rx * gy - ry * gx)) + T2
            c3 = i3 * (py * pwz - pz * pwy - (c10 + c20 * abs(pvx)) * pvx + net * gx) + T3
            c4 = i4 * (pz * pwx - px * pwz - (c11 + c21 * abs(pvy)) * pvy + net * gy) + T4
            c5 = i5 * (px * pwy - py * pwx - (c12 + c22 * abs(pvz)) * pvz + net * gz) + T5
            # b += h/2 R (nu + (I + h w^x) nu_p)
            sx = vx + pvx + h * (wy * pvz - wz * pvy)
            sy = vy + pvy + h * (wz * pvx - wx * pvz)
            sz = vz + pvz + h * (wx * pvy - wy * pvx)
            bx += hh * (r0 * sx + r1 * sy + r2 * sz)
            by += hh * (r3 * sx + r4 * sy + r5 * sz)
            bz += hh * (r6 * sx + r7 * sy + r8 * sz)
            # R <- R exp(h (w + w_p)/2 ^x)
            ox, oy, oz = hh * (wx + pwx), hh * (wy + pwy), hh * (wz + pwz)
            e0, e1, e2, e3, e4, e5, e6, e7, e8 = so3_exp_list(ox, oy, oz)
            r0, r1, r2 = r0 * e0 + r1 * e3 + r2 * e6, r0 * e1 + r1 * e4 + r2 * e7, r0 * e2 + r1 * e5 + r2 * e8
            r3, r4, r5 = r3 * e0 + r4 * e3 + r5 * e6, r3 * e1 + r4 * e4 + r5 * e7, r3 * e2 + r4 * e5 + r5 * e8
            r6, r7, r8 = r6 * e0 + r7 * e3 + r8 * e6, r6 * e1 + r7 * e4 + r8 * e7, r6 * e2 + r7 * e5 + r8 * e8
            wx += hh * (a0 + c0); wy += hh * (a1 + c1); wz += hh * (a2 + c2)
            vx += hh * (a3 + c3); vy += hh * (a4 + c4); vz += hh * (a5 + c5)
        # fmt: on
        self._R = _orthonormalize([r0, r1, r2, r3, r4, r5, r6, r7, r8])
        self._b = [bx, by, bz]
        self._xi = [wx, wy, wz, vx, vy, vz]
        if not (math.isfinite(wx + wy + wz + vx + vy + vz) and math.isfinite(bx + by + bz)):
            raise BlockError(f"AUV plant state not finite at t = {t + dt:.6g} s (xi = {self._xi})")

    # ---- convenience for tests -------------------------------------------------------------
    @property
    def R(self) -> np.ndarray:
        return np.array(self._R).reshape(3, 3)

    @property
    def xi(self) -> np.ndarray:
        return np.array(self._xi)


def _orthonormalize(R: list) -> list:
    """One Newton-Schulz step R <- R (3 I - R^T R)/2 (quadratic convergence to SO(3))."""
    r0, r1, r2, r3, r4, r5, r6, r7, r8 = R
    # S = R^T R (symmetric)
    s00 = r0 * r0 + r3 * r3 + r6 * r6
    s11 = r1 * r1 + r4 * r4 + r7 * r7
    s22 = r2 * r2 + r5 * r5 + r8 * r8
    s01 = r0 * r1 + r3 * r4 + r6 * r7
    s02 = r0 * r2 + r3 * r5 + r6 * r8
    s12 = r1 * r2 + r4 * r5 + r7 * r8
    m00, m11, m22 = 1.5 - 0.5 * s00, 1.5 - 0.5 * s11, 1.5 - 0.5 * s22
    m01, m02, m12 = -0.5 * s01, -0.5 * s02, -0.5 * s12
    return [
        r0 * m00 + r1 * m01 + r2 * m02, r0 * m01 + r1 * m11 + r2 * m12, r0 * m02 + r1 * m12 + r2 * m22,
        r3 * m00 + r4 * m01 + r5 * m02, r3 * m01 + r4 * m11 + r5 * m12, r3 * m02 + r4 * m12 + r5 * m22,
        r6 * m00 + r7 * m01 + r8 * m02, r6 * m01 + r7 * m11 + r8 * m12, r6 * m02 + r7 * m12 + r8 * m22,
    ]
