"""Huge finite outputs make the master's non-finite check overflow its sum: no numpy warning may
reach the user, and the run must go on (every value is finite)."""
from __future__ import annotations

import math
import warnings

from orchestration import run_scenario

from .helpers import scenario, write

HUGE = 1e308   # two of them overflow a float sum, each one is finite

def test_huge_finite_outputs_run_without_a_numpy_warning(tmp_path):
    data = scenario({"a": {"fmu": "constant", "parameters": {"value": HUGE}},
                     "b": {"fmu": "constant", "parameters": {"value": HUGE}}}, stop=0.05, step=0.01)
    path = write(tmp_path, data)
    assert math.isinf(HUGE + HUGE)   # the premise: their sum overflows
    with warnings.catch_warnings():
        warnings.simplefilter("error")     # any RuntimeWarning fails the test
        res = run_scenario(path, no_fmi=True)
    assert res.ok, res.error
    assert res.signal("a.y")[-1] == HUGE
