"""Step rejection and retry (issue 25): a native FMU that Discards long steps in a time window is
rolled back with the others and retried with half steps, then goes back to the nominal step; the
result stays the analytic step response of the lag (two exact half steps are one exact step)."""
from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from orchestration import ScenarioError, check_scenario, run_scenario
from orchestration.cli import main

from ..core.helpers import scenario, write
from .loop_fmus import build_discard_lag

pytestmark = pytest.mark.fmu


def _case(tmp_path, h_max: float, state: bool = True, pre: str = "lag", **sim) -> dict:
    """step (t = 0) -> discard_lag (T = 0.5, K = 2, Discards steps > h_max starting in [0.3, 0.5))
    -> gain (k = 1); y = 2 (1 - exp(-t / 0.5)) on the grid of 0.01 s."""
    build_discard_lag(tmp_path, state=state)
    # pre (a lag of ours, T = 0.2) steps before plant in phase B: it must be rolled back with it
    return scenario({"src": {"fmu": "step", "parameters": {"t_step": 0.0, "y0": 0.0, "y1": 1.0}},
                     "pre": {"fmu": pre, "parameters": {"T": 0.2}},
                     "plant": {"fmu": "discard_lag.fmu",
                               "parameters": {"T": 0.5, "K": 2.0, "h_max": h_max, "t_lo": 0.3, "t_hi": 0.5}},
                     "out": "gain"},
                    [("src.y", "plant.u"), ("plant.y", "out.u"), ("src.y", "pre.u")], stop=1.0, step=0.01, **sim)


def test_without_retry_a_discard_fails_the_run(fmus_built, tmp_path):
    res = run_scenario(write(tmp_path, _case(tmp_path, 0.006)))
    assert not res.ok and res.error.component == "plant" and res.error.time == pytest.approx(0.3)
    assert "fmi2DoStep returned Discard" in res.error.message


