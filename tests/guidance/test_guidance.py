"""Reference model, LOS guidance and the passive observer against analytic responses (issue 26)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from components.core.block import ParameterError
from components.environment.waves import Waves
from components.guidance.los import LosGuidance
from components.guidance.observer import PassiveObserver
from components.guidance.reference import SetpointReference

EXACT = 1e-9
WAVE_LEAK = 0.25      # observer: std of the estimation error / std of the wave motion (measured 0.13-0.20)


def _step_analytic(t, w, zeta):
    """Step response of w^3 / ((s + w)(s^2 + 2 zeta w s + w^2)): y(0) = y'(0) = y''(0) = 0."""
    if zeta == 1.0:
        x = w * t
        return 1.0 - np.exp(-x) * (1.0 + x + 0.5 * x * x)
    r1 = -1.0 / (2.0 * (1.0 - zeta))          # residue of the real pole -w
    wd = w * math.sqrt(1.0 - zeta * zeta)
    B = -1.0 - r1
    C = (w * r1 + zeta * w * B) / wd
    return 1.0 + r1 * np.exp(-w * t) + np.exp(-zeta * w * t) * (B * np.cos(wd * t) + C * np.sin(wd * t))


@pytest.mark.parametrize("dt", [0.1, 0.37])
def test_reference_model_step_response_is_the_analytic_one_at_every_point(dt):
    b = SetpointReference(omega=(0.2, 0.5, 0.1), zeta=(1.0, 0.7, 0.9))
    r = np.array([4.0, -2.0, math.radians(50.0)])
    t = np.arange(0.0, 120.0, dt)
    y = np.array([b.step(tk, dt, r) for tk in t])
    for i, (w, z) in enumerate(((0.2, 1.0), (0.5, 0.7), (0.1, 0.9))):
        np.testing.assert_allclose(y[:, i], r[i] * _step_analytic(t, w, z), rtol=0, atol=EXACT * abs(r[i]))
        # the rate and acceleration outputs are the derivatives (central differences of the exact response)
        h = 1e-5
        d1 = (_step_analytic(t + h, w, z) - _step_analytic(t - h, w, z)) / (2 * h)
        np.testing.assert_allclose(y[1:, 3 + i], r[i] * d1[1:], rtol=0, atol=1e-7 * abs(r[i]))
    assert y[-1, :3] == pytest.approx(r, rel=1e-3)


def test_analytic_step_oracle_starts_at_rest():
    for z in (0.5, 0.9):
        h = 1e-4
        y0, y1, y2 = _step_analytic(np.array([0.0, h, 2 * h]), 0.3, z)
        assert abs(y0) < 1e-15 and abs(y1) < 1e-9 and abs(y2 - 2 * y1) < 1e-9


def _kinematic(los, x0, y0, U, dt, n):
    """x' = U cos psi, y' = U sin psi with psi = psi_d held over each step (exact for a held heading)."""
    x, y, out = x0, y0, []
    for k in range(n):
        psi_d, y_e, x_e, seg = los.step(k * dt, dt, np.array([x, y, 0.0]))
        out.append((k * dt, x, y, psi_d, y_e, seg))
        x += U * dt * math.cos(psi_d)
        y += U * dt * math.sin(psi_d)
    return np.array(out)


def test_los_cross_track_error_converges_along_the_analytic_curve_on_a_straight_path():
    delta, U, dt = 20.0, 2.0, 0.01
    los = LosGuidance(x_wp=(0.0, 2000.0) + (2000.0,) * 6, y_wp=(0.0,) * 8, n_waypoints=2, Delta=delta)
    out = _kinematic(los, 0.0, 50.0, U, dt, 15000)
    t, ye = out[:, 0], out[:, 4]

    def F(y):
        s = math.sqrt(delta ** 2 + y * y)
        return s - delta * math.log((delta + s) / abs(y))
    # F(y_e(t)) = F(y_e(0)) - U t, to the first order of the held-heading step
    for k in (500, 1500, 3000):
        assert F(ye[k]) == pytest.approx(F(ye[0]) - U * t[k], abs=U * dt)
    assert abs(ye[-1]) < 1e-3 and np.all(np.diff(ye) < 0)


