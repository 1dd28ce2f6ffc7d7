"""Algebraic loops through FMI 3.0 FMUs whose Jacobian comes from fmi3GetDirectionalDerivative (issue 25).

The FMU is c/cosfb.c built with the FMI 3.0 shell (c/fmi3_cs.h): y = cos(u) + b t, whose
derivative dy/du = -sin(u) is known analytically. Fed into its own input it makes the loop
u = cos(u) + b t; two of them, or one and its FMI 2.0 build, make u1 = cos(cos(u1) + b1 t) + b2 t.
The oracle is scipy's brentq on the same equations; finite differences (the same FMU declaring no
directional derivatives) must agree within loop_tolerance. A deliberately wrong derivative
(``DERIVATIVE_SCALE``) slows Newton down but cannot change the answer: convergence is judged on
the residual; one that makes Newton fail is compared with finite differences, which take over.
"""
from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
from scipy.optimize import brentq

from orchestration import run_scenario
from orchestration.cli import main

from ..core.helpers import scenario, write
from .loop_fmus import build_cosfb, build_cosfb3

pytestmark = pytest.mark.fmu
TOL = 1e-13


def _self_loop(folder, b: float = 0.5, **sim):
    d = scenario({"c": {"fmu": "cosfb3.fmu", "parameters": {"b": b}}}, [("c.y", "c.u")], stop=2.0, step=0.1,
                 loop_tolerance=TOL, **sim)
    return write(folder, d)


def _root(f, t: float) -> float:
    return brentq(lambda u: f(u, t) - u, -3.0, 4.0, xtol=1e-15)


def test_an_fmi3_fmu_gives_the_jacobian_of_its_own_loop_by_directional_derivatives(tmp_path, capsys):
    runs = {}
    for directional in (False, True):
        d = tmp_path / str(directional)
        build_cosfb3(d, directional=directional)
        path = _self_loop(d)
        assert main(["check", str(path)]) == 0
        said = capsys.readouterr().out
        assert ("Jacobian from the FMUs' directional derivatives (FMI 3.0)" in said) == directional
        runs[directional] = res = run_scenario(path)
        assert res.ok, res.error
        exact = [_root(lambda u, t: math.cos(u) + 0.5 * t, t) for t in res.time]
        np.testing.assert_allclose(res.signal("c.y"), exact, rtol=0, atol=10 * TOL)
    dd, fd = runs[True].coupling["algebraic_loops"], runs[False].coupling["algebraic_loops"]
    assert (dd["jacobian"], fd["jacobian"]) == ("directional derivatives (FMI 3.0)", "finite differences")
    assert dd["max_iterations"] <= 5 and dd["fixed_point_fallbacks"] == 0       # Newton's few steps
    assert dd["evaluations"] < fd["evaluations"]        # none spent on differences
    y_dd, y_fd = runs[True].signal("c.y"), runs[False].signal("c.y")
    np.testing.assert_array_less(np.abs(y_dd - y_fd), TOL * (1 + np.abs(y_fd)))


@pytest.mark.parametrize("second", ["fmi3", "fmi2"])
def test_the_chain_rule_runs_through_two_members_of_fmi3_or_of_both_versions(tmp_path, second):
    build_cosfb3(tmp_path)
    other = build_cosfb3(tmp_path, "cosfb3b") if second == "fmi3" else build_cosfb(tmp_path, directional=True)
    d = scenario({"c1": {"fmu": "cosfb3.fmu", "parameters": {"b": 0.5}},
                  "c2": {"fmu": other.name, "parameters": {"b": 0.25}}},
                 [("c1.y", "c2.u"), ("c2.y", "c1.u")], stop=1.0, step=0.1, loop_tolerance=TOL)
    res = run_scenario(write(tmp_path, d))
    assert res.ok, res.error
    stats = res.coupling["algebraic_loops"]
    assert stats["jacobian"] == ("directional derivatives (FMI 3.0)" if second == "fmi3" else
                                 "directional derivatives (FMI 2.0 and 3.0)")
    assert stats["max_iterations"] <= 5
    u1 = np.array([_root(lambda u, t: math.cos(math.cos(u) + 0.5 * t) + 0.25 * t, t) for t in res.time])
    np.testing.assert_allclose(res.signal("c2.y"), u1, rtol=0, atol=10 * TOL)
    np.testing.assert_allclose(res.signal("c1.y"), np.cos(u1) + 0.5 * res.time, rtol=0, atol=10 * TOL)


@pytest.mark.parametrize("loop_jacobian", ["reuse", "every_iteration"])
def test_a_wrong_directional_derivative_slows_newton_but_gives_the_right_answer(tmp_path, loop_jacobian):
    right, wrong = tmp_path / "right", tmp_path / "wrong"
    build_cosfb3(right)
    build_cosfb3(wrong, derivative_scale=3.0)      # dy/du reported as -3 sin(u): Newton's steps are too short
    res = {d: run_scenario(_self_loop(d, loop_jacobian=loop_jacobian)) for d in (right, wrong)}
    for r in res.values():
        assert r.ok, r.error
    exact = [_root(lambda u, t: math.cos(u) + 0.5 * t, t) for t in res[wrong].time]
    np.testing.assert_allclose(res[wrong].signal("c.y"), exact, rtol=0, atol=10 * TOL)
    slow, fast = res[wrong].coupling["algebraic_loops"], res[right].coupling["algebraic_loops"]
    assert slow["jacobian"] == "directional derivatives (FMI 3.0)"
    assert slow["iterations"] > 2 * fast["iterations"]


def test_a_derivative_of_the_wrong_sign_is_found_out_and_finite_differences_take_over(tmp_path, capsys):
    # dy/du reported as +sin(u): the line search keeps only a quarter step, whose error factor
    # (1 - 1.25 (1 + sin u) / (1 - sin u)) nears -1 as u grows; at t = 0.4 s Newton does not reach
    # 1e-13 in 100 iterations. The failed solve compares the derivatives with finite differences,
    # finds them wrong, says so and solves again by finite differences, from then on.
    build_cosfb3(tmp_path, derivative_scale=-1.0)
    out = tmp_path / "out"
    assert main(["run", str(_self_loop(tmp_path)), "--out", str(out), "--no-plot", "-q"]) == 0
    err = capsys.readouterr().err
    assert ("note: algebraic loop through c: the FMUs' directional derivatives (FMI 3.0) disagree with finite "
            "differences at t = 0.4 s (largest difference") in err
    assert "its Jacobian is taken by finite differences from here on" in err
    info = json.loads((out / "run.json").read_text())
    said = info["coupling"]["algebraic_loops"]["jacobian"]
    assert re.fullmatch(r"finite differences \(the directional derivatives \(FMI 3\.0\) disagreed with them by "
                        r"[0-9.]+ at t = 0\.4 s\)", said), said
    rows = np.loadtxt(out / "scen.csv", delimiter=",", skiprows=1)
    exact = [_root(lambda u, t: math.cos(u) + 0.5 * t, t) for t in rows[:, 0]]
    np.testing.assert_allclose(rows[:, 1], exact, rtol=0, atol=10 * TOL)
