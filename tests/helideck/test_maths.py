"""Helideck maths against analytic oracles and invariants (docs/seeds/helideck.md §14 item 7), no master needed."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from components.core.block import BlockError, ParameterError
from components.helideck import dynamics as dyn
from components.helideck import funnel
from components.helideck.ade import HelideckAde, observer_forcing, observer_rhs_qdd
from components.helideck.controller import HelideckConventionalPpc, HelideckStbPpc
from components.helideck.landing import HelideckLandingLoad
from components.helideck.plant import HelideckPlant, HelideckPlantParams

IX, IY, IZ = 10.59, 10.59, 19.85
FD_REL_TOL = 1e-6          # finite-difference check of z1' = P e' - Q
SKEW_TOL = 1e-13           # M' - 2C skew-symmetry (relative to max |M'|)
DC_GAIN_TOL = 1e-9
PROJ_STEP_TOL = 1e-4      # discrete-step overshoot of the projection bound
OBSERVER_REL_TOL = 1e-8    # filtered observer vs q'' form (docs/seeds/helideck.md §14 item 7)
LANDING_STEADY = 4900.0    # N
LANDING_PEAK = 6170.0      # N, spec "peak ~ 6170" (reference 6162)
LANDING_PEAK_TOL = 0.01    # relative


# ---- error transformation (docs/seeds/helideck.md §4) -------------------------------------------------------------
def _trajectory(t):
    """A smooth error and saturation-filter trajectory with the filter relation xi1' = w xi2."""
    w = 1.0
    e = 0.02 * math.sin(1.3 * t) + 0.01 * math.cos(0.4 * t)
    de = 0.026 * math.cos(1.3 * t) - 0.004 * math.sin(0.4 * t)
    xi1a = 3.0 + math.sin(0.7 * t)
    xi2a = 0.7 * math.cos(0.7 * t) / w
    xi1b = 5.0 + 2.0 * math.cos(0.3 * t)
    xi2b = -0.6 * math.sin(0.3 * t) / w
    return e, de, xi1a, xi2a, xi1b, xi2b


@pytest.mark.parametrize("zero_preserving", [False, True])
def test_z1_rate_matches_finite_difference(zero_preserving):
    args = dict(rho_l0=0.05, rho_linf=0.005, mu_l=0.5, rho_u0=0.06, rho_uinf=0.004, mu_u=0.7, k_xi=1e-2, omega=1.0)

    def z1_at(t):
        e, de, a1, a2, b1, b2 = _trajectory(t)
        rl, ru, drl, dru = funnel.boundaries(t, args["rho_l0"], args["rho_linf"], args["mu_l"], args["rho_u0"],
                                             args["rho_uinf"], args["mu_u"], args["k_xi"], args["omega"], a1, a2, b1, b2)
        z1, P, Q = funnel.transform(e, rl, ru, drl, dru, zero_preserving)
        return z1, P * de - Q

    h = 1e-5
    for t in (0.1, 1.0, 2.7, 6.0):
        fd = (z1_at(t + h)[0] - z1_at(t - h)[0]) / (2 * h)
        an = z1_at(t)[1]
        assert abs(fd - an) <= FD_REL_TOL * max(1.0, abs(an))


def test_zero_preserving_transform_is_zero_at_zero_error():
    z1, _, _ = funnel.transform(0.0, -0.3, 0.05, 0.0, 0.0, zero_preserving=True)
    assert z1 == pytest.approx(0.0, abs=1e-15)
    z1_paper, _, _ = funnel.transform(0.0, -0.3, 0.05, 0.0, 0.0, zero_preserving=False)
    assert abs(z1_paper) > 0.1  # (10) puts z1 = 0 at the funnel midpoint instead