def test_los_switches_waypoints_and_converges_on_each_segment():
    los = LosGuidance(x_wp=(0.0, 200.0, 200.0) + (200.0,) * 5, y_wp=(0.0, 0.0, 300.0) + (300.0,) * 5,
                      n_waypoints=3, Delta=15.0, R_switch=10.0)
    out = _kinematic(los, 0.0, -20.0, 1.5, 0.1, 3000)
    seg = out[:, 5]
    assert seg[0] == 1 and seg[-1] == 2 and np.all(np.diff(seg) >= 0)
    k = int(np.argmax(seg == 2))
    assert out[k, 1] == pytest.approx(190.0, abs=1.5 * 0.15 + 1.0)   # switched 10 m before the corner
    assert abs(out[-1, 4]) < 0.05 and out[-1, 3] == pytest.approx(math.pi / 2, abs=0.01)


def test_integral_los_removes_the_offset_of_a_cross_current():
    delta, U, vc, dt = 20.0, 2.0, 0.4, 0.05
    los = LosGuidance(x_wp=(0.0, 1e5) + (1e5,) * 6, y_wp=(0.0,) * 8, n_waypoints=2, Delta=delta, kappa=1.0)
    plain = LosGuidance(x_wp=(0.0, 1e5) + (1e5,) * 6, y_wp=(0.0,) * 8, n_waypoints=2, Delta=delta)
    ends = []
    for g in (los, plain):
        x = y = 0.0
        for k in range(12000):
            psi_d = g.step(k * dt, dt, np.array([x, y, 0.0]))[0]
            x += dt * U * math.cos(psi_d)
            y += dt * (U * math.sin(psi_d) + vc)      # a current pushing east
        ends.append(g.outputs(0.0, np.array([x, y, 0.0]))[1])
    # LOS settles where U sin(atan(y/Delta)) = vc; ILOS drives the offset to zero
    offset = delta * math.tan(math.asin(vc / U))
    assert ends[1] == pytest.approx(offset, rel=1e-3)
    assert abs(ends[0]) < 0.02 * offset


def _vessel_run(T=1500.0, dt=0.1):
    """A DP vessel (linear low-frequency model M nu' + D nu = tau + R' b_ned + tau_drift) moved by a PD
    on its true low-frequency position along a slow set-point path (metres, against the waves'
    decimetres); the observer sees y = eta_LF + eta_wf from the MSS RAOs."""
    M = np.diag([6.0e6, 8.0e6, 4.0e9])
    D = np.diag([1.0e5, 2.0e5, 1.0e8])
    b_ned = np.array([3.0e4, -2.0e4, 1.0e6])
    waves = Waves(hs=3.0, omega_p=0.6, beta_wave=math.radians(200.0), seed=9)
    obs = PassiveObserver(M=tuple(M.ravel()), D=tuple(D.ravel()), omega_0=(0.6, 0.6, 0.6), omega_c=(0.66, 0.66, 0.66),
                          K3=(1e4, 1e4, 1e7), K4=(1e5, 1e5, 1e8), eta0=(0.0, 0.0, 0.0), n_sub=2)
    Kp, Kd = np.diag([2e5, 3e5, 2e8]), np.diag([2e6, 3e6, 2e9])
    eta, nu = np.zeros(3), np.zeros(3)
    rows = []
    for k in range(int(T / dt)):
        t = k * dt
        c, s = math.cos(eta[2]), math.sin(eta[2])
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        wv = waves.outputs(t, np.array([eta[2]]))
        y = eta + wv[7:10]
        ref = np.array([10.0 * math.sin(2 * math.pi * t / 600.0), 5.0 * (1.0 - math.cos(2 * math.pi * t / 600.0)),
                        0.2 * math.sin(2 * math.pi * t / 900.0)])
        tau = -R.T @ (Kp @ (eta - ref)) - Kd @ nu
        est = obs.step(t, dt, np.concatenate([y, tau, [1.0]]))
        rows.append(np.concatenate([[t], eta, wv[7:10], est, R @ wv[10:13]]))
        nu_dot = np.linalg.solve(M, tau - D @ nu + R.T @ b_ned + wv[10:13])
        eta = eta + dt * (R @ nu)
        nu = nu + dt * nu_dot
    return np.array(rows), b_ned


