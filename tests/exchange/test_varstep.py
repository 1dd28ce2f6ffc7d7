"""The error-controlled communication step (issue 25, ``[simulation].variable_step``).

Oracle: an integrator and a gain of -a in feedback, x' = -a x, x(0) = 1, x = exp(-a t). With the
inputs held over a step (Gauss-Seidel, the integrator exact for a held input) each step is one
explicit Euler step, x <- (1 - a H) x: the fixed-step error is known in closed form, so the
number of fixed steps that reaches the variable step's accuracy is computed, not guessed.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from orchestration import ScenarioError, check_scenario, run_scenario
from orchestration.cli import main
from orchestration.master.execution import execute
from orchestration.master.observers import Observer

from ..core.helpers import scenario, write
from .loop_fmus import build_discard_lag

pytestmark = pytest.mark.fmu

A, STOP, H = 2.0, 5.0, 0.05


def _decay(output: dict | None = None, **sim) -> dict:
    return scenario({"x": {"fmu": "integrator", "parameters": {"x0": 1.0}}, "g": {"fmu": "gain", "parameters": {"k": -A}}},
                    [("x.y", "g.u"), ("g.y", "x.u")], stop=STOP, step=H, output=output, **sim)


def _euler_error(n: int) -> float:
    """The largest error of n fixed Euler steps over [0, STOP] (the fixed-step run's, exactly)."""
    h = STOP / n
    k = np.arange(n + 1)
    return float(np.max(np.abs((1 - A * h) ** k - np.exp(-A * h * k))))


class _Points(Observer):
    """The accepted communication points (on_step_done is called after each)."""

    def __init__(self):
        self.t: list[float] = [0.0]

    def on_step_done(self, tick, t):
        self.t.append(t)


def _run(tmp_path, no_fmi: bool, **sim):
    points = _Points()
    st = check_scenario(write(tmp_path, _decay(variable_step=True, **sim)), no_fmi=no_fmi)
    res = execute(st, observers=[points])
    assert res.ok, res.error
    return res, np.array(points.t)


@pytest.mark.parametrize("no_fmi", [False, True], ids=["fmu", "no-fmi"])
def test_the_decay_meets_its_tolerance_in_fewer_steps_than_a_fixed_step(fmus_built, tmp_path, no_fmi):
    tol = 1e-4
    res, points = _run(tmp_path, no_fmi, step_tolerance=tol)
    vs = res.coupling["variable_step"]
    err = float(np.max(np.abs(res.signal("x.y") - np.exp(-A * res.time))))
    # A stable system: the global error is at most the sum of the accepted local errors, each
    # <= tol (1 + |x|) <= 2 tol. Measured: 2.2e-3 with 131 steps (22 tol).
    assert err <= vs["accepted"] * 2 * tol
    assert err < 30 * tol
    # Every doStep round counts, the trial and rejected ones too (3 per accepted step).
    n_fixed = next(n for n in range(100, 100000, 10) if _euler_error(n) <= err)
    assert vs["step_rounds"] == 3 * (vs["accepted"] + vs["rejected"])
    assert vs["step_rounds"] * 2 < n_fixed, (vs, n_fixed)      # measured: 396 rounds vs 850 fixed steps
    steps = np.diff(points)
    assert steps[-5:].mean() > 10 * steps[1:6].mean()          # the step grows as the solution settles
    assert 0.4 < vs["largest_step"] <= 10 * H                 # up to the default max_step (10 step)
    np.testing.assert_array_equal(res.time, np.arange(101) * H)   # rows on the grid, exactly
    assert res.time[-1] == STOP and points[-1] == STOP
    assert res.loop == "python" and vs["step_error"] == "doubling" and vs["unmet_at_min_step"] == 0


def test_fmus_and_blocks_give_the_same_rows_and_a_smaller_tolerance_a_smaller_error(fmus_built, tmp_path):
    fmu, _ = _run(tmp_path, False, step_tolerance=1e-5)
    blocks, _ = _run(tmp_path, True, step_tolerance=1e-5)
    np.testing.assert_array_equal(fmu.table, blocks.table)
    coarse, _ = _run(tmp_path, True, step_tolerance=1e-4)
    errs = [float(np.max(np.abs(r.signal("x.y") - np.exp(-A * r.time)))) for r in (coarse, blocks)]
    assert errs[1] < errs[0] / 2       # local error ~ H^2, so the global one ~ sqrt(tol): measured 3.1x


def test_min_and_max_step_are_honoured_and_a_discontinuity_is_accepted_at_min_step(fmus_built, tmp_path, capsys):
    res, points = _run(tmp_path, True, max_step=0.12)
    assert np.diff(points).max() <= 0.12 + 1e-15
    # a step of the input at t = 1 s: the error estimate cannot meet 1e-8 there, even at min_step
    d = _decay(variable_step=True, step_tolerance=1e-8, min_step=1e-3)
    d["components"]["src"] = {"fmu": "step", "parameters": {"t_step": 1.0, "y0": 0.0, "y1": 1.0}}
    d["components"]["s"] = {"fmu": "sum", "inputs": {}}
    d["connections"] = [{"from": "x.y", "to": "g.u"}, {"from": "g.y", "to": "s.u1"}, {"from": "src.y", "to": "s.u2"},
                        {"from": "s.y", "to": "x.u"}]
    d["simulation"]["stop"] = 1.5
    out = tmp_path / "out"
    assert main(["run", str(write(tmp_path, d)), "--out", str(out), "--no-plot", "-q", "--no-fmi"]) == 0
    vs = json.loads((out / "run.json").read_text())["coupling"]["variable_step"]
    assert vs["unmet_at_min_step"] >= 1 and vs["smallest_step"] >= 1e-3 - 1e-15
    assert "note: the variable step is at min_step = 0.001 s" in capsys.readouterr().err


def test_an_algebraic_loop_is_solved_at_every_communication_point(fmus_built, tmp_path):
    # sum.y = x - 4 sum.y (the loop), so k4.y = 0.8 x, and x' = -k4.y = -0.8 x
    d = scenario({"x": {"fmu": "integrator", "parameters": {"x0": 1.0, "k": -1.0}}, "sum": {"fmu": "sum", "inputs": {}},
                  "k4": {"fmu": "gain", "parameters": {"k": 4.0}}},
                 [("x.y", "sum.u1"), ("sum.y", "k4.u"), ("k4.y", "sum.u2"), ("k4.y", "x.u")], stop=2.0, step=0.05,
                 variable_step=True, step_tolerance=1e-5)
    res = run_scenario(write(tmp_path, d))
    assert res.ok, res.error
    vs, loops = res.coupling["variable_step"], res.coupling["algebraic_loops"]
    assert loops["solves"] == 1 + 1 + vs["step_rounds"]       # initialisation, t0, every phase A after a step
    np.testing.assert_allclose(res.signal("k4.y"), 0.8 * res.signal("x.y"), rtol=1e-9, atol=1e-12)
    err = np.max(np.abs(res.signal("x.y") - np.exp(-0.8 * res.time)))
    assert err <= vs["accepted"] * 2e-5


def _lag(tmp_path, state: bool, h_max: float = 1e30, **sim) -> dict:
    """The C lag (T = 0.5, K = 2, x0 = 1) fed back through a gain of -1: y' = -6 y, y = exp(-6 t);
    it Discards steps longer than h_max that start in [0.3, 0.5)."""
    build_discard_lag(tmp_path, state=state)
    return scenario({"plant": {"fmu": "discard_lag.fmu", "parameters": {"T": 0.5, "K": 2.0, "x0": 1.0,
                                                                       "h_max": h_max, "t_lo": 0.3, "t_hi": 0.5}},
                     "g": {"fmu": "gain", "parameters": {"k": -1.0}}},
                    [("plant.y", "g.u"), ("g.y", "plant.u")], stop=1.0, step=0.01, variable_step=True, **sim)


def test_a_discard_is_a_rejection_with_a_smaller_step(fmus_built, tmp_path):
    res = run_scenario(write(tmp_path, _lag(tmp_path, True, 0.004, step_tolerance=1e-5)))
    assert res.ok, res.error
    vs = res.coupling["variable_step"]
    assert vs["discards"] >= 1 and vs["smallest_step"] <= 0.004
    # held input, exact lag: y <- y (3 a - 2), a = exp(-H / T), first order in H
    err = np.max(np.abs(res.signal("plant.y") - np.exp(-6 * res.time)))
    assert err <= vs["accepted"] * 2e-5


def test_without_rollback_the_residual_sets_the_next_step(fmus_built, tmp_path, capsys):
    path = write(tmp_path, _lag(tmp_path, False, step_tolerance=1e-4, max_step=0.04))
    st = check_scenario(path)
    assert any("error by the outputs' extrapolation residual (no rollback" in n for n in st.notes)
    res = run_scenario(path)
    assert res.ok, res.error
    vs = res.coupling["variable_step"]
    assert vs["step_error"] == "residual" and vs["rejected"] == 0 and vs["step_rounds"] == vs["accepted"]
    err = float(np.max(np.abs(res.signal("plant.y") - np.exp(-6 * res.time))))
    # the same number of fixed steps: one ZOH step is y <- y (3 exp(-h/T) - 2)
    n = vs["accepted"]
    k = np.arange(n + 1)
    fixed = float(np.max(np.abs((3 * np.exp(-1.0 / n / 0.5) - 2) ** k - np.exp(-6 * k / n))))
    assert err < fixed, (err, fixed)     # the steps went where the solution changes fastest
    assert vs["smallest_step"] < vs["largest_step"] / 2
    assert main(["check", str(path)]) == 0
    assert "variable communication step: error by the outputs' extrapolation residual" in capsys.readouterr().out


@pytest.mark.parametrize("change, match", [
    ({"step_error": "doubling"}, r"variable_step: plant cannot be rolled back \(discard_lag\.fmu declares "
                                 r"canGetAndSetFMUstate=\"false\"\), which step_error = \"doubling\" needs"),
    ({"step_retry": True}, r"variable_step: step_retry = true too; the variable step retries"),
])
def test_refused_settings(fmus_built, tmp_path, change, match):
    with pytest.raises(ScenarioError, match=match):
        check_scenario(write(tmp_path, _lag(tmp_path, False, **change)))


def _refused(tmp_path, edit) -> dict:
    d = _decay(variable_step=True)
    edit(d)
    return d


@pytest.mark.parametrize("edit, match", [
    (lambda d: d["connections"][1].update(delay=1, initial=0.0),
     r"variable_step: the delayed connection g\.y -> x\.u is not supported"),
    (lambda d: d["components"]["g"].update(step_multiple=2), r"variable_step: g has step_multiple = 2"),
    (lambda d: d["components"]["g"].update(isolation="process"), r"variable_step: g runs in a helper process"),
    (lambda d: (d["simulation"].update(algorithm="jacobi"), d["connections"][0].update(extrapolation=1)),
     r"variable_step: extrapolation = 1 on x\.y -> g\.u is not supported"),
])
def test_refused_combinations(fmus_built, tmp_path, edit, match):
    with pytest.raises(ScenarioError, match=match):
        check_scenario(write(tmp_path, _refused(tmp_path, edit)))


def test_an_fmu_that_cannot_take_a_variable_step_is_refused(fmus_built, tmp_path):
    import zipfile
    fmu = build_discard_lag(tmp_path)
    with zipfile.ZipFile(fmu) as z:
        files = {n: z.read(n) for n in z.namelist()}
    files["modelDescription.xml"] = files["modelDescription.xml"].replace(
        b'canHandleVariableCommunicationStepSize="true"', b'canHandleVariableCommunicationStepSize="false"')
    with zipfile.ZipFile(fmu, "w") as z:
        for n, b in files.items():
            z.writestr(n, b)
    d = scenario({"plant": {"fmu": "discard_lag.fmu"}, "g": "gain"}, [("plant.y", "g.u")], variable_step=True)
    with pytest.raises(ScenarioError, match=r"variable_step: plant cannot take a variable step \(discard_lag\.fmu "
                                            r"declares canHandleVariableCommunicationStepSize=\"false\""):
        check_scenario(write(tmp_path, d))


@pytest.mark.parametrize("sim, match", [
    ({"variable_step": "yes"}, r"variable_step: expected true or false, got 'yes'"),
    ({"variable_step": True, "step_error": "richardson"}, r"step_error: expected one of 'doubling', 'residual'"),
    ({"variable_step": True, "step_tolerance": 2}, r"step_tolerance: expected a number in \(0, 1\), got 2"),
    ({"variable_step": True, "max_step": -1}, r"max_step: expected a step > 0 s, got -1"),
    ({"variable_step": True, "max_step": 0.01}, r"max_step: expected at least the step \(0\.05 s"),
    ({"variable_step": True, "min_step": 0.1}, r"min_step: expected at most the step \(0\.05 s"),
    ({"step_tolerance": 1e-3}, r"step_tolerance: applies to variable_step = true only"),
])
def test_bad_values_are_refused_with_exit_2(tmp_path, capsys, sim, match):
    path = write(tmp_path, _decay(**sim))
    with pytest.raises(ScenarioError, match=match):
        check_scenario(path, no_fmi=True)
    assert main(["check", str(path), "--no-fmi"]) == 2


def test_check_says_the_step_control(tmp_path):
    st = check_scenario(write(tmp_path, _decay(variable_step=True, step_tolerance=1e-5)), no_fmi=True)
    assert ("variable communication step: error by step doubling (every component rolled back), a step rejected "
            "above the tolerance; tolerance 1e-05 per step, step in [4.88281e-05, 0.5] s, first 0.05 s; rows "
            "interpolated on the 0.05 s grid") in st.notes


def test_a_model_exchange_group_takes_the_largest_step_and_refuses_doubling(tmp_path):
    # its links are integrated together (one CVode), so no held value limits the step
    from .dualmass_fmus import exact_x1
    from .test_model_exchange_group import _scenario, _x1_end
    res = run_scenario(_scenario(tmp_path, 1e-2, stop=2.0, variable_step=True))
    vs = res.coupling["variable_step"]
    assert vs["step_error"] == "residual" and vs["accepted"] <= 25       # 0.01 s at first, then up to 0.1 s
    assert _x1_end(res) == pytest.approx(exact_x1(2.0), abs=1e-5)
    with pytest.raises(ScenarioError, match=r"variable_step: mass1 is integrated by the master \(model exchange\), "
                                            r"whose solver is not rolled back: use step_error = \"residual\""):
        check_scenario(_scenario(tmp_path, 1e-2, stop=2.0, variable_step=True, step_error="doubling"))


def test_an_output_interval_takes_every_nth_grid_row_and_the_last(tmp_path):
    every = run_scenario(write(tmp_path, _decay(variable_step=True)), no_fmi=True)
    third = run_scenario(write(tmp_path, _decay(variable_step=True, output={"interval": 3})), no_fmi=True)
    keep = list(range(0, 100, 3)) + [100]
    np.testing.assert_array_equal(third.table, every.table[keep])


def test_the_shipped_demo_beats_the_fixed_step_of_equal_accuracy(fmus_built):
    from orchestration.paths import PROJECT
    res = run_scenario(PROJECT / "scenarios" / "demo" / "variable_step.toml")
    assert res.ok, res.error
    w, z = 2.0, 0.3
    wd = w * np.sqrt(1 - z * z)
    t = res.time
    exact = np.exp(-z * w * t) * (np.cos(wd * t) + z * w / wd * np.sin(wd * t))
    err = float(np.max(np.abs(res.signal("pos.y") - exact)))
    vs = res.coupling["variable_step"]
    assert err < 7e-3 and vs["largest_step"] == pytest.approx(0.5)     # measured 6.3e-3, 559 steps
    np.testing.assert_array_equal(t, np.arange(3001) * 0.01)

    def euler(n: int) -> float:   # the fixed-step run: both integrators take explicit Euler steps
        h, x, v, worst = 30.0 / n, 1.0, 0.0, 0.0
        for k in range(1, n + 1):
            x, v = x + h * v, v + h * (-w * w * x - 2 * z * w * v)
            tk = k * h
            worst = max(worst, abs(x - np.exp(-z * w * tk) * (np.cos(wd * tk) + z * w / wd * np.sin(wd * tk))))
        return worst
    assert euler(vs["step_rounds"] * 3) > err          # three times the doStep rounds still less accurate


def test_isolate_runs_the_same_variable_steps_in_its_helper(fmus_built, tmp_path):
    path = write(tmp_path, _decay(variable_step=True))
    here, there = run_scenario(path), run_scenario(path, isolate=True)
    assert there.ok, there.error
    np.testing.assert_array_equal(there.table, here.table)
    assert there.coupling["variable_step"] == here.coupling["variable_step"]
