"""Generic blocks against closed forms, in Python and through their FMUs."""
from __future__ import annotations

import math

import numpy as np
import pytest

from components.core.block import ParameterError
from components.generic.linear import Gain, Lag, Sum
from components.generic.saturation import Saturation3, Saturation6
from components.generic.sources import Constant, Sine, Step, Table4

EXACT = 1e-14


def test_lag_step_response_is_exact_at_every_communication_point():
    lag = Lag(T=0.7, K=2.0)
    h = 0.01
    for k in range(300):
        y = lag.step(k * h, h, np.array([1.0]))[0]
        assert abs(y - 2.0 * (1 - math.exp(-k * h / 0.7))) < 1e-13


def test_lag_rejects_non_positive_time_constant():
    with pytest.raises(ParameterError, match=r"T: expected a finite time constant > 0 s, got -1"):
        Lag(T=-1.0)


def test_saturation_clips_and_reports_excess():
    sat = Saturation3(lower=(-1.0, -2.0, 0.0), upper=(1.0, 2.0, 0.5))
    y = sat.outputs(0.0, np.array([3.0, -5.0, 0.25]))
    np.testing.assert_array_equal(y[:3], [1.0, -2.0, 0.25])
    np.testing.assert_array_equal(y[3:], [-2.0, 3.0, 0.0])


def test_saturation_rejects_crossed_limits_naming_the_element():
    with pytest.raises(ParameterError, match=r"lower > upper for element\(s\) \[2\]"):
        Saturation3(lower=(-1.0, 3.0, 0.0), upper=(1.0, 2.0, 0.5))


def test_saturation_rejects_wrong_length():
    with pytest.raises(ParameterError, match="lower: expected 6 values, got 2"):
        Saturation6(lower=(-1.0, 1.0))


def test_gain_sum_and_sources():
    assert Gain(k=-3.0).outputs(0, np.array([2.0]))[0] == -6.0
    assert Sum(k1=1.0, k2=-1.0).outputs(0, np.array([5.0, 2.0]))[0] == 3.0
    assert Constant(value=4.5).outputs(10.0, np.array([]))[0] == 4.5
    st = Step(t_step=1.0, y0=0.0, y1=2.0)
    assert st.outputs(0.999, np.array([]))[0] == 0.0 and st.outputs(1.0, np.array([]))[0] == 2.0
    s = Sine(amplitude=2.0, frequency=0.5, phase=0.1, offset=1.0)
    assert abs(s.outputs(0.3, np.array([]))[0] - (1 + 2 * math.sin(math.pi * 0.3 + 0.1))) < EXACT
    tb = Table4(times=(0.0, 1.0, 3.0, 3.0), values=(0.0, 2.0, -2.0, -2.0))
    assert tb.outputs(0.5, np.array([]))[0] == 1.0
    assert tb.outputs(2.0, np.array([]))[0] == 0.0
    assert tb.outputs(9.0, np.array([]))[0] == -2.0


def test_table_rejects_unsorted_breakpoints_and_wrong_sizes():
    with pytest.raises(ParameterError, match="non-decreasing"):
        Table4(times=(0.0, 2.0, 1.0, 3.0), values=(0.0, 1.0, 2.0, 3.0))
    with pytest.raises(ParameterError, match="expected 4 values each, got 3 and 3"):
        Table4(times=(0.0, 1.0, 2.0), values=(0.0, 1.0, 2.0))


def test_state_save_restore_is_complete():
    lag = Lag(T=0.3)
    for k in range(10):
        lag.step(k * 0.01, 0.01, np.array([1.0]))
    snap = lag.get_state()
    a = [lag.step(0.1 + k * 0.01, 0.01, np.array([1.0]))[0] for k in range(10)]
    lag.set_state(snap)
    b = [lag.step(0.1 + k * 0.01, 0.01, np.array([1.0]))[0] for k in range(10)]
    assert a == b
