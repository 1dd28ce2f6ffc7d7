"""Algebraic loops solved by the coupling solver (issue 25), against analytic values.

OpenModelica-style systems built here: our sum and gain blocks in a direct-feedthrough loop
(exact answer 0.8), a native C FMU feeding its own input through y = cos(u) + b t (the Dottie
number 0.739085... at b = 0, a root found by scipy otherwise), that FMU and a gain in a loop of
two, a loop without a solution. Gauss-Seidel and Jacobi, FMUs and --no-fmi.
"""
from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest
from scipy.optimize import brentq

from orchestration import ScenarioError, check_scenario, run_scenario
from orchestration.cli import main

from ..core.helpers import scenario, write
from .loop_fmus import build_cosfb

pytestmark = pytest.mark.fmu
DOTTIE = 0.7390851332151607


def _sum_gain(**sim) -> dict:
    """sum.y = u1 - u2 with u1 = 1, gain.y = 4 sum.y fed back into u2: gain.y = 4 / 5 = 0.8."""
    return scenario({"sum": {"fmu": "sum", "inputs": {"u1": 1.0}}, "gain": {"fmu": "gain", "parameters": {"k": 4.0}}},
                    [("sum.y", "gain.u"), ("gain.y", "sum.u2")], stop=1.0, step=0.01, **sim)


@pytest.mark.parametrize("no_fmi", [False, True], ids=["fmu", "no-fmi"])
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_sum_and_gain_of_four_loop_is_0_8_at_every_point(fmus_built, tmp_path, algorithm, no_fmi):
    res = run_scenario(write(tmp_path, _sum_gain(algorithm=algorithm)), no_fmi=no_fmi)
    assert res.ok, res.error
    # Jacobi used to close it one step late: 4^k growth, 4e30 by t = 1 s with exit 0
    np.testing.assert_allclose(res.signal("gain.y"), 0.8, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.signal("sum.y"), 0.2, rtol=0, atol=1e-9)
    assert res.coupling["algebraic_loops"]["solves"] == 101 + 1    # every point and initialisation


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_refuse_keeps_the_loop_an_error_naming_its_variables(tmp_path, algorithm):
    path = write(tmp_path, _sum_gain(algorithm=algorithm, algebraic_loops="refuse"))
    with pytest.raises(ScenarioError, match=r"algebraic loop through sum, gain: .*gain\.y -> sum\.u2.*delay = 1"):
        check_scenario(path, no_fmi=True)


def test_check_lists_each_loop_its_variables_and_its_method(tmp_path, capsys):
    assert main(["check", str(write(tmp_path, _sum_gain())), "--no-fmi"]) == 0
    out = capsys.readouterr().out
    assert ("algebraic loop through sum, gain (variables sum.u2, sum.y, gain.u, gain.y): solved at every "
            "communication point on tear variable sum.y by Newton, Jacobian by finite differences "
            "(1 evaluation per Jacobian, sparsity from the model structure), kept across iterations and communication "
            "points while Newton converges fast") in out
    assert main(["check", str(write(tmp_path, _sum_gain(loop_method="fixed_point", loop_relaxation=0.3))),
                 "--no-fmi"]) == 0
    assert "by fixed-point iteration, relaxation w = 0.3" in capsys.readouterr().out


def test_fixed_point_needs_relaxation_where_the_loop_gain_exceeds_one(tmp_path):
    plain = run_scenario(write(tmp_path, _sum_gain(loop_method="fixed_point")), no_fmi=True)
    assert not plain.ok and "algebraic loop through sum, gain did not converge" in plain.error.message
    relaxed = run_scenario(write(tmp_path, _sum_gain(loop_method="fixed_point", loop_relaxation=0.3,
                                                      loop_tolerance=1e-13, loop_max_iterations=500)), no_fmi=True)
    assert relaxed.ok, relaxed.error
    np.testing.assert_allclose(relaxed.signal("gain.y"), 0.8, rtol=0, atol=1e-11)


