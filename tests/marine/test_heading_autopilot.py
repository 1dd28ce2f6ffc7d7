"""scenarios/marine/heading_autopilot.toml (issue 26): a Nomoto ship's heading autopilot from the
generic blocks (pid, rate_limiter as the steering machine, lowpass_2 as the wave filter) with
waves and a compass. Acceptance: the checks of the marine report (numbers measured once on the
scenario, 2026-12-25: error 1.50 deg from 300 s, 0.77 deg from 400 s, overshoot 3.06 deg, the rudder
at 2.3 deg/s exactly while it turns, 35 deg at most, RMS rate 0.022 deg/s in waves after 300 s),
and that each check fails on a loop broken in the way it guards against."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from orchestration.master.api import run_scenario
from orchestration.reports.marine import HA_RATE, heading_autopilot_checks

SCEN = Path(__file__).resolve().parents[2] / "scenarios" / "marine" / "heading_autopilot.toml"


def _run(tmp_path, name, stop=None, **overrides):
    res = run_scenario(SCEN, no_fmi=True, stop=stop, out_dir=tmp_path / name, overrides=overrides or None)
    assert res.ok, res.error
    return res


def _verdicts(res):
    return {what: ok for what, _, _, ok in heading_autopilot_checks(res)}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("ha"), "ha")


def test_heading_autopilot_passes_its_acceptance_checks(run):
    v = _verdicts(run)
    assert len(v) == 6 and all(v.values()), v
    delta = np.degrees(run.signal("rudder.y"))
    rate = np.abs(np.diff(delta)) / np.diff(run.time)
    assert rate.max() == pytest.approx(HA_RATE, rel=1e-9)   # the steering machine's limit is reached, not avoided
    assert np.degrees(run.signal("pid.u")).max() == pytest.approx(35.0)
    psi = np.degrees(run.signal("ship.psi"))
    assert abs(psi[-1] - 30.0) < 0.5                          # deg at 600 s


def test_the_rate_check_fails_without_the_rate_limiter(tmp_path):
    res = _run(tmp_path, "fast", **{"rudder.rising": 10.0, "rudder.falling": 10.0})
    assert not _verdicts(res)["largest rudder rate [deg/s]"]


def test_the_rudder_activity_check_fails_without_the_wave_filter(tmp_path):
    res = _run(tmp_path, "nofilt", **{"filt.wn": 50.0})          # 50 rad/s: no filtering of the wave yaw
    v = _verdicts(res)
    assert not v["RMS rudder rate after 300 s [deg/s]"], v


@pytest.mark.fmu
def test_heading_autopilot_through_fmus_equals_the_no_fmi_run(fmus_built, tmp_path):
    a = run_scenario(SCEN, no_fmi=False, stop=100.0, fmu_dir=fmus_built, out_dir=tmp_path / "a")
    b = run_scenario(SCEN, no_fmi=True, stop=100.0, out_dir=tmp_path / "b")
    assert a.ok and b.ok, (a.error, b.error)
    np.testing.assert_array_equal(a.table, b.table)