def test_passive_observer_converges_to_the_low_frequency_position_and_filters_the_waves():
    out, b_ned = _vessel_run()
    late = out[:, 0] > 600.0
    eta, wf, eta_hat, b_hat = out[late, 1:4], out[late, 4:7], out[late, 7:10], out[late, 13:16]
    for i in range(3):
        err = eta_hat[:, i] - eta[:, i]
        # the estimate follows the LF motion (metres) and filters the wave-frequency part: an
        # unfiltered estimate (y itself) has err = eta_wf, a ratio of 1; here below WAVE_LEAK
        assert np.std(eta[:, i]) > 10.0 * np.std(wf[:, i])
        assert np.std(err) < WAVE_LEAK * np.std(wf[:, i]), (i, np.std(err), np.std(wf[:, i]))
        assert abs(np.mean(err)) < 0.1 * np.std(wf[:, i]) + 1e-3
    # the bias converges to the constant load plus the mean wave drift (in NED)
    want = b_ned + out[late, 19:22].mean(axis=0)
    assert b_hat.mean(axis=0) == pytest.approx(want, rel=0.1)


def test_passive_observer_dead_reckons_while_the_measurement_is_invalid():
    from components.core.integrate import rk4
    from components.guidance.observer import rhs

    obs = PassiveObserver(n_sub=2)
    rng = np.random.default_rng(3)
    for k in range(200):
        obs.step(0.1 * k, 0.1, np.concatenate([rng.normal(0, 1, 3) * [1, 1, 0.05], [1e4, -2e4, 3e5], [1.0]]))
    x = list(obs.x)
    for k in range(100):        # whatever y says during the dropout, the state follows the model alone
        obs.step(20.0 + 0.1 * k, 0.1, np.concatenate([rng.normal(0, 50, 3), [1e4, -2e4, 3e5], [0.0]]))
        x = rk4(rhs, 20.0 + 0.1 * k, x, [0.0, 0.0, 0.0, 1e4, -2e4, 3e5, 0.0], obs._g, 0.1, 2)
    assert obs.x == x


@pytest.mark.parametrize("cls, kwargs, match", [
    (SetpointReference, dict(omega=(0.1, 0.0, 0.1)), r"omega: expected values > 0"),
    (SetpointReference, dict(zeta=(1.0, 1.0)), r"zeta: expected 3 values \(north, east, heading\), got 2"),
    (LosGuidance, dict(Delta=0.0), r"Delta: expected a finite lookahead > 0 m, got 0.0"),
    (LosGuidance, dict(n_waypoints=9), r"n_waypoints: expected at most 8, got 9"),
    (LosGuidance, dict(x_wp=(0.0,) * 8, y_wp=(0.0,) * 8), r"waypoints 1 and 2 coincide"),
    (PassiveObserver, dict(zeta_n=(0.05, 1.0, 1.0)), r"zeta_n, lam: expected zeta_n > lam >= 0"),
    (PassiveObserver, dict(K3=(1e6, 1e4, 1e7)), r"expected 1/T_b < K3/K4 < omega_0 < omega_c \(passivity\)"),
    (PassiveObserver, dict(M=(1.0, 2.0, 0, 0, 1.0, 0, 0, 0, 1.0)), r"M: expected a symmetric positive definite"),
])
def test_guidance_parameters_are_validated(cls, kwargs, match):
    with pytest.raises(ParameterError, match=match):
        cls(**kwargs)