def test_controller_funnel_matches_pure_functions():
    ctrl = HelideckStbPpc()
    q = np.array([0.3, 0.02, -0.01])
    u = np.concatenate([q, [0.1, 0.0, 0.0], np.zeros(6)])
    y = ctrl.outputs(0.0, u)
    sl = HelideckStbPpc.slices("output")
    p = ctrl.p
    for i in range(3):
        xi1b = ctrl._initial_state(0.0, q.tolist(), [0.1, 0.0, 0.0])[4 * i + 2]
        rl, ru, drl, dru = funnel.boundaries(0.0, p.rho_l0[i], p.rho_linf[i], p.mu_l[i], p.rho_u0[i], p.rho_uinf[i],
                                             p.mu_u[i], p.k_xi[i], p.omega_xi[i], 0.0, 0.0, xi1b, 0.0)
        z1, P, Q = funnel.transform(q[i], rl, ru, drl, dru, True)
        assert y[sl["rho_l"]][i] == pytest.approx(rl, rel=1e-14)
        assert y[sl["rho_u"]][i] == pytest.approx(ru, rel=1e-14)
        assert y[sl["z1"]][i] == pytest.approx(z1, rel=1e-12, abs=1e-14)
        assert y[sl["chi"]][i] == pytest.approx((Q - p.k1[i] * z1) / P, rel=1e-12, abs=1e-14)


# ---- plant model (docs/seeds/helideck.md §1) ----------------------------------------------------------------------
def _M(phi, theta, rigid=False):
    m22, m23, m33 = dyn.inertia(phi, theta, IX, IY, IZ, rigid)
    return np.array([[m22, m23], [m23, m33]])


@pytest.mark.parametrize("rigid", [False, True])
def test_inertia_partials_match_finite_difference(rigid):
    rng = np.random.default_rng(3)
    h = 1e-6
    for _ in range(5):
        ph, th = rng.uniform(-0.8, 0.8, 2)
        A11, A12, A22, B11, B12, B22 = dyn.inertia_partials(ph, th, IX, IY, IZ, rigid)
        dphi = (_M(ph + h, th, rigid) - _M(ph - h, th, rigid)) / (2 * h)
        dth = (_M(ph, th + h, rigid) - _M(ph, th - h, rigid)) / (2 * h)
        np.testing.assert_allclose([[A11, A12], [A12, A22]], dphi, atol=1e-7)
        np.testing.assert_allclose([[B11, B12], [B12, B22]], dth, atol=1e-7)


@pytest.mark.parametrize("rigid", [False, True])
def test_mdot_minus_2c_is_skew_symmetric_with_christoffel(rigid):
    rng = np.random.default_rng(7)
    for _ in range(10):
        ph, th = rng.uniform(-0.8, 0.8, 2)
        dph, dth = rng.uniform(-2.0, 2.0, 2)
        # M' from the analytic partials (checked against finite differences above).
        A11, A12, A22, B11, B12, B22 = dyn.inertia_partials(ph, th, IX, IY, IZ, rigid)
        mdot = np.array([[A11, A12], [A12, A22]]) * dph + np.array([[B11, B12], [B12, B22]]) * dth
        c22, c23, c32, c33 = dyn.coriolis(ph, th, dph, dth, IX, IY, IZ, rigid)
        S = mdot - 2.0 * np.array([[c22, c23], [c32, c33]])
        assert np.max(np.abs(S + S.T)) < SKEW_TOL * max(1.0, np.max(np.abs(mdot)))


def test_printed_coriolis_is_not_skew_compatible():
    """The paper's printed C (symmetric, diagonal = M') violates the property its proof uses (docs/seeds/helideck.md §1.1)."""
    ph, th, dph, dth = 0.4, -0.3, 1.0, 0.5
    h = 1e-6
    mdot = (_M(ph + h * dph, th + h * dth) - _M(ph - h * dph, th - h * dth)) / (2 * h)
    c22, c23, c32, c33 = dyn.coriolis(ph, th, dph, dth, IX, IY, IZ, paper_c=True)
    S = mdot - 2.0 * np.array([[c22, c23], [c32, c33]])
    assert np.max(np.abs(S + S.T)) > 1e-2