@pytest.mark.parametrize("h_max, per_tick, pre", [(0.006, 1, "lag"), (0.003, 3, "lag"), (0.006, 1, "fmi3")])
def test_a_discarded_step_is_retried_with_half_steps_then_the_nominal_step_again(fmus_built, tmp_path, capsys,
                                                                                  request, h_max, per_tick, pre):
    if pre == "fmi3":   # the lag rolled back with it is our FMI 3.0 build (fmi3GetFMUState / fmi3SetFMUState)
        shutil.copy(request.getfixturevalue("fmi3_dir") / "lag_fmi3.fmu", tmp_path)
        pre = "lag_fmi3.fmu"
    out = tmp_path / "out"
    assert main(["run", str(write(tmp_path, _case(tmp_path, h_max, pre=pre, step_retry=True))), "--out", str(out),
                 "--no-plot", "-q"]) == 0
    info = json.loads((out / "run.json").read_text())
    retries = info["coupling"]["step_retries"]
    assert retries["count"] == 20 * per_tick          # the ticks from 0.30 to 0.49 s, nowhere else
    first = retries["retries"][0]
    assert (first["component"], first["step"], first["retried_with"]) == ("plant", 0.01, 0.005)
    assert first["time"] == pytest.approx(0.3)
    assert {round(r["time"], 9) for r in retries["retries"]} <= {round(0.3 + 0.01 * i + 0.005 * j, 9)
                                                                   for i in range(20) for j in range(2)}
    assert "note: plant discarded its step at t = 0.3 s (h = 0.01 s): rolled back, retried as two steps of 0.005 s" \
        in capsys.readouterr().err
    rows = np.loadtxt(out / "scen.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(rows[:, 0], np.arange(101) * 0.01, rtol=0, atol=1e-12)   # on the grid
    cols = (out / "scen.csv").read_text().splitlines()[0].split(",")
    t, y, pre = rows[:, 0], rows[:, cols.index("plant.y")], rows[:, cols.index("pre.y")]
    np.testing.assert_allclose(y, 2 * (1 - np.exp(-t / 0.5)), rtol=0, atol=1e-12)
    np.testing.assert_allclose(pre, 1 - np.exp(-t / 0.2), rtol=0, atol=1e-12)


def test_below_min_step_the_run_fails_naming_the_component_and_the_time(fmus_built, tmp_path):
    res = run_scenario(write(tmp_path, _case(tmp_path, 0.001, step_retry=True, min_step=0.004)))
    assert not res.ok and res.error.component == "plant" and res.error.time == pytest.approx(0.3)
    assert "doStep over 0.005 s returned Discard" in res.error.message
    assert "half of it is below min_step = 0.004 s" in res.error.message
    assert res.time[-1] == pytest.approx(0.3)      # the rows up to the failed step are kept


def test_retry_is_refused_where_a_component_cannot_roll_back(fmus_built, tmp_path):
    path = write(tmp_path, _case(tmp_path, 0.006, state=False, step_retry=True))
    with pytest.raises(ScenarioError, match=r"step_retry: plant cannot be rolled back \(discard_lag\.fmu declares"):
        check_scenario(path)


def test_retry_with_a_loop_solves_it_at_the_midpoints(fmus_built, tmp_path):
    d = _case(tmp_path, 0.006, step_retry=True)
    d["components"]["sum"] = {"fmu": "sum", "inputs": {}}
    d["components"]["k4"] = {"fmu": "gain", "parameters": {"k": 4.0}}
    d["connections"] += [{"from": "out.y", "to": "sum.u1"}, {"from": "sum.y", "to": "k4.u"},
                         {"from": "k4.y", "to": "sum.u2"}]
    res = run_scenario(write(tmp_path, d))
    assert res.ok, res.error
    y = 2 * (1 - np.exp(-res.time / 0.5))
    np.testing.assert_allclose(res.signal("k4.y"), 0.8 * y, rtol=0, atol=1e-9)
    assert res.coupling["step_retries"]["count"] == 20
    assert res.coupling["algebraic_loops"]["solves"] == 101 + 1 + 20    # + the midpoints


def test_a_blocks_state_is_rolled_back_with_its_clock_and_inputs(tmp_path):
    # --no-fmi: the block's Python class, saved and restored as an FMU's state is
    from orchestration.master.execution import _PyComponent
    from orchestration.master.retry import Retrier

    st = check_scenario(write(tmp_path, scenario({"plant": {"fmu": "lag", "inputs": {"u": 1.0}}}, stop=1.0, step=0.1)),
                        no_fmi=True)
    comp = _PyComponent(st.components[0], 0.0, 1.0)
    comp.u[:] = 1.0
    retrier = Retrier([comp], ["plant"], 1e-3)
    retrier.slots[0].save(0.0)
    step = comp.make_step()
    step(0.0, 0.1)
    assert comp.block.x > 0 and comp.t == pytest.approx(0.1)
    comp.u[:] = 5.0
    retrier.slots[0].restore(0.0)
    assert (comp.block.x, comp.t, float(comp.u[0])) == (0.0, 0.0, 1.0)


def test_a_rolled_back_fmu_is_given_the_inputs_of_its_retried_steps(fmus_built, tmp_path):
    # pre (our lag, T = 0.2) -> plant (the C lag, T = 0.5, K = 2): plant's input changes every step,
    # so after a rollback the FMU holds the input of the previous tick, not the one last set
    build_discard_lag(tmp_path)
    d = scenario({"src": {"fmu": "step", "parameters": {"t_step": 0.0, "y0": 0.0, "y1": 1.0}},
                  "pre": {"fmu": "lag", "parameters": {"T": 0.2}},
                  "plant": {"fmu": "discard_lag.fmu",
                            "parameters": {"T": 0.5, "K": 2.0, "h_max": 0.006, "t_lo": 0.3, "t_hi": 0.5}}},
                 [("src.y", "pre.u"), ("pre.y", "plant.u")], stop=1.0, step=0.01, step_retry=True)
    res = run_scenario(write(tmp_path, d))
    assert res.ok, res.error
    assert res.coupling["step_retries"]["count"] == 20
    # plant, exactly: each (half) step from t with its input held at pre.y(t) = 1 - exp(-t / 0.2)
    x, want = 0.0, [0.0]
    for k in range(100):
        t = k * 0.01
        for t_s, dt in ([(t, 0.005), (t + 0.005, 0.005)] if 0.3 - 1e-9 <= t < 0.5 - 1e-9 else [(t, 0.01)]):
            a = np.exp(-dt / 0.5)
            x = x * a + 2.0 * (1 - np.exp(-t_s / 0.2)) * (1 - a)
        want.append(x)
    np.testing.assert_allclose(res.signal("plant.y"), want, rtol=0, atol=1e-12)
