"""Layer 1: the vessel blocks against their equations and analytic responses (no FMI)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from components.core.block import ParameterError
from components.vessels.kinematics import coriolis_from_mass, hmtrx, rzyx, smtrx, ssa, tzyx
from components.vessels.manoeuvring import Manoeuvring3
from components.vessels.nomoto import Nomoto1, Nomoto2
from components.vessels.otter import Otter, crossflow_drag, hoerner, otter_model, OtterParams
from components.vessels.supply import SupplyVessel

TOL_EXACT = 1e-12       # exact discretisations against their closed forms (relative)
TOL_ENERGY = 1e-9       # relative drift of the kinetic energy over the undamped run (RK4, h = 0.01 s)
TOL_STEADY = 1e-9       # m/s, steady speed against the damping's root
TOL_RK4_ORDER = 0.5     # the error ratio of h and h/2 is 16 to within this share


def _run(block, u, dt, n):
    for k in range(n):
        block.advance(k * dt, dt, np.asarray(u, dtype=float))
    return block.outputs(n * dt, u)


# ---- kinematics --------------------------------------------------------------------------------
def test_rotation_is_orthonormal_and_matches_the_elementary_rotations():
    phi, theta, psi = 0.3, -0.2, 2.1
    r = rzyx(phi, theta, psi)
    assert np.allclose(r.T @ r, np.eye(3), atol=1e-15)
    assert np.linalg.det(r) == pytest.approx(1.0)
    rz = np.array([[math.cos(psi), -math.sin(psi), 0], [math.sin(psi), math.cos(psi), 0], [0, 0, 1]])
    ry = np.array([[math.cos(theta), 0, math.sin(theta)], [0, 1, 0], [-math.sin(theta), 0, math.cos(theta)]])
    rx = np.array([[1, 0, 0], [0, math.cos(phi), -math.sin(phi)], [0, math.sin(phi), math.cos(phi)]])
    assert np.allclose(r, rz @ ry @ rx, atol=1e-15)
    # T maps body rates to Euler rates: a pure yaw rate about body z at zero roll and pitch is psi'
    assert np.allclose(tzyx(0.0, 0.0) @ [0, 0, 0.4], [0, 0, 0.4])


def test_skew_matrix_is_the_cross_product_and_h_inverts_with_minus_r():
    a, b = np.array([1.0, -2.0, 0.5]), np.array([0.3, 0.7, -1.1])
    assert np.allclose(smtrx(a) @ b, np.cross(a, b))
    r = np.array([0.2, -0.1, 0.3])
    assert np.allclose(hmtrx(r) @ hmtrx(-r), np.eye(6))


@pytest.mark.parametrize("n", [3, 6])
def test_coriolis_is_skew_symmetric(n):
    rng = np.random.default_rng(26)
    a = rng.normal(size=(n, n))
    m = a @ a.T + n * np.eye(n)
    nu = rng.normal(size=n)
    c = coriolis_from_mass(m, nu)
    assert abs(nu @ c @ nu) <= 1e-12 * np.linalg.norm(m) * nu @ nu
    if n == 6:
        assert np.allclose(c, -c.T)


def test_ssa_wraps_to_minus_pi_pi():
    assert ssa(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert ssa(-math.pi) == pytest.approx(-math.pi)
    assert ssa(0.25) == 0.25


# ---- Nomoto --------------------------------------------------------------------------------------
def test_nomoto1_step_response_is_the_analytic_one():
    T, K, d, dt, n = 20.0, 0.2, 0.1, 0.5, 120
    b = Nomoto1(T=T, K=K)
    for k in range(1, n + 1):
        b.advance((k - 1) * dt, dt, np.array([d]))
        t = k * dt
        psi, r = b.outputs(t, None)
        assert r == pytest.approx(K * d * (1 - math.exp(-t / T)), rel=TOL_EXACT)
        assert psi == pytest.approx(K * d * (t - T * (1 - math.exp(-t / T))), rel=TOL_EXACT)


def test_nomoto2_step_response_is_the_analytic_one():
    T1, T2, T3, K, d, dt = 118.0, 7.8, 18.5, 0.185, 0.05, 1.0
    b = Nomoto2(T1=T1, T2=T2, T3=T3, K=K)
    for k in range(1, 301):
        b.advance((k - 1) * dt, dt, np.array([d]))
        t = k * dt
        r = K * d * (1 - (T1 - T3) / (T1 - T2) * math.exp(-t / T1) - (T2 - T3) / (T2 - T1) * math.exp(-t / T2))
        assert b.outputs(t, None)[1] == pytest.approx(r, rel=1e-10)
    # the heading is the integral of r: psi(t) = K d [t - (T1 - T3) T1/(T1 - T2) (1 - e^{-t/T1}) - ...]
    t = 300.0
    psi = K * d * (t - (T1 - T3) * T1 / (T1 - T2) * (1 - math.exp(-t / T1))
                   - (T2 - T3) * T2 / (T2 - T1) * (1 - math.exp(-t / T2)))
    assert b.outputs(t, None)[0] == pytest.approx(psi, rel=1e-10)


def test_nomoto2_with_t3_zero_and_equal_poles_is_a_double_lag():
    b = Nomoto2(T1=5.0, T2=5.0, T3=0.0, K=1.0)
    t = 10.0
    r = _run(b, [1.0], 0.1, 100)[1]
    assert r == pytest.approx(1 - (1 + t / 5.0) * math.exp(-t / 5.0), rel=1e-10)


@pytest.mark.parametrize("cls, kw, match", [
    (Nomoto1, {"T": 0.0}, "T: expected finite values > 0"),
    (Nomoto1, {"K": float("nan")}, "K: expected a finite number"),
    (Nomoto2, {"T3": -1.0}, "T3: expected finite values >= 0"),
    (Nomoto2, {"K": 0.0, "r0": 0.1}, "r0: expected 0 when K = 0"),
])
def test_nomoto_parameters_are_validated(cls, kw, match):
    with pytest.raises(ParameterError, match=match):
        cls(**kw)


# ---- the 3-DOF manoeuvring model -------------------------------------------------------------------
def test_straight_line_steady_speed_is_the_root_of_the_damping():
    X, d11, d_uu = 100.0, 40.0, 10.0
    b = Manoeuvring3(d_uu=d_uu)
    nu = _run(b, [X, 0, 0, 0, 0], 0.05, 4000)[3:6]
    u_ss = (-d11 + math.sqrt(d11 ** 2 + 4 * d_uu * X)) / (2 * d_uu)
    assert nu[0] == pytest.approx(u_ss, abs=TOL_STEADY)
    assert abs(nu[1]) < 1e-12 and abs(nu[2]) < 1e-12


def test_steady_speed_over_ground_adds_a_following_current():
    X, V_c = 100.0, 0.4
    b = Manoeuvring3()
    y = _run(b, [X, 0, 0, V_c, 0.0], 0.1, 1500)
    u_r = (-40.0 + math.sqrt(40.0 ** 2 + 4 * 10.0 * X)) / 20.0
    assert y[3] == pytest.approx(u_r + V_c, abs=TOL_STEADY)
    # with no force the vessel drifts with a cross current at its speed, over ground
    b = Manoeuvring3()
    y = _run(b, [0, 0, 0, V_c, math.pi / 2], 0.1, 1500)
    assert y[4] == pytest.approx(V_c, abs=TOL_STEADY)
    assert y[1] == pytest.approx(V_c * 150.0, rel=0.01)


def _energy(b):
    return 0.5 * b.nu @ (b.M_RB + b.M_A) @ b.nu


def test_undamped_kinetic_energy_is_conserved():
    b = Manoeuvring3(D_lin=(0.0,) * 9, d_uu=0.0, d_vv=0.0, d_rr=0.0, x_g=0.3, Y_rdot=-5.0, N_vdot=-5.0,
                     nu0=(1.0, 0.3, 0.4))
    e0 = _energy(b)
    _run(b, [0, 0, 0, 0, 0], 0.01, 2000)
    assert abs(_energy(b) - e0) <= TOL_ENERGY * e0
    assert abs(b.nu[2] - 0.4) > 1e-3        # the motion is not trivial: C(nu) exchanges energy between DOFs


def test_damped_energy_balance_is_passive():
    b = Manoeuvring3(nu0=(1.0, 0.3, 0.4))
    dt, work, dissipated = 0.001, 0.0, 0.0
    tau = np.array([20.0, 5.0, 2.0])
    e0 = _energy(b)
    for k in range(2000):
        nu0 = b.nu.copy()
        b.advance(k * dt, dt, np.r_[tau, 0.0, 0.0])
        mid = 0.5 * (nu0 + b.nu)
        work += dt * mid @ tau
        d_n = np.array([10.0, 100.0, 10.0]) * np.abs(mid) * mid
        dissipated += dt * mid @ (b.D @ mid + d_n)
    assert _energy(b) - e0 == pytest.approx(work - dissipated, rel=1e-4)
    assert dissipated > 0


def test_rk4_converges_at_fourth_order_and_euler_is_selectable():
    def final(dt, integ="rk4"):
        b = Manoeuvring3(nu0=(1.0, 0.3, 0.4), integrator=integ)
        return _run(b, [20.0, 5.0, 2.0, 0.2, 1.0], dt, int(round(4.0 / dt)))
    exact = final(0.001)
    e1, e2 = np.abs(final(0.2) - exact).max(), np.abs(final(0.1) - exact).max()
    assert abs(math.log2(e1 / e2) - 4.0) < TOL_RK4_ORDER * 4
    assert np.abs(final(0.01, integ="euler") - exact).max() > 10 * np.abs(final(0.2) - exact).max()


@pytest.mark.parametrize("kw, match", [
    ({"integrator": "RK4"}, "integrator: expected 'rk4' or 'euler', got 'RK4'"),
    ({"n_sub": 0}, "n_sub: expected an integer >= 1"),
    ({"D_lin": (1.0, 2.0)}, "D_lin: expected 9 finite values"),
    ({"d_vv": -1.0}, "d_vv: expected finite values >= 0"),
    ({"Y_vdot": -200.0, "m": 80.0, "N_rdot": 0.0, "I_z": 1.0, "Y_rdot": 30.0, "N_vdot": 30.0},
     "M_RB \\+ M_A: expected a positive definite"),
])
def test_manoeuvring_parameters_are_validated(kw, match):
    with pytest.raises(ParameterError, match=match):
        Manoeuvring3(**kw)


# ---- supply vessel -------------------------------------------------------------------------------------
def test_supply_vessel_forces_are_the_thrust_table():
    b = SupplyVessel()
    n = np.array([100.0, -50.0, 30.0, 0.0, 120.0, -80.0])
    th = np.array([3.2] * 4 + [31.2] * 2) * np.abs(n) * n
    tau = np.array([th[4] + th[5], th[0:4].sum(), 30 * th[0] + 22 * th[1] - 22 * th[2] - 30 * th[3] - 8 * th[4] + 8 * th[5]])
    acc = b.nu_dot(np.zeros(6), np.zeros(6), n, 0.0, 0.0)
    assert np.allclose(b.M3 @ acc[[0, 1, 5]], tau, rtol=1e-12)
    assert acc[2] == acc[3] == acc[4] == 0.0


def test_supply_vessel_drifts_at_the_current_speed_with_the_thrusters_off():
    b = SupplyVessel(integrator="rk4")
    y = _run(b, np.r_[np.zeros(6), 0.5, 0.35, 0, 0, 0], 1.0, 3000)
    # at rest relative to the water: the velocity over ground (NED) is the current's
    v_ned = rzyx(0.0, 0.0, y[5])[0:2, 0:2] @ y[6:8]
    assert np.allclose(v_ned, [0.5 * math.cos(0.35), 0.5 * math.sin(0.35)], atol=1e-6)
    assert abs(y[11]) < 1e-9


def test_supply_vessel_shaft_speeds_are_limited():
    b = SupplyVessel()
    y = _run(b, np.r_[np.full(6, 1000.0), 0, 0, 0, 0, 0], 0.1, 200)
    assert np.all(y[12:] <= np.array([250.0] * 4 + [160.0] * 2) + 1e-12)


TAU_EXT = np.array([2.0e5, -1.0e5, 3.0e6])     # N, N, N.m: a steady external load (wind and drift size)


def test_supply_vessel_external_load_gives_m_inverse_tau_in_the_first_euler_step():
    b = SupplyVessel(integrator="euler")
    h = 0.02
    y = _run(b, np.r_[np.zeros(8), TAU_EXT], h, 1)
    expected = h * np.linalg.solve(b.M3, TAU_EXT)       # at rest, thrusters off: nu' = M^-1 tau_ext
    np.testing.assert_allclose(y[[6, 7, 11]], expected, rtol=1e-12, atol=0)
    assert y[8] == y[9] == y[10] == 0.0 and np.all(y[12:] == 0.0)


def test_supply_vessel_external_surge_force_gives_the_analytic_first_order_response():
    """Surge is decoupled (M and D diagonal in u): u(t) = F/D11 (1 - exp(-D11 t / M11)) from rest."""
    b = SupplyVessel(integrator="rk4")
    f = 1.5e5
    m11 = 6000.0e3 * 1.1274
    d11 = 6000.0e3 * math.sqrt(9.81 / 76.2) * 0.0358
    t = 60.0
    y = _run(b, np.r_[np.zeros(8), f, 0.0, 0.0], 0.1, 600)
    assert y[6] == pytest.approx(f / d11 * (1.0 - math.exp(-d11 * t / m11)), rel=1e-9)
    assert y[7] == 0.0 and y[11] == 0.0


def test_supply_vessel_under_a_steady_external_load_reaches_the_speed_where_damping_balances_it():
    b = SupplyVessel(integrator="rk4")
    y = _run(b, np.r_[np.zeros(8), TAU_EXT], 1.0, 3000)
    # no Coriolis in the DP model and no current: nu3 -> D^-1 tau_ext in body axes, whatever the heading
    np.testing.assert_allclose(y[[6, 7, 11]], np.linalg.solve(b.D3, TAU_EXT), rtol=1e-9)


def test_supply_vessel_without_external_load_is_bit_identical_to_an_explicit_zero():
    a, b = SupplyVessel(integrator="rk4"), SupplyVessel(integrator="rk4")
    u = np.r_[100.0, -50.0, 30.0, 0.0, 120.0, -80.0, 0.5, 0.35]
    for k in range(200):
        a.advance(k * 0.1, 0.1, np.r_[u, 0.0, -0.0, 0.0])
        b.advance(k * 0.1, 0.1, u)              # as before the input existed: no load term at all
    assert a.outputs(20.0, u).tobytes() == b.outputs(20.0, u).tobytes()
    assert SupplyVessel.OPTIONAL_INPUTS == ("tau_ext",)
    port = next(p for p in SupplyVessel.INPUTS if p.name == "tau_ext")
    assert port.size == 3 and port.units() == ("N", "N", "N.m") and port.starts() == (0.0, 0.0, 0.0)


def test_supply_vessel_rejects_a_mass_matrix_that_is_not_positive_definite():
    with pytest.raises(ParameterError, match="M_bis: expected a positive definite"):
        SupplyVessel(M_bis=(1.0, 0, 0, 0, -1.0, 0, 0, 0, 1.0))


# ---- Otter ----------------------------------------------------------------------------------------------
def test_otter_model_data():
    md = otter_model(OtterParams())
    assert md.m_tot == 80.0
    assert np.allclose(md.mass, md.mass.T)
    assert np.all(np.linalg.eigvalsh(md.mass) > 0)
    # full forward thrust of one propeller is half the 24.4 kgf bollard pull
    assert 0.01108 * md.n_max ** 2 == pytest.approx(0.5 * 24.4 * 9.81)
    assert -0.006445 * md.n_min ** 2 == pytest.approx(-0.5 * 13.6 * 9.81)
    # at rest and level, the payload's weight is balanced by the restoring force of the trim it causes
    assert md.draft == pytest.approx(80.0 / 1025.0 / (2 * 0.4 * 0.25 * 2.0))


def test_otter_cross_flow_drag_is_the_strip_sum():
    L, B, T, v, r = 2.0, 0.25, 0.2, 0.3, -0.2
    cd = hoerner(B, T)
    xs = np.linspace(-1.0, 1.0, 21)
    w = v + xs * r
    f = -0.5 * 1026.0 * T * cd * np.abs(w) * w * 0.1
    y, n = crossflow_drag(L, B, T, v, r)
    assert y == pytest.approx(f.sum(), rel=1e-12)
    assert n == pytest.approx((xs * f).sum(), rel=1e-12)
    assert hoerner(1.0, 0.5) == pytest.approx(0.8284 + (1.0 - 0.988) / (1.3081 - 0.988) * (0.7599 - 0.8284))


def test_otter_thrust_differs_forward_and_astern():
    b = Otter()
    assert np.allclose(b.thrust(np.array([100.0, -100.0])), [0.01108 * 1e4, -0.006445 * 1e4])


def test_otter_reaches_a_steady_straight_speed_in_still_water():
    b = Otter(integrator="euler")      # an equilibrium of the Euler map is one of the ODE
    y = _run(b, np.r_[80.0, 80.0, 0.0, 0.0], 0.02, 1500)
    u, theta = y[6], y[4]
    # surge balance: 2 k n^2 + the payload's weight along the trimmed body x = X_u u, with X_u set by
    # the bollard pull at full speed (the added-mass Coriolis terms vanish without rotation)
    x_u = 24.4 * 9.81 / (6 * 0.5144)
    assert u == pytest.approx((2 * 0.01108 * y[12] ** 2 - 25.0 * 9.81 * math.sin(theta)) / x_u, rel=1e-4)
    assert abs(y[5]) < 1e-9 and abs(y[1]) < 1e-9


@pytest.mark.parametrize("kw, match", [
    ({"m": -1.0}, "m: expected finite values > 0"),
    ({"r_p": (0.0, 0.0)}, "r_p: expected 3 finite values"),
    ({"integrator": 1}, "integrator: expected 'rk4' or 'euler', got 1"),
])
def test_otter_parameters_are_validated(kw, match):
    with pytest.raises(ParameterError, match=match):
        Otter(**kw)