def test_plant_conserves_kinetic_energy_without_gravity_and_input():
    plant = HelideckPlant(g=0.0, q0=(0.0, 0.3, -0.2), qdot0=(0.1, 0.8, -0.6))

    def energy():
        z, ph, th, dz, dph, dth = plant.x
        v = np.array([dph, dth])
        return 0.5 * 300.0 * dz * dz + 0.5 * v @ _M(ph, th) @ v

    e0 = energy()
    u = np.zeros(7)
    for k in range(2000):
        plant.advance(k * 1e-3, 1e-3, u)
    assert energy() == pytest.approx(e0, rel=1e-9)


def test_plant_free_fall_is_downward_and_static_force_holds():
    plant = HelideckPlant(q0=(0.0, 0.0, 0.0))
    for k in range(1000):
        plant.advance(k * 1e-3, 1e-3, np.zeros(7))
    assert plant.x[0] == pytest.approx(0.5 * 9.8 * 1.0 ** 2, rel=1e-12)   # z down: weight pushes +z
    plant = HelideckPlant(q0=(0.0, 0.0, 0.0), perturbation=0.1)
    u = np.array([-1.1 * 300.0 * 9.8 - 4900.0, 0.0, 0.0, 0.0, 0.0, 0.0, 4900.0])
    for k in range(1000):
        plant.advance(k * 1e-3, 1e-3, u)
    assert abs(plant.x[0]) < 1e-12 and abs(plant.x[3]) < 1e-12


def test_plant_f_output_and_parameter_messages():
    plant = HelideckPlant()
    y = plant.outputs(0.0, np.array([0, 0, 0, 10.0, 1.0, 2.0, 4900.0]))
    np.testing.assert_array_equal(y[HelideckPlant.slices("output")["f"]], [4910.0, 1.0, 2.0])
    with pytest.raises(ParameterError, match="m_p: expected a finite value > 0"):
        HelideckPlant(m_p=0.0)
    with pytest.raises(ParameterError, match="perturbation: expected a finite value > -1"):
        HelideckPlant(perturbation=-1.0)
    with pytest.raises(ParameterError, match="gravity_sign: expected -1 or"):
        HelideckPlant(gravity_sign=0.5)
    with pytest.raises(ParameterError, match="q0: expected 3 finite values"):
        HelideckPlant(q0=(0.0, 0.0))


# ---- saturation-triggered filter, smoothstep, projection (docs/seeds/helideck.md §§3, 6, 7) ----------------------
@pytest.mark.parametrize("literal", [False, True])
def test_xi_filter_has_unit_dc_gain(literal):
    w, zeta, u = 1.0, 1.1, 7.5
    # Steady state of the linear filter: xi2 = 0 and -w xi1 + w u = 0.
    A = np.array([[0.0, w], [-w, -(zeta if literal else 2 * zeta) * w]])
    B = np.array([0.0, w])
    xs = np.linalg.solve(A, -B * u)
    assert xs[0] / u == pytest.approx(1.0, abs=DC_GAIN_TOL)
    d1, d2 = funnel.xi_filter_rhs(xs[0], xs[1], u, w, zeta, literal)
    assert abs(d1) < 1e-12 and abs(d2) < 1e-12


def test_smoothstep_properties():
    ka, kb = 0.01, 0.1
    assert funnel.smoothstep(ka, ka, kb) == 0.0
    assert funnel.smoothstep(kb, ka, kb) == 1.0
    assert funnel.smoothstep_deriv(ka, ka, kb) == 0.0 and funnel.smoothstep_deriv(kb, ka, kb) == 0.0
    s = np.linspace(ka, kb, 2001)
    h = np.array([funnel.smoothstep(v, ka, kb) for v in s])
    assert np.all(np.diff(h) >= 0)                                   # monotone
    dh = np.array([funnel.smoothstep_deriv(v, ka, kb) for v in s])
    np.testing.assert_allclose(np.gradient(h, s)[5:-5], dh[5:-5], rtol=1e-3, atol=1e-6)   # C1
    eps = 1e-9                                                       # derivative continuous at the ends
    assert funnel.smoothstep_deriv(ka + eps, ka, kb) < 1e-6 and funnel.smoothstep_deriv(kb - eps, ka, kb) < 1e-6


