"""Layer 1: the AUV maths against analytic oracles and invariants (spec auv_gnppc.md §8 unit checks).

No master, no FMU: the blocks are called directly.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from components.auv.compensator import AuvCompensator
from components.auv.controller import AuvController, make_transform
from components.auv.disturbance import AuvDisturbance
from components.auv.model import ModelParams, RigidBody, euler_to_R, lumped_uncertainty, R_to_euler
from components.auv.observer import AuvObserver
from components.auv.plant import AuvPlant
from components.auv.ppc import (CothBound, ExpBound, GlobalBoundTransform, PhiP, ProposedTransform,
                                ShiftedTransform, ShiftFunction, SingularTransformation, rotation_solve,
                                bounds, shear_inverse, shear_solve)
from components.auv.reference import AuvReference
from components.auv.se3 import (A_coeff, Jr_coeff, apply_A, apply_Jr, so3_exp_list, so3_log, tracking_errors)
from components.core.block import BlockError, ParameterError

BETA = math.radians(10.0)
KAPPA = math.tan(BETA)
TOL_ROUNDTRIP = 1e-12          # T(T^-1(eps)) = eps, T^-1(T(z)) = z
TOL_FD = 1e-5                  # derivative checks against central differences (spec: 1e-5)
TOL_SKEW = 1e-12               # C + C^T = 0
TOL_ENERGY = 1e-6              # relative kinetic-energy drift over 10 s with D = G = tau = 0
TOL_ORTHO = 1e-12              # |R^T R - I| after a long run (docs/seeds/auv.md §1.6)
EPS_ZERO = 1e-6                # "eps reached 0" in the sampled closed loop (discrete chatter band)
T_C = 4.0                      # s, controller predefined time (docs/seeds/auv.md §4.7)

rng = np.random.default_rng(20260417)


def _rot(w):
    return np.array(so3_exp_list(*w)).reshape(3, 3)


# --------------------------------------------------------------------------------------------
# transformation T (docs/seeds/auv.md §3.3)
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("a", [1.0, 2.0])
def test_T_and_its_inverse_are_inverse_on_minus_50_to_50(a):
    for z in np.linspace(-50.0, 50.0, 2001):
        eps, chi = shear_solve(z, KAPPA, a)
        assert abs(shear_inverse(eps, KAPPA, a) - z) <= TOL_ROUNDTRIP * max(1.0, abs(z))
        assert chi == pytest.approx(math.tanh(eps / a), abs=1e-15)
    for eps in np.linspace(-300.0, 300.0, 2001):
        e2, _ = shear_solve(shear_inverse(eps, KAPPA, a), KAPPA, a)
        assert abs(e2 - eps) <= TOL_ROUNDTRIP * max(1.0, abs(eps))


def test_T_is_odd_zero_at_zero_and_strictly_increasing():
    zs = np.linspace(-50.0, 50.0, 1001)
    eps = np.array([shear_solve(z, KAPPA)[0] for z in zs])
    assert shear_solve(0.0, KAPPA)[0] == 0.0
    np.testing.assert_allclose([shear_solve(-z, KAPPA)[0] for z in zs], -eps, rtol=0, atol=1e-12)
    assert np.all(np.diff(eps) > 0)
    # linear growth (z -/+ 1)/tan(beta) far out, no blow-up
    assert shear_solve(50.0, KAPPA)[0] == pytest.approx((50.0 - 1.0) / KAPPA, rel=1e-12)


def test_T_derivative_matches_finite_difference_and_stays_in_its_bounds():
    tr = ProposedTransform(ExpBound(1.0, 0.5, 0.0), ExpBound(1.0, 0.5, 0.0), BETA)
    lo, hi = 1.0 / (1.0 + KAPPA), 1.0 / KAPPA
    d = 1e-6
    for z in np.linspace(-20.0, 20.0, 801):
        _, _, Xi, _, rho = tr(0.0, [z * 1.0] * 6)      # rho = 1: Xi = r(chi) = dT/dz
        r = Xi[0] * rho[0]
        fd = (shear_solve(z + d, KAPPA)[0] - shear_solve(z - d, KAPPA)[0]) / (2 * d)
        assert abs(r - fd) <= TOL_FD
        assert lo - 1e-15 <= r <= hi + 1e-15
    assert (lo, hi) == pytest.approx((0.850, 5.671), abs=1e-3)   # docs/seeds/auv.md §3.3, beta = 10 deg


def test_rotation_variant_is_monotone_with_slope_at_most_cot_beta():
    d = 1e-6
    prev = -math.inf
    for z in np.linspace(-30.0, 30.0, 601):
        eps, u, slope = rotation_solve(z, BETA)
        fd = (rotation_solve(z + d, BETA)[0] - rotation_solve(z - d, BETA)[0]) / (2 * d)
        assert abs(slope - fd) <= TOL_FD
        assert 0.0 < slope <= 1.0 / KAPPA + 1e-12
        assert eps > prev
        prev = eps
        # the point lies on the graph of T0 rotated by -beta (u rounds to 1 far out: check near in)
        if abs(z) < 1.5:
            cb, sb = math.cos(BETA), math.sin(BETA)
            v = math.atanh(u)
            assert (z, eps) == pytest.approx((u * cb + v * sb, -u * sb + v * cb), abs=1e-9)
    assert rotation_solve(0.0, BETA)[2] == pytest.approx((math.cos(BETA) - math.sin(BETA))
                                                         / (math.cos(BETA) + math.sin(BETA)), abs=1e-12)


# --------------------------------------------------------------------------------------------
# (eps, Xi, phi) blocks: eps_dot = Xi (e_dot - phi) for all three methods (docs/seeds/auv.md §3.4, §6)
# --------------------------------------------------------------------------------------------
def _transforms():
    att, pos = ExpBound(1.0, 0.03, 0.5), ExpBound(3.0, 0.1, 0.4)
    return {
        "proposed": ProposedTransform(att, pos, BETA),
        "proposed-rotation": ProposedTransform(att, pos, BETA, variant="rotation"),
        "method 1": GlobalBoundTransform(CothBound(0.5, 0.1, 0.03), CothBound(0.4, 0.1, 0.1)),
        "method 2": ShiftedTransform(att, pos, ShiftFunction(0.05, 6.0, 3.0)),
    }


@pytest.mark.parametrize("name", list(_transforms()))
def test_transformed_error_dynamics_eps_dot_equals_Xi_times_e_dot_minus_phi(name):
    tr = _transforms()[name]
    frac = np.array([0.6, -0.5, 0.3, 0.9, -0.8, 0.5])
    w = np.array([0.7, 1.1, 0.4, 0.3, 0.9, 0.6])

    def e_of(t):   # inside every method's effective envelope, so the classical ones stay defined
        return frac * np.array(tr(t, [0.0] * 6)[4]) * np.cos(w * t)

    d = 1e-6
    for t in (0.3, 1.7, 4.2, 7.5):
        _, eps, Xi, phi, _ = tr(t, e_of(t))
        edot = (e_of(t + d) - e_of(t - d)) / (2 * d)
        fd = (np.array(tr(t + d, e_of(t + d))[1]) - np.array(tr(t - d, e_of(t - d))[1])) / (2 * d)
        np.testing.assert_allclose(fd, np.array(Xi) * (edot - np.array(phi)), rtol=0, atol=TOL_FD)


@pytest.mark.parametrize("name", ["method 1", "method 2"])
def test_classical_transformations_raise_at_the_bound(name):
    tr = _transforms()[name]
    rho = tr(2.0, [0.0] * 6)[4]
    e = [0.0] * 6
    e[4] = 1.001 * rho[4]
    with pytest.raises(SingularTransformation, match=r"singular, \|z\[5\]\| = 1\.001 >= 1 at t = 2 s"):
        tr(2.0, e)
    assert isinstance(SingularTransformation("x"), BlockError)


def test_proposed_transformation_is_defined_far_outside_the_bound():
    tr = _transforms()["proposed"]
    z, eps, Xi, phi, rho = tr(1.0, [5.0, -5.0, 2.0, 40.0, -40.0, 9.0])
    assert max(abs(v) for v in z) > 10
    assert all(math.isfinite(v) for v in eps + Xi + phi)
    assert all(0 < Xi[i] * rho[i] <= 1.0 / KAPPA + 1e-12 for i in range(6))


def test_bounds_and_shift_function_derivatives():
    d = 1e-6
    for f in (ExpBound(1.5, 0.02, 0.8), CothBound(0.5, 0.1, 0.03), ShiftFunction(0.05, 6.0, 3.0)):
        for t in (0.0 + 2 * d, 0.5, 2.0, 5.9):
            v, dv = f(t)
            assert (f(t + d)[0] - f(t - d)[0]) / (2 * d) == pytest.approx(dv, abs=1e-6, rel=1e-6)
    assert CothBound(0.5, 0.1, 0.03)(0.0)[0] == pytest.approx(1.0 / math.tanh(0.1) - 1.0 + 0.03)
    assert ShiftFunction(0.05, 6.0, 3.0)(0.0) == (0.05, pytest.approx(0.95 * 3 / 6.0))
    assert ShiftFunction(0.05, 6.0, 3.0)(6.0) == (1.0, 0.0)


# --------------------------------------------------------------------------------------------
# predefined-time injection (docs/seeds/auv.md §4.1)
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("p,T", [(0.3, 4.0), (0.3, 1.0), (0.5, 2.0), (0.1, 10.0)])
def test_phi_p_gives_the_predefined_time_lyapunov_inequality(p, T):
    phi = PhiP(p, T, 6)
    k = math.pi / (p * T)
    for scale in (1e-4, 1e-2, 1.0, 1e2):
        for _ in range(200):
            x = scale * rng.standard_normal(6)
            V = 0.5 * float(x @ x)
            Vdot = -float(x @ np.array(phi.vec(x)))
            assert Vdot <= -k * (V ** (1 - p / 2) + V ** (1 + p / 2)) * (1 - 1e-12)
    assert phi(0.0) == 0.0 and phi(-2.0) == -phi(2.0)


def test_scalar_virtual_loop_reaches_zero_before_Tc():
    """eps_dot = -K1 eps - Phi_p(eps; T_c) from large initial values, integrated finely."""
    phi, k1 = PhiP(0.3, T_C, 6), 0.3
    h = 1e-4
    for eps0 in (0.5, 5.0, 50.0, 500.0):
        eps, t = eps0, 0.0
        while abs(eps) > 1e-9 and t < 2 * T_C:
            eps -= h * (k1 * eps + phi(eps))
            t += h
        assert t < T_C, (eps0, t)


def test_closed_loop_eps_reaches_zero_before_Tc_without_saturation_and_exact_delta_hat():
    """Ideal nominal model (factor 1), Delta_hat = Delta = tau_d, no saturation, IC3 errors."""
    plant = AuvPlant(b0=(3.0, 3.0, 2.0), rpy0=tuple(math.radians(a) for a in (40.0, -30.0, 60.0)))
    ref, ctrl = AuvReference(), AuvController(nominal_factor=1.0)
    tau_d = np.array([1.0, 2.0, 3.0, 10.0, 20.0, 30.0])
    h = 0.01
    eps_at = {}
    for k in range(int(round(T_C / h)) + 1):
        t = k * h
        yr, yp = ref.outputs(t, np.zeros(0)), plant.outputs(t, np.zeros(18))
        uc = np.concatenate([yp[0:9], yp[9:12], yp[12:18], yr[0:9], yr[9:12], yr[12:18], yr[18:24], tau_d,
                             np.zeros(12)])
        y = ctrl.outputs(t, uc)
        eps_at[k] = np.abs(y[24:30]).max()
        plant.advance(t, h, np.concatenate([y[0:6], tau_d, np.zeros(6)]))
        ctrl.advance(t, h, uc)
    assert eps_at[0] > 0.5
    assert eps_at[int(round(T_C / h))] < EPS_ZERO


# --------------------------------------------------------------------------------------------
# SO(3) / SE(3) errors (docs/seeds/auv.md §2)
# --------------------------------------------------------------------------------------------
def test_so3_log_inverts_exp_including_small_and_near_pi_angles():
    for th in (0.0, 1e-9, 1e-5, 0.3, 1.5, 2.9, 3.0, 3.1, math.pi - 1e-7):
        for _ in range(20):
            axis = rng.standard_normal(3)
            w = th * axis / np.linalg.norm(axis)
            R = so3_exp_list(*w)
            *T, t = so3_log(R)
            assert t == pytest.approx(th, abs=1e-7)
            np.testing.assert_allclose(T, w, atol=1e-7 if th > 3.0 else 1e-12)
            np.testing.assert_allclose(np.array(R).reshape(3, 3), Rotation.from_rotvec(w).as_matrix(), atol=1e-14)


def test_A_is_the_inverse_of_the_right_jacobian():
    for _ in range(100):
        T = rng.uniform(-1.5, 1.5, 3)
        th = float(np.linalg.norm(T))
        v = rng.standard_normal(3)
        np.testing.assert_allclose(apply_A(T, A_coeff(th), apply_Jr(T, Jr_coeff(th), v)), v, atol=1e-12)


def _motion(seed):
    r = np.random.default_rng(seed)
    R0, Rd0 = _rot(r.uniform(-1, 1, 3)), _rot(r.uniform(-1, 1, 3))
    w1, w2, wd1 = r.uniform(-1, 1, 3), r.uniform(-1, 1, 3), r.uniform(-0.5, 0.5, 3)
    b0, b1, b2 = r.uniform(-3, 3, 3), r.uniform(-1, 1, 3), r.uniform(-1, 1, 3)
    bd1, bd2 = r.uniform(-1, 1, 3), r.uniform(-1, 1, 3)

    def g(t):    # a general (not one-parameter-subgroup) motion of the vehicle
        return R0 @ _rot(w1 * t + 0.5 * w2 * t * t), b0 + b1 * t + b2 * t * t

    def gd(t):
        return Rd0 @ _rot(wd1 * t + 0.3 * wd1 * t * t), bd1 * t + bd2 * math.sin(t)
    return g, gd


def _body_vel(g, t, d=1e-6):
    R, b = g(t)
    Rdot = (g(t + d)[0] - g(t - d)[0]) / (2 * d)
    bdot = (g(t + d)[1] - g(t - d)[1]) / (2 * d)
    W = R.T @ Rdot
    return np.array([W[2, 1], W[0, 2], W[1, 0], *(R.T @ bdot)])


@pytest.mark.parametrize("seed", range(8))
def test_error_kinematics_e_dot_equals_G_xi_e_by_finite_difference(seed):
    g, gd = _motion(seed)
    d = 1e-5

    def errs(t):
        R, b = g(t)
        Rd, bd = gd(t)
        xid = _body_vel(gd, t)
        xiddot = (_body_vel(gd, t + 1e-4) - _body_vel(gd, t - 1e-4)) / 2e-4
        return tracking_errors(R.ravel().tolist(), b.tolist(), _body_vel(g, t).tolist(),
                               Rd.ravel().tolist(), bd.tolist(), xid.tolist(), xiddot.tolist())

    for t in (0.2, 0.9):
        e, th, Re, xi_e, psid = errs(t)
        edot_fd = (np.array(errs(t + d)[0]) - np.array(errs(t - d)[0])) / (2 * d)
        Re = np.array(Re).reshape(3, 3)
        Gxi = np.concatenate([apply_A(e[:3], A_coeff(th), xi_e[:3]), Re @ np.array(xi_e[3:])])
        np.testing.assert_allclose(edot_fd, Gxi, atol=TOL_FD)
        # Psi = xi - xi_e = Ad_{h^-1} xi_d; its derivative is psi_dot
        R, b = g(t)
        psi = lambda tt: _body_vel(g, tt) - np.array(errs(tt)[3])  # noqa: E731 - Psi(t) of the comment above, on one line
        psid_fd = (psi(t + 1e-4) - psi(t - 1e-4)) / 2e-4
        np.testing.assert_allclose(psid_fd, psid, atol=1e-4)


def test_euler_roundtrip_and_convention():
    R = euler_to_R(0.1, -0.2, 0.3)
    np.testing.assert_allclose(R, Rotation.from_euler("ZYX", [0.3, -0.2, 0.1]).as_matrix(), atol=1e-15)
    assert R_to_euler(R) == pytest.approx((0.1, -0.2, 0.3), abs=1e-14)


# --------------------------------------------------------------------------------------------
# the rigid-body model and plant (docs/seeds/auv.md §1)
# --------------------------------------------------------------------------------------------
def test_coriolis_matrix_is_skew_symmetric_and_matches_the_force_expression():
    body = RigidBody(ModelParams(), 1.0)
    undamped = RigidBody(dataclasses.replace(ModelParams(), W=0.0, B=0.0, D_omega_lin=(0.0,) * 3,
                                             D_omega_quad=(0.0,) * 3, D_nu_lin=(0.0,) * 3, D_nu_quad=(0.0,) * 3))
    for _ in range(50):
        xi = rng.standard_normal(6)
        C = body.coriolis_matrix(xi)
        assert np.abs(C + C.T).max() <= TOL_SKEW
        assert abs(xi @ C @ xi) <= 1e-12
        np.testing.assert_allclose(undamped.forces((0.0, 0.0, 1.0), xi), -C @ xi, atol=1e-12)


def test_forces_match_the_matrix_form_with_damping_and_restoring():
    p = dataclasses.replace(ModelParams(), r_B=(0.01, -0.02, -0.05))
    body = RigidBody(p, 1.2)
    for _ in range(20):
        xi = rng.standard_normal(6)
        R = _rot(rng.uniform(-2, 2, 3))
        F = -body.coriolis_matrix(xi) @ xi - body.damping_matrix(xi) @ xi - body.restoring(R.ravel())
        np.testing.assert_allclose(body.forces(R[2, :], xi), F, atol=1e-10)


def test_energy_is_conserved_without_damping_restoring_and_input():
    free = dict(W=0.0, B=0.0, D_omega_lin=(0.0,) * 3, D_omega_quad=(0.0,) * 3, D_nu_lin=(0.0,) * 3,
                D_nu_quad=(0.0,) * 3)
    plant = AuvPlant(xi0=(0.4, -0.3, 0.5, 1.0, -0.5, 0.3), **free)
    body = RigidBody(plant.p)
    E0 = body.energy(plant.xi)
    u = np.zeros(18)
    for k in range(1000):
        plant.advance(k * 0.01, 0.01, u)
    assert abs(body.energy(plant.xi) - E0) / E0 < TOL_ENERGY
    R = plant.R
    assert np.abs(R.T @ R - np.eye(3)).max() < TOL_ORTHO


def test_plant_integration_is_second_order_and_stays_on_so3():
    def final(n_sub, steps=200):
        p = AuvPlant(n_sub=n_sub, xi0=(0.5, -0.4, 0.8, 1.0, 0.2, -0.3))
        u = np.array([3.0, -2.0, 1.0, 50.0, -30.0, 20.0] + [0.0] * 12)
        for k in range(steps):
            p.advance(k * 0.01, 0.01, u)
        return np.concatenate([p._R, p._b, p._xi])
    ref = final(160)
    e10, e20 = np.abs(final(10) - ref).max(), np.abs(final(20) - ref).max()
    assert 3.0 < e10 / e20 < 5.0          # ~4: second order
    p = AuvPlant(xi0=(1.0, -2.0, 1.5, 0.5, 0.0, 0.0))
    for k in range(30000):
        p.advance(k * 0.01, 0.01, np.zeros(18))
    assert np.abs(p.R.T @ p.R - np.eye(3)).max() < TOL_ORTHO


def test_plant_outputs_layout_and_measurement_noise_feedthrough():
    p = AuvPlant(b0=(1.0, 2.0, 3.0), rpy0=(0.1, 0.2, 0.3), xi0=(0.1, 0.2, 0.3, 0.4, 0.5, 0.6))
    u = np.zeros(18)
    u[12:18] = 0.01
    y = p.outputs(0.0, u)
    s = AuvPlant.slices("output")
    np.testing.assert_allclose(y[s["R"]], euler_to_R(0.1, 0.2, 0.3).ravel(), atol=1e-15)
    np.testing.assert_allclose(y[s["b"]], [1.0, 2.0, 3.0])
    np.testing.assert_allclose(y[s["xi_meas"]] - y[s["xi"]], 0.01)
    np.testing.assert_allclose(y[s["euler"]], [0.1, 0.2, 0.3], atol=1e-14)


def test_lumped_uncertainty_is_the_disturbance_for_an_exact_model():
    R = np.tile(np.eye(3).ravel(), (3, 1))
    xi, tau_a, tau_d = rng.standard_normal((3, 6)), rng.standard_normal((3, 6)), rng.standard_normal((3, 6))
    np.testing.assert_allclose(lumped_uncertainty(R, xi, tau_a, tau_d, ModelParams(), 1.0), tau_d, atol=1e-12)
    # with the nominal model: M0 xi_dot = F0 + tau_a + Delta holds for the true xi_dot
    true, nom = RigidBody(ModelParams(), 1.0), RigidBody(ModelParams(), 1.2)
    D = lumped_uncertainty(R, xi, tau_a, tau_d, ModelParams(), 1.2)
    for k in range(3):
        xidot = (np.asarray(true.forces(R[k, 6:9], xi[k])) + tau_a[k] + tau_d[k]) / np.asarray(true.M)
        np.testing.assert_allclose(np.asarray(nom.M) * xidot, np.asarray(nom.forces(R[k, 6:9], xi[k]))
                                   + tau_a[k] + D[k], atol=1e-10)


# --------------------------------------------------------------------------------------------
# sources
# --------------------------------------------------------------------------------------------
def test_reference_velocities_are_the_left_trivialised_derivative():
    ref = AuvReference()
    s = AuvReference.slices("output")
    d = 1e-6
    for t in (0.0 + d, 3.0, 17.0):
        y, yp, ym = ref.outputs(t, None), ref.outputs(t + d, None), ref.outputs(t - d, None)
        R = y[s["R_d"]].reshape(3, 3)
        W = R.T @ (yp[s["R_d"]] - ym[s["R_d"]]).reshape(3, 3) / (2 * d)
        nu = R.T @ (yp[s["b_d"]] - ym[s["b_d"]]) / (2 * d)
        np.testing.assert_allclose(np.r_[W[2, 1], W[0, 2], W[1, 0], nu], y[s["xi_d"]], atol=1e-7)
    y = ref.outputs(10.0, None)
    np.testing.assert_allclose(y[s["b_d"]], [4 * math.sin(1.0), 4 - 4 * math.cos(1.0), 1.0])
    assert y[s["xi_d"]][3] == pytest.approx(0.4123, abs=1e-4)                      # docs/seeds/auv.md §5.2
    assert y[s["euler_d"]][1] == pytest.approx(-math.atan(0.25))


def test_disturbance_defaults_match_the_spec_formula():
    dist = AuvDisturbance()
    t = 7.3
    y = dist.outputs(t, None)[:6]
    expected = [2 * math.sin(0.2 * t), 2 * math.cos(0.2 * t), 2 * math.sin(0.3 * t), 20 * math.sin(0.1 * t) + 10,
                20 * math.cos(0.1 * t), 15 * math.sin(0.2 * t)]
    np.testing.assert_allclose(y, expected, atol=1e-12)
    pulse = AuvDisturbance(pulse=(100.0, -100.0, 100.0, 0.0, 0.0, 0.0))
    h = 0.01
    on = [k * h for k in range(1400, 1700) if pulse.outputs(k * h, None)[0] - dist.outputs(k * h, None)[0] > 50]
    assert len(on) == 50 and on[0] == pytest.approx(15.0) and on[-1] == pytest.approx(15.49)


def _noise_run(seed, n=200, target=0):
    d = AuvDisturbance(noise_std=(1.0,) * 6, seed=seed, noise_target=target)
    out = []
    for k in range(n):
        y1 = d.outputs(k * 0.01, None)
        y2 = d.outputs(k * 0.01, None)
        assert np.array_equal(y1, y2)          # outputs() draws nothing
        out.append(y1)
        d.advance(k * 0.01, 0.01, None)
    return np.array(out)


def test_noise_is_seeded_bit_identical_and_unit_variance():
    a, b, c = _noise_run(7, 4000), _noise_run(7, 4000), _noise_run(8, 4000)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    clean = np.array([AuvDisturbance().outputs(k * 0.01, None)[:6] for k in range(4000)])
    w = a[:, :6] - clean
    assert abs(w.mean()) < 0.05 and abs(w.std() - 1.0) < 0.05
    v = _noise_run(7, 100, target=1)
    np.testing.assert_allclose(v[:, 6:12], w[:100], atol=1e-12)   # same samples, on the velocity port


# --------------------------------------------------------------------------------------------
# observer, compensator, controller as blocks
# --------------------------------------------------------------------------------------------
def test_observer_estimates_a_constant_lumped_uncertainty():
    """Open loop with the exact model: Delta = tau_d; Delta_hat -> tau_d within ~2 T_o."""
    plant = AuvPlant()
    obs = AuvObserver(nominal_factor=1.0)
    tau = np.array([1.0, -1.0, 0.5, 40.0, -20.0, 10.0])
    tau_d = np.array([2.0, -3.0, 1.0, 30.0, 15.0, -25.0])
    h = 0.01
    for k in range(300):
        yp = plant.outputs(k * h, np.zeros(18))
        uo = np.concatenate([yp[0:9], yp[12:18], tau])
        dh = obs.outputs(k * h, uo)[:6]
        obs.advance(k * h, h, uo)
        plant.advance(k * h, h, np.concatenate([tau, tau_d, np.zeros(6)]))
    np.testing.assert_allclose(dh, tau_d, rtol=0.02, atol=0.05)


def test_compensator_returns_to_zero_within_its_predefined_time():
    comp = AuvCompensator()
    comp._lam = [0.5, -0.3, 0.2, 2.0, -1.5, 1.0]
    h = 0.01
    for k in range(int(2.0 / h)):
        comp.advance(k * h, h, np.zeros(6))
    assert np.abs(comp.outputs(2.0, None)[:6]).max() < 1e-3
    # driven by Delta_tau it moves with M0^-1 Delta_tau
    c2 = AuvCompensator()
    c2.advance(0.0, 0.01, np.array([0, 0, 0, 100.0, 0, 0]))
    assert c2.outputs(0.01, None)[3] == pytest.approx(0.01 * 100.0 / (1.2 * (123.8 + 62.82)))


def _controller_inputs(seed=0):
    r = np.random.default_rng(seed)
    R = _rot(r.uniform(-0.5, 0.5, 3)).ravel()
    Rd = _rot(r.uniform(-0.5, 0.5, 3)).ravel()
    return np.concatenate([R, r.uniform(-1, 1, 3), r.uniform(-0.5, 0.5, 6), Rd, r.uniform(-1, 1, 3),
                           r.uniform(-0.5, 0.5, 6), np.zeros(6), r.uniform(-5, 5, 6), r.uniform(-0.1, 0.1, 6),
                           r.uniform(-0.1, 0.1, 6)])


@pytest.mark.parametrize("method", [1, 2])
def test_swapping_only_the_transformation_block_turns_proposed_into_method(method):
    """docs/seeds/auv.md §8 item 12: the (eps, Xi, phi) block is the only difference between the methods."""
    bounds = dict(rho0_att=1.0, rhoinf_att=0.03, l_att=0.5, rho0_pos=3.0, rhoinf_pos=0.1, l_pos=0.4)
    native = AuvController(method=method, **bounds)
    swapped = AuvController(method=0, **bounds)
    swapped.transform = make_transform(dataclasses.replace(swapped.p, method=method))
    h = 0.01
    for k in range(5):
        u = _controller_inputs(k)
        np.testing.assert_array_equal(native.outputs(k * h, u), swapped.outputs(k * h, u))
        native.advance(k * h, h, u)
        swapped.advance(k * h, h, u)
    # and the proposed one differs
    assert not np.array_equal(AuvController(method=0, **bounds).outputs(0.0, u), native.outputs(0.0, u))


def test_closed_loop_error_dynamics_match_the_design_identities():
    """With the exact model and Delta_hat = Delta, lambda = 0 (docs/seeds/auv.md §4.2-4.3):
    eps_dot = -K1 eps - Phi(eps) + Xi G S  and  S_dot = -K2 S - Phi(S) - gamma G^T Xi eps."""
    h = 1e-4
    plant, ref = AuvPlant(n_sub=1), AuvReference()
    ctrl = AuvController(nominal_factor=1.0, tau_f=1e-3)
    tau_d = np.array([1.0, 2.0, 3.0, 10.0, 20.0, 30.0])
    stored = None
    checked = 0
    for k in range(1600):
        t = k * h
        yr, yp = ref.outputs(t, None), plant.outputs(t, np.zeros(18))
        uc = np.concatenate([yp[0:9], yp[9:12], yp[12:18], yr[0:9], yr[9:12], yr[12:18], yr[18:24], tau_d,
                             np.zeros(12)])
        tau, e, rho, z, eps, xi_e, alpha = ctrl._law(t, uc)
        S = np.array(xi_e) - np.array(alpha)
        if stored is not None:
            eps0, S0, ep, sp = stored
            np.testing.assert_allclose((np.array(eps) - eps0) / h, ep, atol=2e-3 * max(1.0, np.abs(ep).max()))
            np.testing.assert_allclose((S - S0) / h, sp, atol=1e-2 * max(1.0, np.abs(sp).max()))
            checked += 1
            stored = None
        if k > 200 and k % 400 == 0:
            p, phi = ctrl.p, ctrl._phi
            _, _, Xi, _, _ = ctrl.transform(t, e)
            th = float(np.linalg.norm(e[:3]))
            Re = np.array(yr[0:9]).reshape(3, 3).T @ np.array(yp[0:9]).reshape(3, 3)
            GS = np.concatenate([apply_A(e[:3], A_coeff(th), S[:3]), Re @ S[3:]])
            w = np.array(Xi) * np.array(eps)
            GtXe = np.concatenate([np.array(apply_A([-v for v in e[:3]], A_coeff(th), w[:3])), Re.T @ w[3:]])
            ep = -np.array(p.k1) * eps - np.array(phi.vec(eps)) + np.array(Xi) * GS
            sp = -np.array(p.k2) * S - np.array(phi.vec(S)) - p.gamma * GtXe
            stored = (np.array(eps), S, ep, sp)
        plant.advance(t, h, np.concatenate([tau, tau_d, np.zeros(6)]))
        ctrl.advance(t, h, uc)
    assert checked == 3


@pytest.mark.parametrize("cls", [AuvPlant, AuvReference, AuvDisturbance, AuvController, AuvObserver,
                                 AuvCompensator])
def test_state_save_restore_is_complete(cls):
    kw = {"noise_std": (1.0,) * 6} if cls is AuvDisturbance else {}
    b = cls(**kw)
    n_in = cls.n_inputs()
    us = [(_controller_inputs(k) if cls is AuvController else np.random.default_rng(k).uniform(-0.1, 0.1, n_in))
          for k in range(12)]
    if cls in (AuvObserver,):
        for u in us:
            u[0:9] = np.eye(3).ravel()
    h = 0.01
    for k in range(4):
        b.advance(k * h, h, us[k])
    snap = b.get_state()
    first = []
    for k in range(4, 12):
        first.append(b.outputs(k * h, us[k]))
        b.advance(k * h, h, us[k])
    b.set_state(snap)
    for k in range(4, 12):
        np.testing.assert_array_equal(b.outputs(k * h, us[k]), first[k - 4])
        b.advance(k * h, h, us[k])


def test_depends_on_is_exact_for_every_output():
    """An output must not change when an input it does not list changes (at the same state)."""
    for cls in (AuvPlant, AuvReference, AuvDisturbance, AuvController, AuvObserver, AuvCompensator):
        b = cls()
        si, so = cls.slices("input"), cls.slices("output")
        u0 = _controller_inputs(3) if cls is AuvController else np.random.default_rng(1).uniform(-0.1, 0.1,
                                                                                                    cls.n_inputs())
        if cls is AuvObserver:
            u0[0:9] = np.eye(3).ravel()
        b.advance(0.0, 0.01, u0)
        y0 = b.outputs(0.01, u0)
        for port in cls.OUTPUTS:
            for inp in cls.INPUTS:
                u = u0.copy()
                u[si[inp.name]] += 0.01
                changed = not np.array_equal(b.outputs(0.01, u)[so[port.name]], y0[so[port.name]])
                if changed:
                    assert inp.name in port.depends_on, f"{cls.__name__}.{port.name} reads {inp.name}"


# --------------------------------------------------------------------------------------------
# parameter validation (one test per rule, messages checked)
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("cls,kw,match", [
    (AuvController, {"method": 3}, r"method: expected 0 \(proposed\), 1 or 2, got 3"),
    (AuvController, {"beta": 0.0}, r"beta: expected a skew angle in \(0, pi/2\) rad, got 0.0"),
    (AuvController, {"variant": 1, "beta": 0.9}, r"beta: expected < atan\(T0'\(0\)\) = 0.7854 rad"),
    (AuvController, {"rho0_att": 0.01}, r"rho0_att: expected > rhoinf_att = 0.02, got 0.01"),
    (AuvController, {"p": 1.0}, r"p: expected a value in \(0, 1\), got 1.0"),
    (AuvController, {"k1": (1.0,) * 5}, r"k1: expected 6 diagonal gains, got 5"),
    (AuvController, {"m2_phi0": 0.0}, r"m2_phi0: expected a value in \(0, 1\]"),
    (AuvController, {"alpha_filter": 2}, r"alpha_filter: expected 0 \(forward Euler\) or 1"),
    (AuvController, {"nominal_factor": -1.0}, r"nominal_factor: expected a finite value > 0, got -1.0"),
    (AuvPlant, {"n_sub": 0}, r"n_sub: expected an integer >= 1, got 0"),
    (AuvPlant, {"m": 0.0}, r"m: expected finite values > 0, got 0.0"),
    (AuvPlant, {"J_b": (1.0, 1.0)}, r"J_b: expected 3 diagonal entries, got 2"),
    (AuvPlant, {"b0": (1.0, 2.0)}, r"b0: expected 3 values, got 2"),
    (AuvPlant, {"D_nu_quad": (-1.0, 0.0, 0.0)}, r"D_nu_quad: expected finite values >= 0"),
    (AuvDisturbance, {"noise_target": 2}, r"noise_target: expected 0 \(wrench\) or 1 \(velocity\), got 2"),
    (AuvDisturbance, {"pulse_stop": 1.0}, r"pulse_stop: expected >= pulse_start = 15.0, got 1.0"),
    (AuvDisturbance, {"seed": -1}, r"seed: expected an integer >= 0, got -1"),
    (AuvDisturbance, {"amplitude": (1.0,)}, r"amplitude: expected 6 values, got 1"),
    (AuvObserver, {"L": (0.0,) * 6}, r"L: expected finite values > 0"),
    (AuvObserver, {"T_o": 0.0}, r"T_o: expected finite values > 0, got 0.0"),
    (AuvCompensator, {"T_lambda": -2.0}, r"T_lambda: expected finite values > 0, got -2.0"),
    (AuvReference, {"turn_rate": 0.0}, r"expected a non-zero horizontal speed"),
])
def test_invalid_parameters_are_refused_with_a_precise_message(cls, kw, match):
    with pytest.raises(ParameterError, match=match):
        cls(**kw)


def test_the_bounds_put_attitude_on_the_first_three_errors_and_position_on_the_last_three():
    att, pos = ExpBound(1.0, 0.1, 2.0), ExpBound(5.0, 0.5, 1.0)
    assert bounds(att, pos, 0.0) == ((1.0, 1.0, 1.0, 5.0, 5.0, 5.0), (-1.8, -1.8, -1.8, -4.5, -4.5, -4.5))
    t = 0.7
    ra, rp = 0.9 * math.exp(-2.0 * t) + 0.1, 4.5 * math.exp(-t) + 0.5
    rho, _ = bounds(att, pos, t)
    assert rho == pytest.approx((ra,) * 3 + (rp,) * 3, rel=1e-15)
    # every transform reports the envelope it divides by
    assert ProposedTransform(att, pos, beta=0.3)(t, [0.0] * 6)[4] == rho
    cg, cp = CothBound(1.0, 0.5, 0.1), CothBound(1.0, 0.5, 0.5)
    assert GlobalBoundTransform(cg, cp)(t, [0.0] * 6)[4] == bounds(cg, cp, t)[0]
