"""The shipped marine scenarios of this project's environment, sensor, actuator and guidance
blocks, with their acceptance checks (issue 26)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from orchestration.master.api import run_scenario

SCEN = Path(__file__).resolve().parents[2] / "scenarios" / "marine"
WAVE_LEAK = 0.25          # std of the LF estimate / std of the measured deviation it filters
SETTLED = 300.0           # s, after the observer's transient
FMU_HORIZON = 60.0        # s of the FMU run compared with the no-FMI one


@pytest.fixture(scope="module")
def wave_filter(tmp_path_factory):
    res = run_scenario(SCEN / "wave_filter.toml", no_fmi=True, out_dir=tmp_path_factory.mktemp("wf"))
    assert res.ok, res.error
    return res


def test_wave_filter_observer_removes_the_wave_motion_from_gnss_and_compass(wave_filter):
    r = wave_filter
    late = r.time > SETTLED
    for meas, i in (("gnss.y[1]", 1), ("gnss.y[2]", 2), ("compass.y", 3)):
        y, est = r.signal(meas)[late], r.signal(f"obs.eta_hat[{i}]")[late]
        # the vessel's low-frequency position is the origin: what the estimate shows is leaked wave motion
        assert np.std(est) < WAVE_LEAK * np.std(y), (meas, np.std(est), np.std(y))
        assert np.std(r.signal(f"obs.eta_w_hat[{i}]")[late]) > 0.5 * np.std(r.signal(f"waves.eta_wf[{i}]")[late])


def test_wave_filter_dead_reckons_through_the_gnss_outage(wave_filter):
    r = wave_filter
    out = (r.time >= 600.0) & (r.time < 620.0)
    assert np.all(r.signal("gnss.valid")[out] == 0.0) and np.all(r.signal("gnss.valid")[r.time < 600.0] == 1.0)
    assert np.all(np.diff(r.signal("gnss.y[1]")[out]) == 0.0)          # the receiver holds its last fix
    after = (r.time >= 600.0) & (r.time < 700.0)
    assert np.abs(r.signal("obs.eta_hat[1]")[after]).max() < 1.0       # m: bounded, no jump at the fix's return
    assert np.abs(r.signal("obs.eta_hat[2]")[after]).max() < 1.0


@pytest.mark.fmu
def test_wave_filter_through_fmus_equals_the_no_fmi_run(fmus_built, tmp_path):
    a = run_scenario(SCEN / "wave_filter.toml", no_fmi=False, stop=FMU_HORIZON, fmu_dir=fmus_built,
                     out_dir=tmp_path / "a")
    b = run_scenario(SCEN / "wave_filter.toml", no_fmi=True, stop=FMU_HORIZON, out_dir=tmp_path / "b")
    assert a.ok and b.ok, (a.error, b.error)
    np.testing.assert_array_equal(a.table, b.table)