def test_a_loop_without_solution_stops_the_run_naming_loop_residual_and_time(fmus_built, tmp_path, capsys):
    # y = u1 + y has no solution once u1 = 1 (from t = 0.5 s): rows up to there are kept, exit 1
    d = scenario({"src": {"fmu": "step", "parameters": {"t_step": 0.5, "y0": 0.0, "y1": 1.0}},
                  "sum": {"fmu": "sum", "parameters": {"k2": 1.0}}, "gain": "gain"},
                 [("src.y", "sum.u1"), ("sum.y", "gain.u"), ("gain.y", "sum.u2")], stop=1.0, step=0.1)
    out = tmp_path / "out"
    assert main(["run", str(write(tmp_path, d)), "--out", str(out), "--no-plot", "-q"]) == 1
    err = capsys.readouterr().err
    assert "failed at t = 0.5 s: algebraic loop through sum, gain did not converge: residual" in err
    assert "the loop's variables: sum.u2, sum.y, gain.u, gain.y" in err
    info = json.loads((out / "run.json").read_text())
    assert info["ok"] is False and info["error"]["time"] == pytest.approx(0.5)
    rows = np.loadtxt(out / "scen.csv.partial", delimiter=",", skiprows=1)
    assert rows[-1, 0] == pytest.approx(0.4)


@pytest.fixture
def cos_fmu(tmp_path):
    """cosfb.fmu beside the test's scenario (an FMU path must not leave the scenario's folder)."""
    return build_cosfb(tmp_path).name


@pytest.mark.parametrize("method", ["newton", "fixed_point"])
def test_an_fmu_feeding_its_own_input_reaches_the_dottie_number(cos_fmu, tmp_path, method):
    d = scenario({"c": {"fmu": cos_fmu}}, [("c.y", "c.u")], stop=1.0, step=0.1, loop_method=method,
                 loop_tolerance=1e-14, loop_max_iterations=200)
    res = run_scenario(write(tmp_path, d))
    assert res.ok, res.error
    np.testing.assert_allclose(res.signal("c.y"), DOTTIE, rtol=0, atol=1e-13)


def test_a_moving_nonlinear_loop_follows_its_root_at_every_point(cos_fmu, tmp_path):
    b = 0.5
    d = scenario({"c": {"fmu": cos_fmu, "parameters": {"b": b}}}, [("c.y", "c.u")], stop=2.0, step=0.1,
                 loop_tolerance=1e-14)
    res = run_scenario(write(tmp_path, d))
    assert res.ok, res.error
    exact = [brentq(lambda u, t=t: math.cos(u) + b * t - u, -2.0, 4.0, xtol=1e-15) for t in res.time]
    np.testing.assert_allclose(res.signal("c.y"), exact, rtol=0, atol=1e-12)
    assert res.coupling["algebraic_loops"]["max_iterations"] <= 6


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_a_nonlinear_loop_across_two_fmus(cos_fmu, fmus_built, tmp_path, algorithm):
    # c.y = cos(c.u), g.y = -c.y -> c.u: c.y = cos(-c.y) = cos(c.y)
    d = scenario({"c": {"fmu": cos_fmu}, "g": {"fmu": "gain", "parameters": {"k": -1.0}}},
                 [("c.y", "g.u"), ("g.y", "c.u")], stop=0.5, step=0.1, algorithm=algorithm, loop_tolerance=1e-14)
    res = run_scenario(write(tmp_path, d))
    assert res.ok, res.error
    np.testing.assert_allclose(res.signal("c.y"), DOTTIE, rtol=0, atol=1e-13)
    np.testing.assert_allclose(res.signal("g.y"), -DOTTIE, rtol=0, atol=1e-13)


