"""The one tick count (master/scenario.py ``tick_count``): a time span becomes a whole number of
base steps by rounding, never by truncation, so float quotients just below an integer count right."""
import math
from types import SimpleNamespace

import pytest

from orchestration.master.execution import horizon
from orchestration.master.scenario import Scenario, tick_count


@pytest.mark.parametrize("start, stop, step, n", [
    (0.0, 0.7, 0.001, 700),        # 699.9999999999999
    (0.0, 0.3, 0.1, 3),            # 2.9999999999999996
    (0.0, 2.3, 0.01, 230),         # 229.99999999999997
    (0.1, 0.7, 0.1, 6),            # 5.999999999999999, with a start off zero
    (0.0, 60.3, 0.001, 60300),     # 60299.99999999999
])
def test_a_span_on_the_grid_counts_its_steps_where_truncation_would_lose_one(start, stop, step, n):
    assert int((stop - start) / step) == n - 1     # the float quotient is just below n
    assert tick_count(start, stop, step) == n


@pytest.mark.parametrize("start, stop, step, n", [
    (0.0, 0.1, 0.001, 100), (0.0, 1000.0, 0.01, 100000), (-2.5, 2.5, 0.5, 10), (0.0, 1.0, 1.0, 1)])
def test_an_exact_span_counts_its_steps(start, stop, step, n):
    assert tick_count(start, stop, step) == n


@pytest.mark.parametrize("stop, n", [(1.04, 10), (1.06, 11), (0.26, 3), (0.24, 2)])
def test_a_stop_off_the_grid_rounds_to_the_nearest_grid_point(stop, n):
    assert tick_count(0.0, stop, 0.1) == n


def test_a_span_that_overflows_counts_no_tick():
    assert tick_count(1e308, -1e308, 1e-308) == 0
    assert tick_count(0.0, math.inf, 1.0) == 0
    assert tick_count(0.0, math.nan, 1.0) == 0


def _scenario(start, stop, step):
    return Scenario(source=None, start=start, stop=stop, step=step, algorithm="jacobi", components={},
                    connections=[], output_variables=None, output_interval=1)


def test_the_scenario_and_a_shortened_run_count_their_steps_with_it():
    scen = _scenario(0.1, 0.7, 0.1)
    assert scen.n_steps == 6
    st = SimpleNamespace(scenario=_scenario(0.0, 1.0, 0.1))
    assert horizon(st, 0.3) == (0.3, 3)        # int((0.3 - 0) / 0.1) is 2
    assert horizon(st) == (1.0, 10)
    scen.timed = False
    assert scen.n_steps == 0
