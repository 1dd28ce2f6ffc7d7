"""Model exchange that misbehaves (issue 24): a state-event storm or a NaN derivative or event
indicator stops the run with a message naming the component, the variable where the model
description names one, and the time, instead of running for minutes or ending in CVode's "mxstep".
The FMUs are ``c/bad_me.c`` builds (``bad_fmus.build_bad_me``)."""
from __future__ import annotations

import shutil
import time

import pytest

from orchestration import run_scenario
from orchestration.errors import ScenarioError
from orchestration.fmi.model_exchange import MAX_EVENTS_PER_STEP
from tests.core.helpers import scenario, write

from .bad_fmus import build_bad_me

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc to build the C test FMUs")
BUDGET_S = 60.0      # --timeout of each run: without the guards they would run for minutes


def _run(tmp_path, fault: str, solver: str = "cvode", **extra):
    build_bad_me(tmp_path, fault)
    comp = {"fmu": f"bad_me_{fault}.fmu", "interface": "model-exchange", "solver": solver, **extra}
    if solver == "euler":
        comp["max_step"] = 0.001
    path = write(tmp_path, scenario({"m": comp}, stop=2.0, step=0.01, output={"interval": 1}))
    t0 = time.monotonic()
    res = run_scenario(path, timeout=BUDGET_S)
    return res, time.monotonic() - t0


def test_a_state_event_storm_stops_at_max_events_naming_the_indicator(tmp_path):
    """Before: a relay chattering every microsecond ran 10000 events per communication step, for
    minutes; now the documented default (MAX_EVENTS_PER_STEP) stops it in the step it starts in."""
    res, wall = _run(tmp_path, "storm")
    assert not res.ok and res.error.component == "m"
    assert str(res.error).startswith("m failed at t = 0.501")
    assert (f"a state-event storm: more than {MAX_EVENTS_PER_STEP} events in the communication step from "
            f"t = 0.5 s (event indicator 1 of 1 crossed zero {MAX_EVENTS_PER_STEP + 1} times") in res.error.message
    assert res.time[-1] == pytest.approx(0.5)        # every row before the step of the storm
    assert wall < BUDGET_S / 2


def test_max_events_is_a_component_setting(tmp_path):
    res, _wall = _run(tmp_path, "storm", max_events=20)
    assert "more than 20 events in the communication step from t = 0.5 s" in res.error.message
    assert "crossed zero 21 times" in res.error.message
    for bad in (0, 1.5, True):
        with pytest.raises(ScenarioError, match=r"\[components\.m\]\.max_events: expected a whole number of events "
                                                r">= 1, got"):
            _run(tmp_path, "storm", max_events=bad)


@pytest.mark.parametrize("solver", ["cvode", "euler"])
def test_a_nan_derivative_is_named_with_its_state(tmp_path, solver):
    """Before: CVode's "the right-hand side routine failed" / mxstep, naming no variable."""
    res, _wall = _run(tmp_path, "nan_der", solver)
    assert not res.ok and res.error.component == "m" and res.error.variable == "der(x)"
    assert "the derivative der(x) (of the state x) is nan (NaN/Inf) at t = " in res.error.message
    # CVode evaluates the model ahead of the communication point; the run's error is at the start
    # of the integration, where its rows end
    assert res.error.time == pytest.approx(res.time[-1])
    if solver == "euler":
        assert res.error.time == pytest.approx(0.5)


@pytest.mark.parametrize("solver", ["cvode", "euler"])
def test_a_nan_event_indicator_is_named(tmp_path, solver):
    res, _wall = _run(tmp_path, "nan_z", solver)
    assert not res.ok and res.error.component == "m"
    assert "event indicator 1 of 1 is nan (NaN/Inf) at t = " in res.error.message
    assert res.error.time == pytest.approx(res.time[-1]) and 0.45 < res.error.time <= 0.5