def test_a_loop_downstream_of_a_lag_is_solved_at_every_point_of_its_trajectory(fmus_built, tmp_path):
    # lag (T = 0.5, K = 1) driven by a unit step feeds sum.u1; sum/gain-4 loop: gain.y = 0.8 lag.y
    d = scenario({"src": {"fmu": "step", "parameters": {"t_step": 0.0, "y0": 0.0, "y1": 1.0}},
                  "lag": {"fmu": "lag", "parameters": {"T": 0.5}},
                  "sum": "sum", "gain": {"fmu": "gain", "parameters": {"k": 4.0}}},
                 [("src.y", "lag.u"), ("lag.y", "sum.u1"), ("sum.y", "gain.u"), ("gain.y", "sum.u2")],
                 stop=1.0, step=0.01)
    for no_fmi in (False, True):
        res = run_scenario(write(tmp_path, d), no_fmi=no_fmi)
        assert res.ok, res.error
        np.testing.assert_allclose(res.signal("gain.y"), 0.8 * (1 - np.exp(-res.time / 0.5)), rtol=0, atol=1e-9)


def test_directional_derivatives_give_the_jacobian_where_the_fmu_provides_them(tmp_path, capsys):
    runs = {}
    for directional in (False, True):
        d = tmp_path / str(directional)
        d.mkdir()
        build_cosfb(d, directional=directional)
        sc = scenario({"c": {"fmu": "cosfb.fmu", "parameters": {"b": 0.5}}}, [("c.y", "c.u")], stop=2.0, step=0.1,
                      loop_tolerance=1e-14)
        assert main(["check", str(write(d, sc))]) == 0
        said = capsys.readouterr().out
        assert ("Jacobian from the FMUs' directional derivatives" in said) == directional
        runs[directional] = run_scenario(d / "scen.toml")
        assert runs[directional].ok, runs[directional].error
    exact, fd = runs[True].coupling["algebraic_loops"], runs[False].coupling["algebraic_loops"]
    assert (exact["jacobian"], fd["jacobian"]) == ("directional derivatives", "finite differences")
    assert exact["evaluations"] < fd["evaluations"]      # no evaluation spent on differences
    np.testing.assert_allclose(runs[True].signal("c.y"), runs[False].signal("c.y"), rtol=0, atol=1e-13)


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_a_reference_fmu_closes_the_loop_in_co_simulation_and_model_exchange_is_refused(fmus_built, tmp_path,
                                                                                          version):
    # The Modelica Reference FMUs' Feedthrough (output = input) in the sum/gain-4 loop: 0.8 again
    from .test_model_exchange import REFMUS, model_exchange_only

    shutil.copy(REFMUS / version / "Feedthrough.fmu", tmp_path / "ft.fmu")
    d = scenario({"sum": {"fmu": "sum", "inputs": {"u1": 1.0}}, "ft": {"fmu": "ft.fmu"},
                  "gain": {"fmu": "gain", "parameters": {"k": 4.0}}},
                 [("sum.y", "ft.Float64_continuous_input"), ("ft.Float64_continuous_output", "gain.u"),
                  ("gain.y", "sum.u2")], stop=0.1, step=0.01,
                 output={"variables": ["gain.y", "ft.Float64_continuous_output"]})
    res = run_scenario(write(tmp_path, d))
    assert res.ok, res.error
    np.testing.assert_allclose(res.signal("gain.y"), 0.8, rtol=0, atol=1e-9)
    model_exchange_only(REFMUS / version / "Feedthrough.fmu", tmp_path / "ft.fmu")
    with pytest.raises(ScenarioError, match=r"algebraic loop through sum, ft, gain: ft is integrated by the master "
                                            r"\(model exchange\), whose outputs the loop solver does not re-evaluate"):
        check_scenario(tmp_path / "scen.toml")


def test_a_loop_through_an_isolated_component_is_refused(fmus_built, tmp_path):
    d = _sum_gain()
    d["components"]["gain"]["isolation"] = "process"
    with pytest.raises(ScenarioError, match=r"algebraic loop through sum, gain: gain runs in a helper process"):
        check_scenario(write(tmp_path, d))


