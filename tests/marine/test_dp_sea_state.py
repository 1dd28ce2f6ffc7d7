"""scenarios/marine/dp_sea_state.toml (issue 26): the supply vessel in DP with observer, QP
allocation, thrusters, wind, waves and current in a stated sea state (H_s 2.5 m, T_p 8 s, wind
10 m/s, current 0.5 m/s). Acceptance: the checks of the marine report, with numbers measured once
on the scenario (2026-12-25): after 400 s a footprint of 0.531 m max and 0.177 m RMS radial
deviation from (5 m, 5 m), heading within 0.073 deg of 20 deg, every thruster below 35 % of its
limit, the QP always feasible, the observer within 0.185 m and 0.044 deg of the true pose."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from orchestration.master.api import run_scenario
from orchestration.reports.marine import DP_MAX_R, dp_footprint, dp_sea_state_checks

SCEN = Path(__file__).resolve().parents[2] / "scenarios" / "marine" / "dp_sea_state.toml"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    res = run_scenario(SCEN, no_fmi=True, out_dir=tmp_path_factory.mktemp("dps"))
    assert res.ok, res.error
    return res


def test_dp_sea_state_passes_its_acceptance_checks(run):
    checks = dp_sea_state_checks(run)
    assert len(checks) == 7 and all(ok for *_, ok in checks), checks
    r_max, r_rms, _ = dp_footprint(run)
    assert 0.2 < r_max and 0.05 < r_rms            # m: the sea moves the vessel, the footprint is not trivially 0
    thrust = np.abs(run.signal("thrusters.thrust"))
    assert thrust[run.time >= 400.0].min(axis=0).max() > 1e4   # N: the thrusters hold against the weather
    # the environment acts: mean wind and wave drift loads of the right sign (from ahead: X < 0)
    late = run.time >= 400.0
    assert run.signal("wind.tau_wind[1]")[late].mean() < -5e3
    assert run.signal("waves.tau_drift[1]")[late].mean() < -5e3


def test_the_footprint_check_fails_with_a_weak_dp_controller(tmp_path):
    res = run_scenario(SCEN, no_fmi=True, stop=800.0, out_dir=tmp_path,
                       overrides={"dp.w_n": [0.01, 0.01, 0.02]})
    assert res.ok, res.error
    assert dp_footprint(res)[0] > DP_MAX_R
    assert not dp_sea_state_checks(res)[0][-1]


@pytest.mark.fmu
def test_dp_sea_state_through_fmus_equals_the_no_fmi_run(fmus_built, tmp_path):
    a = run_scenario(SCEN, no_fmi=False, stop=60.0, fmu_dir=fmus_built, out_dir=tmp_path / "a")
    b = run_scenario(SCEN, no_fmi=True, stop=60.0, out_dir=tmp_path / "b")
    assert a.ok and b.ok, (a.error, b.error)
    np.testing.assert_array_equal(a.table, b.table)