def test_projection_keeps_the_bound_and_has_the_lyapunov_property():
    rng = np.random.default_rng(11)
    tmax, eps = 5.0, 0.1
    theta = np.zeros(4)
    y = np.array([3.0, -1.0, 2.0, 0.5])
    for _ in range(20000):  # keep pushing outward (explicit Euler: the bound holds up to O(step))
        theta = theta + 1e-2 * funnel.proj(y + rng.normal(size=4), theta, tmax, eps)
        assert np.linalg.norm(theta) <= tmax * (1 + PROJ_STEP_TOL)
    for _ in range(200):
        th = rng.normal(size=4) * 3
        ys = rng.normal(size=4) * 2
        star = rng.normal(size=4)
        star *= rng.uniform(0, tmax / math.sqrt(1 + eps)) / np.linalg.norm(star)
        assert (th - star) @ (funnel.proj(ys, th, tmax, eps) - ys) <= 1e-12
    g = 0.0
    for _ in range(20000):
        g += 1e-2 * funnel.proj_scalar(3.0, g, tmax, eps)
    assert 0.0 <= g <= tmax


def test_ade_projection_bounds_theta():
    ade = HelideckAde(theta_max=2.0, freeze_on_sat=False)
    u = np.zeros(15)
    u[3:6] = [0.5, 0.2, 0.1]
    u[6] = -5000.0          # big observer input
    u[12:15] = [1.0, 1.0, 1.0]
    for k in range(20000):
        ade.advance(k * 1e-3, 1e-3, u)
    th = np.array(ade.theta).reshape(3, 4)
    assert np.all(np.linalg.norm(th, axis=1) <= 2.0 * (1 + 1e-6))


# ---- observer forms (docs/seeds/helideck.md §9) -------------------------------------------------------------------
def test_filtered_observer_equals_qddot_form():
    p = HelideckAde().p
    om = list(p.omega)
    L = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0]  # paper-like L with a mixing row

    def traj(t):
        q = np.array([0.2 * math.sin(0.9 * t), 0.3 * math.sin(1.7 * t + 0.2), 0.25 * math.cos(1.1 * t)])
        qd = np.array([0.18 * math.cos(0.9 * t), 0.51 * math.cos(1.7 * t + 0.2), -0.275 * math.sin(1.1 * t)])
        qdd = np.array([-0.162 * math.sin(0.9 * t), -0.867 * math.sin(1.7 * t + 0.2), -0.3025 * math.cos(1.1 * t)])
        tau = np.array([-2940.0 + 50 * math.sin(t), 3.0 * math.cos(2 * t), -2.0 * math.sin(0.5 * t)])
        return q, qd, qdd, tau

    def lmq(t):
        return np.array(observer_forcing(*traj(t)[:2], traj(t)[3], p, om, L)[1])

    def rhs_f(t, xi):
        q, qd, _, tau = traj(t)
        b, _ = observer_forcing(q, qd, tau, p, om, L)
        return np.array(om) * xi + np.array(b)

    def rhs_q(t, xh):
        q, qd, qdd, tau = traj(t)
        return observer_rhs_qdd(xh, q, qd, qdd, tau, p, om, L)

    h, n = 1e-3, 5000
    xi = -lmq(0.0)
    xh = np.zeros(4)
    for k in range(n):
        t = k * h
        for f, name in ((rhs_f, "xi"), (rhs_q, "xh")):
            x = xi if name == "xi" else xh
            k1 = f(t, x)
            k2 = f(t + h / 2, x + h / 2 * k1)
            k3 = f(t + h / 2, x + h / 2 * k2)
            k4 = f(t + h, x + h * k3)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            if name == "xi":
                xi = x
            else:
                xh = x
    xh_filtered = xi + lmq(n * h)
    assert np.max(np.abs(xh_filtered - xh)) <= OBSERVER_REL_TOL * np.max(np.abs(xh))


