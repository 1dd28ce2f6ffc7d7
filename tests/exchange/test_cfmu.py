"""The C stand-in FMUs themselves: they build, pass fmpy validate and compute what they claim."""
from __future__ import annotations

import numpy as np
import pytest

from tests.core.helpers import scenario, write

from .cfmu import build_lag, build_saturation_1

pytestmark = pytest.mark.fmu


@pytest.fixture(scope="module")
def c_fmus(tmp_path_factory):
    d = tmp_path_factory.mktemp("cfmu")
    return build_lag(d), build_saturation_1(d)


def test_c_fmus_pass_fmpy_validate(c_fmus):
    from fmpy.validation import validate_fmu

    for fmu in c_fmus:
        assert validate_fmu(str(fmu)) == [], fmu.name


def test_c_lag_step_response_is_the_analytic_one(c_fmus, tmp_path, fmus_built):
    # Through our master, not fmpy.simulate_fmu: simulate_fmu re-points FMPy's process-wide logger
    # proxy at callbacks that die with the call, which later FMU log messages would then use.
    import shutil

    from orchestration import run_scenario

    shutil.copy(c_fmus[0], tmp_path)
    scen = write(tmp_path, scenario({"src": {"fmu": "step", "parameters": {"t_step": 0.0}},
                                     "plant": {"fmu": "lag_c.fmu", "parameters": {"T": 0.5, "K": 2.0}}},
                                    [("src.y", "plant.u")], stop=2.0, step=0.01), "step.toml")

    r = run_scenario(scen)
    assert r.ok, r.error
    # Exact ZOH discretisation of a constant input: the samples are the continuous response.
    np.testing.assert_allclose(r.signal("plant.y"), 2.0 * (1 - np.exp(-r.time / 0.5)), rtol=0, atol=1e-13)


def test_c_saturation_clips_and_reports_the_excess(c_fmus):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(c_fmus[1]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(c_fmus[1])), modelIdentifier="saturation_1_c",
                  instanceName="sat")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.setReal([vr["lower[1]"], vr["upper[1]"]], [-0.5, 0.5])
    s.enterInitializationMode()
    s.exitInitializationMode()
    got = []
    u = np.linspace(-1, 1, 9)
    for k, uk in enumerate(u):
        s.setReal([vr["u"]], [uk])
        got.append(s.getReal([vr["y"], vr["delta"]]))
        s.doStep(k * 0.1, 0.1)
    s.terminate()
    s.freeInstance()
    got = np.array(got)
    assert np.array_equal(got[:, 0], np.clip(u, -0.5, 0.5))
    assert np.array_equal(got[:, 1], np.clip(u, -0.5, 0.5) - u)
