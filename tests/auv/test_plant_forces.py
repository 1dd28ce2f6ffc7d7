"""The AUV plant's inlined F(g, xi) against RigidBody.forces and the matrix forms, damping and
restoring on (analytic oracle: one Lie-group Heun step written out with numpy)."""
from __future__ import annotations

import numpy as np

from components.auv.model import RigidBody
from components.auv.plant import AuvPlant

FORCE_TOL = 1e-12    # relative to |F|: the same terms summed in another order
STEP_TOL = 1e-14     # relative to |xi|: the plant's Heun step against the oracle's
STEPS = 20           # random states checked


def _params(rng):
    return AuvPlant.Params(
        xi0=tuple(rng.uniform(-1.0, 1.0, 6) * [0.8, 0.8, 0.8, 2.0, 1.0, 1.0]),
        rpy0=tuple(rng.uniform(-1.0, 1.0, 3) * [1.2, 0.7, 3.0]),
        J_b=(5.46, 7.1, 4.2), M_f=(62.8, 40.0, 75.0),
        r_B=(0.01, -0.02, 0.05),                  # restoring moment on (the default r_B is 0)
        D_omega_quad=(2.0, 3.0, 4.0), D_nu_quad=(77.0, 60.0, 90.0), n_sub=1)


def test_rigid_body_forces_equal_the_matrix_forms():
    rng = np.random.default_rng(13)
    for _ in range(STEPS):
        p = _params(rng)
        body = RigidBody(p, 1.0)
        R, xi = AuvPlant(p).R, np.array(p.xi0)
        assert np.abs(body.restoring(R)[:3]).max() > 0.0 and body.W != body.B
        matrix = -body.coriolis_matrix(xi) @ xi - body.damping_matrix(xi) @ xi - body.restoring(R)
        forces = np.array(body.forces(R[2], xi))
        np.testing.assert_allclose(forces, matrix, rtol=0, atol=FORCE_TOL * np.abs(matrix).max())


def test_the_plants_inlined_forces_equal_rigid_body_forces_in_its_heun_step():
    rng = np.random.default_rng(7)
    h = 0.01
    for _ in range(STEPS):
        p = _params(rng)
        plant = AuvPlant(p)
        body = RigidBody(p, 1.0)
        R, xi = plant.R, plant.xi
        tau, tau_d = rng.normal(0.0, 20.0, 6), rng.normal(0.0, 5.0, 6)
        plant.advance(0.0, h, np.concatenate([tau, tau_d, np.zeros(6)]))
        Minv = np.linalg.inv(body.mass_matrix())
        g3, w = R[2], xi[:3]
        a1 = Minv @ (np.array(body.forces(g3, xi)) + tau + tau_d)
        xi_p = xi + h * a1
        g3_p = g3 + h * np.cross(g3, w)            # third row of the predictor R (I + h w^x)
        a2 = Minv @ (np.array(body.forces(g3_p, xi_p)) + tau + tau_d)
        expected = xi + 0.5 * h * (a1 + a2)
        np.testing.assert_allclose(plant.xi, expected, rtol=0, atol=STEP_TOL * np.abs(expected).max())
        assert np.abs(plant.xi - xi).max() > 1e3 * STEP_TOL * np.abs(expected).max()   # the step moved xi