# ---- landing load (docs/seeds/helideck.md §10) --------------------------------------------------------------------
def _landing_run(stop, **kw):
    b = HelideckLandingLoad(**kw)
    d = []
    for k in range(int(round(stop / 1e-3))):
        d.append(b.outputs(k * 1e-3, None)[0])
        b.advance(k * 1e-3, 1e-3, None)
    return np.array(d)


def test_landing_load_steady_and_peak():
    d = _landing_run(40.0, event_times=(6.0, 1e3, 1e3, 1e3), event_signs=(1.0, 0.0, 0.0, 0.0))
    assert np.all(d[:6000] == 0.0)
    assert d[-1] == pytest.approx(LANDING_STEADY, rel=1e-4)
    assert d.max() == pytest.approx(LANDING_PEAK, rel=LANDING_PEAK_TOL)
    # Oracle: step-response overshoot of 1/(0.4 s^2 + 0.5 s + 1), slightly reduced by the tanh ramp.
    zeta = 0.5 / (2 * math.sqrt(0.4))
    step_peak = LANDING_STEADY * (1 + math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2)))
    assert 0.995 * step_peak < d.max() < step_peak


def test_landing_take_off_returns_to_zero():
    d = _landing_run(90.0, event_times=(6.0, 50.0, 100.0, 150.0), event_signs=(1.0, -1.0, 0.0, 0.0))
    assert d[45000] == pytest.approx(LANDING_STEADY, rel=1e-4)
    assert abs(d[-1]) < 1e-3 * LANDING_STEADY


def test_landing_parameter_messages():
    with pytest.raises(ParameterError, match="event_signs: expected -1, 0 or"):
        HelideckLandingLoad(event_signs=(1.0, 2.0, 0.0, 0.0))
    with pytest.raises(ParameterError, match="event_times/event_signs: expected 4 values"):
        HelideckLandingLoad(event_times=(6.0,))
    with pytest.raises(ParameterError, match="a2: expected a finite value > 0"):
        HelideckLandingLoad(a2=0.0)


# ---- controller behaviour in isolation ----------------------------------------------------------
def _ctrl_u(q, qdot=(0.0, 0.0, 0.0), f_hat=(0.0, 0.0, 0.0), dtau=(0.0, 0.0, 0.0)):
    return np.array(list(q) + list(qdot) + list(f_hat) + list(dtau), dtype=float)


def test_admissibility_relax_puts_e0_inside_with_margin():
    ctrl = HelideckStbPpc()
    sl = HelideckStbPpc.slices("output")
    y = ctrl.outputs(0.0, _ctrl_u((1.0, 0.5, 0.5)))
    assert y[sl["rho_u"]][1] == pytest.approx(0.5 / 0.9, rel=1e-12)
    assert y[sl["rho_u"]][0] == pytest.approx(2.01)           # heave admissible as is
    assert y[sl["rho_l"]][1] == pytest.approx(-0.05)          # only the violated side relaxes
    assert ctrl.pending                                       # outputs() did not commit
    ctrl.advance(0.0, 1e-3, _ctrl_u((1.0, 0.5, 0.5)))
    assert not ctrl.pending and ctrl.x[6] > 0 and ctrl.x[4] == 0.0


