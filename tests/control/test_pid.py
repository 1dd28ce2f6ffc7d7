"""The PID against closed forms: P-only output, the integral ramp, a closed-loop step on a
first-order plant against its analytic response, anti-windup and reset."""
from __future__ import annotations

import math

import numpy as np
import pytest

from components.control.pid import Pid
from components.core.block import ParameterError
from components.generic.linear import Lag


def _u(r, y, reset=0.0):
    return np.array([r, y, reset])


def test_p_only_output_is_kp_times_the_error():
    pid = Pid(Kp=3.5)
    for r, y in ((1.0, 0.25), (-2.0, 4.0), (0.0, 0.0)):
        assert pid.outputs(0.0, _u(r, y))[0] == 3.5 * (r - y)


def test_set_point_weight_b_scales_only_the_set_point():
    pid = Pid(Kp=2.0, b=0.25)
    assert pid.outputs(0.0, _u(4.0, 1.0))[0] == 2.0 * (0.25 * 4.0 - 1.0)


def test_integral_of_a_constant_error_is_a_ramp():
    pid = Pid(Kp=0.0, Ki=1.5)
    h = 0.01
    for k in range(500):
        u = pid.step(k * h, h, _u(2.0, 0.0))[0]
        assert u == pytest.approx(1.5 * 2.0 * k * h, abs=1e-12)


def test_derivative_of_a_ramp_is_kd_times_its_slope_after_the_filter_settles():
    # D = Kd s/(Tf s + 1) on a ramp of slope a: Kd a (1 - exp(-t/Tf)), exact at the points
    pid = Pid(Kp=0.0, Kd=2.0, Tf=0.05)
    h, a = 0.001, 3.0
    for k in range(2000):
        t = k * h
        u = pid.step(t, h, _u(a * t, 0.0))[0]
        # the filter state follows the ZOH input: its analytic value lags by at most one step
        assert u == pytest.approx(2.0 * a * (1 - math.exp(-t / 0.05)), abs=2.0 * a * h / 0.05 + 1e-9)
    # settled: the filter lags the held samples by e = a h / (1 - exp(-h/Tf)), so D = Kd e / Tf
    alpha = math.exp(-h / 0.05)
    assert u == pytest.approx(2.0 * a * h / (0.05 * (1 - alpha)), rel=1e-12)


def _closed_loop(pid: Pid, plant: Lag, stop: float, h: float, r: float = 1.0):
    ys, us = [], []
    for k in range(int(round(stop / h)) + 1):
        t = k * h
        y = plant.outputs(t, np.zeros(1))[0]
        u = pid.step(t, h, _u(r, y))[0]
        plant.advance(t, h, np.array([u]))
        ys.append(y)
        us.append(u)
    return np.array(ys), np.array(us)


def test_closed_loop_step_on_a_first_order_plant_is_the_analytic_response():
    # PI with its zero on the plant's pole (Ki/Kp = 1/T): L(s) = Kp K/(T s), so the closed loop is
    # the first-order lag y = 1 - exp(-t Kp K / T) (no overshoot, no steady-state error).
    T, K, Kp = 0.5, 2.0, 1.5
    h = 1e-4
    ys, _ = _closed_loop(Pid(Kp=Kp, Ki=Kp / T), Lag(T=T, K=K), 3.0, h)
    t = np.arange(len(ys)) * h
    analytic = 1 - np.exp(-t * Kp * K / T)
    assert np.max(np.abs(ys - analytic)) < 5 * h * Kp * K / T   # first order in h
    assert abs(ys[-1] - 1.0) < 1e-5


def test_p_only_closed_loop_settles_at_the_static_gain():
    T, K, Kp = 0.5, 2.0, 4.0
    ys, _ = _closed_loop(Pid(Kp=Kp), Lag(T=T, K=K), 2.0, 1e-3)
    assert ys[-1] == pytest.approx(K * Kp / (1 + K * Kp), rel=1e-9)


def _overshoot_and_settling(anti_windup: str) -> tuple[float, float]:
    pid = Pid(Kp=2.0, Ki=8.0, u_min=-0.6, u_max=0.6, anti_windup=anti_windup, Kt=10.0)
    h = 1e-3
    ys, us = _closed_loop(pid, Lag(T=1.0, K=1.0), 20.0, h, r=0.5)
    outside = np.nonzero(np.abs(ys - 0.5) > 0.02)[0]
    return float(ys.max() - 0.5), float(outside[-1] * h)


def test_anti_windup_recovers_from_saturation_faster_than_none():
    none_os, none_ts = _overshoot_and_settling("none")
    for mode in ("clamping", "back-calculation"):
        os_, ts = _overshoot_and_settling(mode)
        assert os_ < 0.5 * none_os, (mode, os_, none_os)
        assert ts < 0.7 * none_ts, (mode, ts, none_ts)


def test_output_limits_clip():
    pid = Pid(Kp=10.0, u_min=-1.0, u_max=2.0)
    assert pid.outputs(0.0, _u(1.0, 0.0))[0] == 2.0
    assert pid.outputs(0.0, _u(-1.0, 0.0))[0] == -1.0


def test_reset_holds_the_integral_at_i0_and_output_restarts():
    pid = Pid(Kp=0.0, Ki=1.0, i0=0.25)
    h = 0.1
    for k in range(10):
        pid.step(k * h, h, _u(1.0, 0.0))
    assert pid.xi == pytest.approx(0.25 + 1.0)
    assert pid.outputs(1.0, _u(1.0, 0.0, reset=1.0))[0] == 0.25      # feedthrough of reset
    pid.step(1.0, h, _u(1.0, 0.0, reset=1.0))
    assert pid.xi == 0.25
    pid.step(1.1, h, _u(1.0, 0.0))
    assert pid.xi == pytest.approx(0.25 + 0.1)


def test_no_derivative_kick_at_start_or_with_c_zero():
    pid = Pid(Kp=0.0, Kd=1.0, Tf=0.01)
    assert pid.outputs(0.0, _u(5.0, 0.0))[0] == 0.0      # the filter starts on its input
    pid2 = Pid(Kp=0.0, Kd=1.0, Tf=0.01, c=0.0)
    pid2.step(0.0, 0.01, _u(0.0, 0.0))
    assert pid2.outputs(0.01, _u(5.0, 0.0))[0] == 0.0    # a set-point step with c = 0


@pytest.mark.parametrize("kw, match", [
    ({"Tf": 0.0}, r"Tf: expected finite values > 0, got 0.0"),
    ({"u_min": 1.0, "u_max": 0.0}, r"u_min > u_max: expected u_min <= u_max, got 1.0 > 0.0"),
    ({"anti_windup": "clamp"}, r"anti_windup: expected one of clamping, back-calculation, none, got 'clamp'"),
    ({"Kp": math.nan}, r"Kp: expected a finite number, got nan"),
    ({"unit": "N m"}, r"unit: expected a unit symbol such as 'rad' or 'm/s' \(no spaces\)"),
])
def test_pid_rejects_bad_parameters(kw, match):
    with pytest.raises(ParameterError, match=match):
        Pid(**kw)
