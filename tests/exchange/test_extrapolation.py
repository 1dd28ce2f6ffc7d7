"""Input extrapolation for Jacobi (issue 25) against the analytic coupling error order: a cosine
source into an exact integrator; with its input extrapolated at order p the integrator's error
at t = 0.75 s falls as h^(p+1) (Adams-Bashforth weights over the step; at t = 1 s the h^2 term of
order 1 vanishes, u'(1) = u'(0) = 0, and it would look one order better)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from orchestration import ScenarioError, check_scenario, run_scenario

from ..core.helpers import scenario, write
from .loop_fmus import build_integrator

pytestmark = pytest.mark.fmu
F = 0.5   # Hz: u = cos(2 pi F t), y(t) = sin(2 pi F t) / (2 pi F)
STOP = 0.75


def _case(tmp_path, step: float, conn: dict | None = None, **sim) -> dict:
    build_integrator(tmp_path)
    return scenario({"src": {"fmu": "sine", "parameters": {"frequency": F, "phase": math.pi / 2}},
                     "int": {"fmu": "integrator.fmu"}},
                    [("src.y", "int.u", conn or {})], stop=STOP, step=step, algorithm="jacobi", **sim)


def _error(tmp_path, step: float, **kw) -> float:
    res = run_scenario(write(tmp_path, _case(tmp_path, step, **kw)))
    assert res.ok, res.error
    return abs(res.signal("int.y")[-1] - math.sin(2 * math.pi * F * STOP) / (2 * math.pi * F))


@pytest.mark.parametrize("order", [0, 1, 2])
def test_the_coupling_error_falls_as_h_to_the_order_plus_one(fmus_built, tmp_path, order):
    steps = [0.0125, 0.00625, 0.003125, 0.0015625]
    errors = [_error(tmp_path, h, extrapolation=order) for h in steps]
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(rates, order + 1, atol=0.2)   # order 2: 2.83, 2.92, 2.96 (its first steps start lower)


def test_a_connection_overrides_the_default_order(fmus_built, tmp_path):
    assert _error(tmp_path, 0.0125, conn={"extrapolation": 2}) == pytest.approx(
        _error(tmp_path, 0.0125, extrapolation=2), rel=0, abs=1e-15)
    assert _error(tmp_path, 0.0125, conn={"extrapolation": 0}, extrapolation=2) == pytest.approx(
        _error(tmp_path, 0.0125), rel=0, abs=1e-15)


def test_extrapolation_without_jacobi_or_with_a_bad_order_is_refused(fmus_built, tmp_path):
    d = _case(tmp_path, 0.01, extrapolation=1)
    d["simulation"]["algorithm"] = "gauss-seidel"
    with pytest.raises(ScenarioError, match=r"extrapolation = 1 on src\.y -> int\.u: applies to algorithm = \"jacobi\""):
        check_scenario(write(tmp_path, d))
    with pytest.raises(ScenarioError, match=r"connection #1 \(src\.y -> int\.u\)\.extrapolation: expected 0, 1 or 2"):
        check_scenario(write(tmp_path, _case(tmp_path, 0.01, conn={"extrapolation": 3})))


@pytest.mark.parametrize("order", [1, 2])
def test_a_recorded_input_shows_the_extrapolated_value_the_fmu_steps_with(fmus_built, tmp_path, order):
    # The integrator's step is exact for a held input, x_k+1 = x_k + h u_k: its own outputs tell
    # the value it was set to for the step from t_k, an oracle independent of the master's echo.
    h = 0.0125
    d = _case(tmp_path, h, extrapolation=order)
    d["output"] = {"variables": ["src.y", "int.u", "int.y"]}
    res = run_scenario(write(tmp_path, d))
    assert res.ok, res.error
    u, x, y = res.signal("int.u"), res.signal("int.y"), res.signal("src.y")
    np.testing.assert_allclose(u[:-1], np.diff(x) / h, rtol=0, atol=1e-12)
    want = {1: 1.5 * y[1:] - 0.5 * y[:-1], 2: 23 / 12 * y[2:] - 16 / 12 * y[1:-1] + 5 / 12 * y[:-2]}[order]
    np.testing.assert_allclose(u[order:], want, rtol=0, atol=1e-15)   # the last row too: the value for a step from it
    assert u[0] == y[0]                                             # the first ticks use the order their history allows
    assert not np.allclose(u, y, rtol=0, atol=1e-6)                 # not the source's value
