"""3-DOF active helideck platform (heave, roll, pitch) with a model perturbation.

Paper eq. (1), Appendix A, Table 1; docs/seeds/helideck.md §1 (see :mod:`components.helideck.dynamics`):

    (1+p) M(q) q'' + (1+p) C(q, q') q' + (1+p) G = tau + f,    f = tau_s + [d_L, 0, 0]

q = [z, phi, theta] of the supporting surface in the NED frame (z positive down). ``p`` is the
docs/seeds/helideck.md §1.3 model perturbation (``p = 0.10`` in the sea-state-4 runs, "dM = 10 % M, dC = 10 % C,
dG = 10 % G"); the controller and the disturbance estimator keep the nominal matrices, so the
mismatch becomes part of the lumped disturbance they see.

| port | dir | size | unit | meaning |
|---|---|---|---|---|
| tau | in | 3 | N, N.m, N.m | applied (saturated) input [F_z, M_phi, M_theta] |
| tau_s | in | 3 | N, N.m, N.m | ship-induced disturbance |
| d_l | in | 1 | N | helicopter landing load on the heave axis (+ down) |
| q | out | 3 | m, rad, rad | [z, phi, theta] (state only) |
| qdot | out | 3 | m/s, rad/s, rad/s | q' (state only) |
| f | out | 3 | N, N.m, N.m | total disturbance tau_s + [d_L, 0, 0] (feedthrough, for logging) |

State: ``x`` = [z, phi, theta, z', phi', theta'] (float list). ``advance`` integrates one
classical RK4 step per call (:func:`components.core.integrate.rk4`, the inputs held over the step),
``n_sub`` sub-steps if set.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import Block, BlockError, ParameterError, Port, check_count, param
from components.core.integrate import rk4
from components.helideck.dynamics import NominalModelParams, coriolis, inertia, solve_acc

_FORCE = ("N", "N.m", "N.m")
_POS = ("m", "rad", "rad")
_VEL = ("m/s", "rad/s", "rad/s")


@dataclass(frozen=True)
class HelideckPlantParams(NominalModelParams):
    """The platform's constants (the nominal model's table) and what only the plant has."""

    perturbation: float = param(0.0, "1", "model perturbation p: the plant uses (1+p)M, (1+p)C, (1+p)G "
                                "(docs/seeds/helideck.md §1.3; 0.10 for the sea-state-4 runs)")
    q0: tuple = param((1.0, 0.5, 0.5), "", "initial [z (m), phi (rad), theta (rad)] (paper §4)")
    qdot0: tuple = param((0.0, 0.0, 0.0), "", "initial [z' (m/s), phi' (rad/s), theta' (rad/s)]")
    n_sub: int = param(1, "1", "RK4 sub-steps per communication step")

    def __post_init__(self):
        super().__post_init__()
        if not (self.perturbation > -1.0 and math.isfinite(self.perturbation)):
            raise ParameterError(f"perturbation: expected a finite value > -1, got {self.perturbation!r}")
        for name in ("q0", "qdot0"):
            v = getattr(self, name)
            if len(v) != 3 or not all(math.isfinite(float(x)) for x in v):
                raise ParameterError(f"{name}: expected 3 finite values, got {v!r}")
        check_count("n_sub", self.n_sub)


class HelideckPlant(Block):
    """3-DOF active helideck platform, paper eq. (1) with the §1.3 perturbation (state ``x``)."""

    DESCRIPTION = "3-DOF active helideck platform (heave z, roll phi, pitch theta; NED, z down), RK4"
    Params = HelideckPlantParams
    INPUTS = (
        Port("tau", "input", _FORCE, "applied (saturated) generalized input [F_z (N, +down), M_phi (N.m), "
             "M_theta (N.m)]", 0.0, 3),
        Port("tau_s", "input", _FORCE, "ship-motion-induced disturbance [force z (N), roll moment (N.m), "
             "pitch moment (N.m)]", 0.0, 3),
        Port("d_l", "input", "N", "helicopter landing load on the heave axis (N, positive down)", 0.0, 1),
    )
    OUTPUTS = (
        Port("q", "output", _POS, "platform pose in NED [z (m, +down), phi (rad), theta (rad)]", 0.0, 3, ()),
        Port("qdot", "output", _VEL, "pose rate [z' (m/s), phi' (rad/s), theta' (rad/s)]", 0.0, 3, ()),
        Port("f", "output", _FORCE, "total disturbance f = tau_s + [d_L, 0, 0] [N, N.m, N.m]", 0.0, 3,
             ("tau_s", "d_l")),
    )
    STATE = ("x",)

    def reset(self):
        p = self.p
        self.x = [float(v) for v in p.q0] + [float(v) for v in p.qdot0]
        s = 1.0 + p.perturbation
        self._inv_s = 1.0 / s
        self._G1 = p.gravity_sign * p.m_p * p.g

    def outputs(self, t, u):
        x = self.x
        return np.array((x[0], x[1], x[2], x[3], x[4], x[5],
                         u[3] + u[6], u[4], u[5]))

    def _rhs(self, t, x, r, p):
        """(q', q'') with q'' = M^-1 (r - C q' - G), r = (tau + f)/(1+p) held (the factor (1+p) divided out)."""
        _, ph, th, dz, dph, dth = x
        m22, m23, m33 = inertia(ph, th, p.I_x, p.I_y, p.I_z, p.rigid_body_inertia)
        c22, c23, c32, c33 = coriolis(ph, th, dph, dth, p.I_x, p.I_y, p.I_z, p.rigid_body_inertia,
                                      p.paper_coriolis)
        a2, a3 = solve_acc(m22, m23, m33, r[1] - c22 * dph - c23 * dth, r[2] - c32 * dph - c33 * dth)
        return (dz, dph, dth, (r[0] - self._G1) / p.m_p, a2, a3)

    def advance(self, t, dt, u):
        k = self._inv_s
        r = ((float(u[0]) + float(u[3]) + float(u[6])) * k,
             (float(u[1]) + float(u[4])) * k,
             (float(u[2]) + float(u[5])) * k)
        z, ph, th, dz, dph, dth = rk4(self._rhs, t, self.x, r, self.p, dt, self.p.n_sub)
        if not all(math.isfinite(v) for v in (z, ph, th, dz, dph, dth)):
            raise BlockError(f"helideck plant state became non-finite at t = {t + dt:.6g} s "
                             f"(q = [{z}, {ph}, {th}])")
        self.x = [z, ph, th, dz, dph, dth]