def test_saturation_relaxes_only_the_driven_side():
    """Negative saturation (tau_c < tau_min, dtau > 0) relaxes rho_u only, with unit DC gain to k_xi*cap."""
    ctrl = HelideckStbPpc(funnel_guard=False, admissibility_relax=False)
    sl = HelideckStbPpc.slices("output")
    u = _ctrl_u((0.0, 0.0, 0.0), dtau=(500.0, -10.0, 0.0))
    h = 1e-2   # the filter's slow pole is 0.64 1/s: 40 s to settle; RK4 is accurate at this step
    for k in range(4000):
        ctrl.advance(k * h, h, u)
    y = ctrl.outputs(40.0, u)
    np.testing.assert_allclose(y[sl["relax_u"]], [1e-4 * 500.0, 0.0, 0.0], rtol=1e-6, atol=1e-15)
    np.testing.assert_allclose(y[sl["relax_l"]], [0.0, 1e-3 * 10.0, 0.0], rtol=1e-6, atol=1e-15)
    u = _ctrl_u((0.0, 0.0, 0.0), dtau=(5000.0, 0.0, 0.0))   # capped at 1800 N
    ctrl.reset()
    for k in range(4000):
        ctrl.advance(k * h, h, u)
    assert ctrl.outputs(40.0, u)[sl["relax_u"]][0] == pytest.approx(1e-4 * 1800.0, rel=1e-6)


def test_funnel_guard_keeps_the_error_admissible():
    ctrl = HelideckStbPpc()
    sl = HelideckStbPpc.slices("output")
    ctrl.advance(0.0, 1e-3, _ctrl_u((0.0, 0.0, 0.0)))
    y = ctrl.outputs(1e-3, _ctrl_u((3.0, 0.0, 0.0)))     # far outside rho_u ~ 2.01
    s = (3.0 - y[sl["rho_l"]][0]) / (y[sl["rho_u"]][0] - y[sl["rho_l"]][0])
    assert s == pytest.approx(0.98, rel=1e-12)
    assert y[sl["n_guard"]][0] == 1.0 and ctrl.n_guard == 0
    ctrl.advance(1e-3, 1e-3, _ctrl_u((3.0, 0.0, 0.0)))
    assert ctrl.n_guard == 1


def test_conventional_ppc_is_singular_outside_its_funnel():
    ctrl = HelideckConventionalPpc()
    y = ctrl.outputs(0.0, _ctrl_u((1.0, 0.5, 0.5)))           # widened roll/pitch funnels admit e(0)
    assert np.all(np.isfinite(y))
    with pytest.raises(BlockError, match="conventional PPC singular at t = 0 s: the heave error e_1 = 2.5 left"):
        ctrl.outputs(0.0, _ctrl_u((2.5, 0.0, 0.0)))
    assert np.all(y[HelideckConventionalPpc.slices("output")["kappa"]] == 0.0)


def test_controller_parameter_messages():
    with pytest.raises(ParameterError, match="k_xi: expected 3 values > 0 with funnel_guard"):
        HelideckStbPpc(k_xi=(0.0, 1e-3, 1e-3))
    with pytest.raises(ParameterError, match="kappa_a, kappa_b: expected 0 <= kappa_a < kappa_b"):
        HelideckStbPpc(kappa_a=0.2)
    with pytest.raises(ParameterError, match="rho_l0/rho_u0: expected rho_0 >= rho_inf"):
        HelideckStbPpc(rho_u0=(0.001, 0.05, 0.05))
    with pytest.raises(ParameterError, match="k1: expected 3 values > 0"):
        HelideckConventionalPpc(k1=(0.0, 1.0, 1.0))
    with pytest.raises(ParameterError, match="guard_lo, guard_target, guard_hi"):
        HelideckStbPpc(guard_target=0.001)


def test_ade_parameter_messages():
    with pytest.raises(ParameterError, match="omega: expected 4 finite negative values"):
        HelideckAde(omega=(1.0, 1.0, 1.0, 1.0))
    with pytest.raises(ParameterError, match="L: expected 12 finite values"):
        HelideckAde(L=(1.0, 0.0, 0.0))


