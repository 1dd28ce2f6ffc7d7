"""Thrusters and QP thrust allocation against analytic responses and an independent optimiser (issue 26)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize

from components.actuators.allocation import AllocationProblem, AllocationQp, AllocationQpParams
from components.actuators.thruster import AzimuthThruster, Thruster, ThrusterBank, rate_limited_lag
from components.core.block import ParameterError

EXACT = 1e-12
SUPPLY = dict(kind=(1.0, 1.0, 2.0, 2.0, 1.0, 0.0), l_x=(30.0, 25.0, -30.0, -30.0, 0.0, 0.0),
              l_y=(0.0, 0.0, -5.0, 5.0, 0.0, 0.0), alpha=(math.pi / 2, math.pi / 2, 0.0, 0.0, 0.0, 0.0),
              f_min=(-1e5, -1e5, 0.0, 0.0, -5e4, 0.0), f_max=(1e5, 1e5, 3e5, 3e5, 2e5, 0.0),
              weight=(1.0, 1.0, 1.0, 1.0, 2.0, 1.0))


def _shaft_analytic(t, r, T, rate):
    """Step 0 -> r of T n' = r - n with |n'| <= rate: linear up to |r - n| = T rate, then exponential."""
    t1 = (abs(r) - T * rate) / rate
    s = math.copysign(1.0, r)
    return np.where(t <= t1, s * rate * t, r - s * T * rate * np.exp(-(t - t1) / T))


@pytest.mark.parametrize("dt", [0.01, 0.1, 0.37])
def test_shaft_step_response_is_the_rate_limited_lag_exactly_at_any_step(dt):
    b = Thruster(K=2.0, T_n=1.0, n_max=20.0, n_dot_max=2.0)
    t = np.arange(0.0, 12.0, dt)
    n = np.array([b.step(tk, dt, np.array([10.0]))[0] for tk in t])
    np.testing.assert_allclose(n, _shaft_analytic(t, 10.0, 1.0, 2.0), rtol=0, atol=1e-12)
    # slope at the rate limit in the linear phase, thrust K n|n|
    assert np.diff(n[t < 3.0]) == pytest.approx(2.0 * dt, abs=1e-12)
    y = b.outputs(0.0, np.array([0.0]))
    assert y[1] == pytest.approx(2.0 * y[0] * abs(y[0]), rel=EXACT)


def test_shaft_magnitude_limit_and_reverse_thrust():
    b = Thruster(K=3.0, T_n=0.5, n_max=15.0, n_dot_max=100.0)
    for k in range(400):
        y = b.step(0.05 * k, 0.05, np.array([-100.0]))
    assert y[0] == pytest.approx(-15.0, abs=1e-9) and y[1] == pytest.approx(-3.0 * 225.0, rel=1e-9)
    assert rate_limited_lag(1.0, 3.0, 0.0, 1.0, 0.5) == 1.5 and rate_limited_lag(1.0, 3.0, 0.0, 10.0, 0.5) == 3.0


def test_fixed_thruster_load_from_its_position_and_direction():
    b = Thruster(K=1.0, alpha=math.pi / 2, l_x=30.0, l_y=2.0, n0=10.0)
    y = b.outputs(0.0, np.array([10.0]))
    assert y[2:] == pytest.approx([0.0, 100.0, 3000.0], abs=1e-9)   # tunnel: Y = F, N = l_x F


def test_azimuth_turns_at_its_rate_limit_the_short_way():
    b = AzimuthThruster(T_alpha=0.0, alpha_dot_max=math.radians(10.0), alpha0=math.radians(170.0), n0=4.0, K=1.0)
    dt = 0.1
    angles = [b.step(k * dt, dt, np.array([4.0, math.radians(-170.0)]))[2] for k in range(25)]
    # 20 deg through 180 deg at 10 deg/s: 2 s, then it stays
    got = np.degrees(np.unwrap(angles))
    np.testing.assert_allclose(got[:21], 170.0 + np.arange(21), atol=1e-9)
    assert got[-1] == pytest.approx(190.0, abs=1e-9)
    y = b.outputs(0.0, np.array([4.0, 0.0]))
    a = y[2]
    assert y[3:] == pytest.approx([16.0 * math.cos(a), 16.0 * math.sin(a), 0.0], abs=1e-9)


def _problem(**over):
    return AllocationProblem(AllocationQpParams(**{**SUPPLY, **over}))


def test_allocation_reproduces_a_feasible_tau_exactly_and_is_the_weighted_minimum_norm():
    prob = _problem()
    tau = np.array([5e4, 2e4, -3e5])
    z, exact = prob.solve(tau)
    assert exact
    np.testing.assert_allclose(prob.B @ z, tau, rtol=0, atol=1e-9 * np.abs(tau).max())
    Winv = np.diag(1.0 / prob.W)
    z_star = Winv @ prob.B.T @ np.linalg.solve(prob.B @ Winv @ prob.B.T, tau)   # no limit active here
    np.testing.assert_allclose(z, z_star, rtol=1e-9, atol=1e-6)
    b = AllocationQp(**SUPPLY)
    y = b.outputs(0.0, tau)
    assert y[18:21] == pytest.approx(tau, rel=1e-9) and y[21] == 1.0


def _independent(prob, tau, slack_weight=None):
    """The same QP by scipy's trust-constr (an interior-point method, independent of DAQP's dual
    active set) in units of 1e5 N; with a slack weight q, the slack s = B z - tau is eliminated
    into the cost: + q/2 |B z - tau|^2."""
    from scipy.optimize import Bounds, LinearConstraint

    sc = 1e5
    t = tau / sc
    W, B = prob.W, prob.B
    cons = [LinearConstraint(prob.G, -np.inf, prob.g / sc)] if prob.G.shape[0] else []
    q = 0.0 if slack_weight is None else slack_weight
    if slack_weight is None:
        cons.append(LinearConstraint(B, t, t))
    H = np.diag(W) + q * B.T @ B
    r = minimize(lambda x: 0.5 * x @ (W * x) + 0.5 * q * (B @ x - t) @ (B @ x - t), np.zeros(prob.n),
                 jac=lambda x: W * x + q * B.T @ (B @ x - t), hess=lambda x: H, method="trust-constr",
                 bounds=Bounds(prob.lo / sc, prob.hi / sc), constraints=cons,
                 options={"gtol": 1e-12, "xtol": 1e-14, "maxiter": 5000})
    assert r.status in (1, 2), r.message
    return r.x * sc


def test_with_limits_active_the_allocation_is_the_independent_optimum_and_satisfies_kkt():
    prob = _problem()
    tau = np.array([1e5, 2e5, 6e6])          # the bow tunnels saturate at 1e5 N; still feasible
    z, exact = prob.solve(tau)
    assert exact
    np.testing.assert_allclose(prob.B @ z, tau, rtol=1e-10)
    active_bounds = np.isclose(z, prob.hi, rtol=1e-9) | np.isclose(z, prob.lo, rtol=1e-9)
    assert active_bounds[:2].all()
    ref = _independent(prob, tau)
    np.testing.assert_allclose(z, ref, rtol=1e-4, atol=1.0)
    assert z @ (prob.W * z) <= ref @ (prob.W * ref) * (1 + 1e-9)
    # KKT: W z = B' lambda - sum mu_i a_i over the active inequalities, with mu >= 0
    rows = [np.eye(prob.n)[i] * (1.0 if z[i] >= prob.hi[i] * (1 - 1e-9) else -1.0)
            for i in np.flatnonzero(active_bounds)]
    rows += [prob.G[j] for j in np.flatnonzero(prob.G @ z >= prob.g * (1 - 1e-9))]
    Aact = np.array(rows).reshape(-1, prob.n)
    M = np.hstack([prob.B.T, -Aact.T])
    sol, *_ = np.linalg.lstsq(M, prob.W * z, rcond=None)
    assert np.linalg.norm(M @ sol - prob.W * z) <= 1e-8 * np.linalg.norm(prob.W * z)
    assert np.all(sol[3:] >= -1e-9 * np.abs(sol).max())


def test_an_unreachable_tau_falls_back_to_the_least_squares_optimum_and_says_so():
    prob = _problem(slack_weight=100.0)
    tau = np.array([2e6, 1e5, 0.0])          # more surge than the thrusters have
    z, exact = prob.solve(tau)
    assert not exact
    ref = _independent(prob, tau, slack_weight=prob.p.slack_weight)
    np.testing.assert_allclose(z, ref, rtol=1e-4, atol=1.0)
    assert np.all(prob.G @ z <= prob.g * (1 + 1e-9))          # the azimuth polygons hold
    y = AllocationQp(**SUPPLY).outputs(0.0, tau)
    assert y[21] == 0.0 and y[18] < 2e6


def test_allocation_feeds_thrusters_whose_steady_loads_sum_to_tau():
    tau = np.array([5e4, 2e4, -3e5])
    alloc = AllocationQp(**SUPPLY)
    y = alloc.outputs(0.0, tau)
    total = np.zeros(3)
    for i in range(5):
        kw = dict(K=SUPPLY.get("K", (1e3,) * 6)[i], l_x=SUPPLY["l_x"][i], l_y=SUPPLY["l_y"][i], n_max=1e3,
                  n_dot_max=1e3, T_n=0.2)
        if SUPPLY["kind"][i] == 2:
            th = AzimuthThruster(alpha0=y[6 + i], **kw)
            u = np.array([y[12 + i], y[6 + i]])
        else:
            th = Thruster(alpha=SUPPLY["alpha"][i], **kw)
            u = np.array([y[12 + i]])
        for k in range(200):
            out = th.step(0.05 * k, 0.05, u)
        total += out[-3:]
    np.testing.assert_allclose(total, tau, rtol=1e-9, atol=1e-6 * np.abs(tau).max())


def test_azimuth_angle_is_held_when_its_thrust_vanishes():
    b = AllocationQp(**SUPPLY)
    b.step(0.0, 0.1, np.array([0.0, 5e4, 0.0]))
    held = b.outputs(0.1, np.array([0.0, 0.0, 0.0]))[6:12]
    assert held[2] == pytest.approx(b.alpha_held[2]) and b.alpha_held[2] != 0.0


@pytest.mark.parametrize("cls, kwargs, match", [
    (Thruster, dict(K=0.0), r"K: expected a thrust coefficient > 0 N.s2/rad2, got 0.0"),
    (Thruster, dict(T_n=-1.0), r"T_n: expected a time constant >= 0 s, got -1.0"),
    (Thruster, dict(n0=30.0), r"n0: expected \|n0\| <= n_max = 20.0, got 30.0"),
    (AzimuthThruster, dict(alpha_dot_max=0.0), r"alpha_dot_max: expected a turning rate > 0 rad/s"),
    (AllocationQp, dict(kind=(0.0,) * 6), r"kind: expected at least one thruster"),
    (ThrusterBank, dict(n_max=(20.0, 0.0, 1.0, 1.0, 1.0, 1.0)), r"expected K > 0, T_n >= 0, n_max > 0, n_dot_max > 0 "
                                                             r"for slot 2"),
    (ThrusterBank, dict(T_alpha=-1.0), r"T_alpha, alpha_dot_max: expected T_alpha >= 0 and alpha_dot_max > 0"),
    (AllocationQp, dict(kind=(3.0, 0, 0, 0, 0, 0)), r"kind: expected 0 \(unused\), 1 \(fixed\) or 2 \(azimuth\)"),
    (AllocationQp, dict(f_max=(-2e5, 1e5, 1e5, 1e5, 0, 0)), r"expected f_min < f_max \(azimuth: f_max > 0\) for slot 1"),
    (AllocationQp, dict(n_poly=3), r"n_poly: expected an integer >= 4, got 3"),
    (AllocationQp, dict(l_x=(1.0, 2.0)), r"l_x: expected 6 values \(one per slot\), got 2"),
])
def test_actuator_parameters_are_validated(cls, kwargs, match):
    with pytest.raises(ParameterError, match=match):
        cls(**kwargs)


def test_thruster_bank_is_exactly_its_thrusters_summed():
    kw = dict(kind=(1.0, 2.0, 1.0, 2.0, 0.0, 1.0), l_x=(30.0, -30.0, 25.0, -28.0, 0.0, -35.0),
              l_y=(0.0, -5.0, 0.0, 5.0, 0.0, 0.0), alpha=(math.pi / 2, 0.3, math.pi / 2, -0.2, 0.0, 0.0),
              K=(800.0, 1200.0, 700.0, 1100.0, 1.0, 900.0), T_n=(1.0, 2.0, 0.5, 0.0, 1.0, 1.5),
              n_max=(20.0, 25.0, 15.0, 30.0, 1.0, 18.0), n_dot_max=(5.0, 3.0, 8.0, 4.0, 1.0, 6.0))
    bank = ThrusterBank(T_alpha=0.4, alpha_dot_max=0.2, alpha0=kw["alpha"],
                        **{k: v for k, v in kw.items() if k != "alpha"})
    singles = []
    for i in range(6):
        common = dict(K=kw["K"][i], T_n=kw["T_n"][i], n_max=kw["n_max"][i], n_dot_max=kw["n_dot_max"][i],
                      l_x=kw["l_x"][i], l_y=kw["l_y"][i])
        if kw["kind"][i] == 1:
            singles.append(Thruster(alpha=kw["alpha"][i], **common))
        elif kw["kind"][i] == 2:
            singles.append(AzimuthThruster(T_alpha=0.4, alpha_dot_max=0.2, alpha0=kw["alpha"][i], **common))
        else:
            singles.append(None)
    rng = np.random.default_rng(1)
    for k in range(300):
        n_c, a_c = rng.uniform(-30, 30, 6), rng.uniform(-math.pi, math.pi, 6)
        yb = bank.step(0.1 * k, 0.1, np.concatenate([n_c, a_c]))
        total = np.zeros(3)
        for i, th in enumerate(singles):
            if th is None:
                continue
            u = np.array([n_c[i]]) if kw["kind"][i] == 1 else np.array([n_c[i], a_c[i]])
            y = th.step(0.1 * k, 0.1, u)
            assert yb[i] == y[0] and yb[6 + i] == y[1]
            if kw["kind"][i] == 2:
                assert yb[12 + i] == y[2]
            total += y[-3:]
        np.testing.assert_allclose(yb[18:21], total, rtol=1e-13, atol=1e-9)


def test_allocation_state_restore_gives_the_held_angles_back():
    b = AllocationQp(**SUPPLY)
    saved = b.get_state()
    b.step(0.0, 0.1, np.array([0.0, 5e4, 0.0]))
    turned = b.outputs(0.1, np.zeros(3))[8]
    b.set_state(saved)
    assert b.outputs(0.1, np.zeros(3))[8] == SUPPLY["alpha"][2] != turned