def test_a_multirate_member_holds_its_outputs_between_its_steps(fmus_built, tmp_path):
    # gain (step_multiple = 2) takes part at even ticks only; the step of u1 at t = 0.05 s (tick 5)
    # meets a held gain.y = 0 there (sum.y = 1), and the loop's solution from tick 6 on
    d = scenario({"src": {"fmu": "step", "parameters": {"t_step": 0.05, "y0": 0.0, "y1": 1.0}}, "sum": "sum",
                  "gain": {"fmu": "gain", "parameters": {"k": 4.0}, "step_multiple": 2}},
                 [("src.y", "sum.u1"), ("sum.y", "gain.u"), ("gain.y", "sum.u2")], stop=0.1, step=0.01)
    for no_fmi in (False, True):
        res = run_scenario(write(tmp_path, d), no_fmi=no_fmi)
        assert res.ok, res.error
        np.testing.assert_allclose(res.signal("sum.y"), [0] * 5 + [1.0] + [0.2] * 5, rtol=0, atol=1e-9)
        np.testing.assert_allclose(res.signal("gain.y"), [0] * 6 + [0.8] * 5, rtol=0, atol=1e-9)
    d["components"]["sum"] = {"fmu": "sum", "step_multiple": 3}
    with pytest.raises(ScenarioError, match=r"include gain \(step_multiple = 2\) and sum \(step_multiple 3\), not a "
                                            r"multiple of it"):
        check_scenario(write(tmp_path, d))


def _lag_loop(**sim) -> dict:
    """lag (T = 0.5 s) of a unit step into the sum/gain-4 loop: gain.y = 0.8 (1 - exp(-t / 0.5))."""
    return scenario({"src": {"fmu": "step", "parameters": {"t_step": 0.0, "y0": 0.0, "y1": 1.0}},
                     "lag": {"fmu": "lag", "parameters": {"T": 0.5}},
                     "sum": "sum", "gain": {"fmu": "gain", "parameters": {"k": 4.0}}},
                    [("src.y", "lag.u"), ("lag.y", "sum.u1"), ("sum.y", "gain.u"), ("gain.y", "sum.u2")],
                    stop=1.0, step=0.01, **sim)


def test_a_linear_loop_keeps_one_jacobian_for_the_whole_run(fmus_built, tmp_path):
    runs = {}
    for how in ("reuse", "every_iteration"):
        res = run_scenario(write(tmp_path, _lag_loop(loop_jacobian=how)))
        assert res.ok, res.error
        np.testing.assert_allclose(res.signal("gain.y"), 0.8 * (1 - np.exp(-res.time / 0.5)), rtol=0, atol=1e-9)
        runs[how] = res
    reuse, every = (runs[h].coupling["algebraic_loops"] for h in ("reuse", "every_iteration"))
    assert reuse["solves"] == every["solves"] == 102
    # measured: 1.99 evaluations a point (the guess, one step) against 2.96 (guess, difference, step)
    assert (reuse["jacobians"], every["jacobians"]) == (1, every["iterations"])
    assert reuse["evaluations"] <= 2 * reuse["solves"] < every["evaluations"]
    tol = 1e-10 * (1 + np.abs(runs["every_iteration"].signal("sum.y")))
    np.testing.assert_array_less(np.abs(runs["reuse"].signal("sum.y") - runs["every_iteration"].signal("sum.y")), tol)


def test_check_says_how_the_jacobian_is_kept_and_refuses_an_unknown_choice(tmp_path, capsys):
    assert main(["check", str(write(tmp_path, _sum_gain(loop_jacobian="every_iteration"))), "--no-fmi"]) == 0
    assert "per Jacobian, sparsity from the model structure), built at every iteration;" in capsys.readouterr().out
    path = write(tmp_path, _sum_gain(loop_jacobian="never"))
    with pytest.raises(ScenarioError, match=r"\[simulation\]\.loop_jacobian: expected one of 'reuse', "
                                            r"'every_iteration', got 'never'"):
        check_scenario(path, no_fmi=True)
    assert main(["check", str(path), "--no-fmi"]) == 2
    assert "loop_jacobian: expected one of 'reuse', 'every_iteration', got 'never'" in capsys.readouterr().err