# ---- auxiliary dynamic system integration (docs/seeds/helideck.md §6) ---------------------------------------------
ADS_REL_TOL = 1e-3


def test_ads_exponential_step_follows_the_stiff_ode_and_rk4_does_not():
    """Under a constant saturation excess the exact ADS keeps ||kappa|| inside (kappa_a, kappa_b)
    (the radial term (|z2^T dtau| + dtau^T dtau/2)/||kappa||^2 is ~1e9 1/s near kappa_b); the
    implicit exponential step follows a stiff reference solution, RK4 at 1 ms does not."""
    from scipy.integrate import solve_ivp

    dtau = np.array([0.0, 300.0, -120.0])
    u = _ctrl_u((0.0, 0.0, 0.0), dtau=dtau)
    h, n = 1e-3, 60
    runs = {}
    for integ in (0, 1):
        c = HelideckStbPpc(ads_integrator=integ, funnel_guard=False, admissibility_relax=False)
        ks = []
        for k in range(n):
            c.advance(k * h, h, u)
            ks.append(c.x[12:15])
        runs[integ] = np.array(ks)
    c = HelideckStbPpc(funnel_guard=False, admissibility_relax=False)
    p = c.p
    z2 = c.outputs(0.0, u)[HelideckStbPpc.slices("output")["z2"]]

    def rhs(t, y):
        kap, gs, ds = y[:3], y[3], y[4]
        nk = np.linalg.norm(kap)
        ztd = abs(z2 @ dtau) + 0.5 * dtau @ dtau
        extra = 0.0 if nk <= p.kappa_a else funnel.smoothstep(nk, p.kappa_a, p.kappa_b) * ztd / nk ** 2
        cs = gs * gs / (gs * nk + max(ds, p.delta_s_min))
        dk = -(np.array(p.k_kappa) + extra + cs) * kap + dtau
        return np.concatenate([dk, [p.lambda_s1 * funnel.proj_scalar(nk, gs, p.gamma_s_max), -p.lambda_s2 * ds]])

    ref = solve_ivp(rhs, (0.0, n * h), np.array([0, 0, 0, p.gamma_s0, p.delta_s0], float), method="Radau",
                    t_eval=h * np.arange(1, n + 1), rtol=1e-10, atol=1e-14)
    kref = ref.y[:3].T
    nref = np.linalg.norm(kref, axis=1)
    assert np.all(nref[5:] > p.kappa_a) and np.all(nref < p.kappa_b)
    np.testing.assert_allclose(runs[1][10:], kref[10:], rtol=ADS_REL_TOL, atol=ADS_REL_TOL * p.kappa_a)
    assert np.max(np.linalg.norm(runs[0], axis=1)) > 10 * p.kappa_b      # the RK4 artefact of docs/seeds/helideck.md §14


def test_the_plant_and_the_nominal_model_share_one_constants_table():
    """Table 1 is written once (dynamics.NominalModelParams): the plant's parameters extend it, so
    an unperturbed plant and the controllers' nominal model start from the same numbers."""
    assert issubclass(HelideckPlantParams, dyn.NominalModelParams)
    table = {f.name: f.default for f in dataclasses.fields(dyn.NominalModelParams)}
    plant = {f.name: f.default for f in dataclasses.fields(HelideckPlantParams)}
    assert {k: plant[k] for k in table} == table
    assert (table["m_p"], table["I_x"], table["I_y"], table["I_z"], table["g"]) == (300.0, 10.59, 10.59, 19.85, 9.8)
    with pytest.raises(ParameterError, match=r"I_z: expected a finite value > 0, got -1\.0"):
        HelideckPlantParams(I_z=-1.0)        # the table's own checks run for the plant too
    with pytest.raises(ParameterError, match=r"perturbation: expected a finite value > -1"):
        HelideckPlantParams(perturbation=-1.0)
