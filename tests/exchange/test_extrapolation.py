"""Input extrapolation for Jacobi (issue 25) against the analytic coupling error order: a cosine
source into an exact integrator; with its input extrapolated at order p the integrator's error
at t = 0.75 s falls as h^(p+1) (Adams-Bashforth weights over the step; at t = 1 s the h^2 term of
order 1 vanishes, u'(1) = u'(0) = 0, and it would look one order better). The same with a
model-exchange consumer (mass 1 of the dual mass without its spring, v1 = the integral of its
input F, integrated by CVode), and with members in helper processes (bit-identical)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from orchestration import ScenarioError, check_scenario, run_scenario

from ..core.helpers import scenario, write
from .dualmass_fmus import build_mass1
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


def _with_model_exchange(tmp_path, step: float, order: int, isolated: tuple[str, ...] = ()) -> dict:
    """The cosine into the exact integrator and into a model-exchange one: mass 1 without its
    spring (k1 = 0, m1 = 1 kg: v1 is the integral of F), at CVode's tolerance 1e-10."""
    d = _case(tmp_path, step, extrapolation=order)
    build_mass1(tmp_path)
    d["components"]["me"] = {"fmu": "mass1.fmu", "interface": "model-exchange", "tolerance": 1e-10,
                             "parameters": {"k1": 0.0}}
    d["connections"].append({"from": "src.y", "to": "me.F"})
    d["output"] = {"variables": ["int.y", "int.u", "me.v1", "me.F"]}
    for name in isolated:
        d["components"][name]["isolation"] = "process"
    return d


@pytest.mark.parametrize("order", [1, 2])
def test_a_model_exchange_consumer_integrates_the_extrapolated_input(fmus_built, tmp_path, order):
    errors = []
    for h in [0.0125, 0.00625, 0.003125]:
        res = run_scenario(write(tmp_path, _with_model_exchange(tmp_path, h, order)))
        assert res.ok, res.error
        np.testing.assert_array_equal(res.signal("me.F"), res.signal("int.u"))      # the same extrapolated value
        # CVode integrates the held input as the exact integrator does (measured: 2e-15)
        np.testing.assert_allclose(res.signal("me.v1"), res.signal("int.y"), rtol=0, atol=1e-12)
        errors.append(abs(res.signal("me.v1")[-1] - math.sin(2 * math.pi * F * STOP) / (2 * math.pi * F)))
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(rates, order + 1, atol=0.2)    # order 1: 2.02, 2.01; order 2: 2.83, 2.92


@pytest.mark.parametrize("isolated", [("src",), ("int",), ("me",), ("src", "int", "me"), "--isolate"])
def test_extrapolation_with_members_in_helper_processes_is_bit_identical(fmus_built, tmp_path, isolated):
    """A source, an exact integrator or a model-exchange consumer in a helper process of its own
    (their outputs prefetched by the steps), all three, or the whole run under --isolate."""
    ref = run_scenario(write(tmp_path, _with_model_exchange(tmp_path, 0.0125, 2), "ref.toml"))
    names = () if isolated == "--isolate" else isolated
    path = write(tmp_path, _with_model_exchange(tmp_path, 0.0125, 2, names), "iso.toml")
    res = run_scenario(path, isolate=isolated == "--isolate")
    assert ref.ok and res.ok, (ref.error, res.error)
    assert res.loop == "python"
    np.testing.assert_array_equal(res.table, ref.table)
    u, x = res.signal("int.u"), res.signal("int.y")
    np.testing.assert_allclose(u[:-1], np.diff(x) / 0.0125, rtol=0, atol=1e-12)   # the recorded input, as stepped
