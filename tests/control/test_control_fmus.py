"""The control blocks through their FMUs and their no-FMI twins: the same results, String
parameters set by the master, the unit parameters checked, optional and unused inputs."""
from __future__ import annotations

import zipfile
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from orchestration import ScenarioError, check_scenario, run_scenario

from ..core.helpers import scenario, write


def _pi_loop(**ctrl) -> dict:
    """A set-point step into a PI on a first-order lag (zero on the plant's pole)."""
    return scenario({
        "ref": {"fmu": "step", "parameters": {"t_step": 0.0, "y1": 1.0, "unit": "rad"}},
        "ctrl": {"fmu": "pid", "parameters": {"Kp": 1.5, "Ki": 3.0, "unit_in": "rad", "unit": "N.m", **ctrl}},
        "plant": {"fmu": "transfer_function_sp",
                  "parameters": {"num": "4", "den": "1, 2", "unit_in": "N.m", "unit": "rad"}},
    }, [("ref.y", "ctrl.r"), ("plant.y", "ctrl.y"), ("ctrl.u", "plant.u")], stop=3.0, step=1e-3,
        output={"variables": ["plant.y", "ctrl.u", "ctrl.u_i"]})


def test_pid_loop_fmu_equals_no_fmi_and_the_analytic_response(fmus_built, tmp_path):
    # plant 4/(s + 2) = 2/(0.5 s + 1); PI 1.5 (1 + 2/s): closed loop 1 - exp(-6 t)
    path = write(tmp_path, _pi_loop())
    fmu, twin = run_scenario(path), run_scenario(path, no_fmi=True)
    assert fmu.ok and twin.ok, (fmu.error, twin.error)
    for name in ("plant.y", "ctrl.u", "ctrl.u_i"):
        assert np.array_equal(fmu.signal(name), twin.signal(name)), name
    y = fmu.signal("plant.y")
    assert np.max(np.abs(y - (1 - np.exp(-6.0 * fmu.time)))) < 5 * 1e-3 * 6.0
    assert fmu.units["plant.y"] == "rad" and fmu.units["ctrl.u"] == "N.m"


@pytest.mark.parametrize("no_fmi", [False, True])
def test_unit_parameters_make_check_refuse_deg_into_rad(fmus_built, tmp_path, no_fmi):
    d = _pi_loop()
    d["components"]["ref"]["parameters"]["unit"] = "deg"
    with pytest.raises(ScenarioError, match=r"connection ref\.y -> ctrl\.r: unit mismatch ref\.y \[deg\] -> ctrl\.r \[rad\]"):
        check_scenario(write(tmp_path, d), no_fmi=no_fmi)


def test_a_loop_of_generic_blocks_is_unit_checked(fmus_built, tmp_path):
    d = scenario({"src": {"fmu": "constant", "parameters": {"value": 1.0, "unit": "deg"}},
                  "k": {"fmu": "gain", "parameters": {"unit": "rad"}}}, [("src.y", "k.u")])
    with pytest.raises(ScenarioError, match=r"unit mismatch src\.y \[deg\] -> k\.u \[rad\]"):
        check_scenario(write(tmp_path, d))
    # the conversion declared on the connection is accepted, as for any declared units
    d["connections"][0]["factor"] = 0.017453292519943295
    st = check_scenario(write(tmp_path, d))
    assert st.components[1].itf.variables["u"].unit == "rad"


def test_without_a_unit_the_ports_declare_none(fmus_built):
    root = ET.fromstring(zipfile.ZipFile(fmus_built / "pid.fmu").read("modelDescription.xml"))
    svs = {sv.get("name"): sv for sv in root.find("ModelVariables")}
    assert svs["u"].find("Real").get("unit") is None           # "any" until the scenario gives one
    assert svs["unit"].find("String") is not None              # the String parameter that gives it
    assert svs["unit"].get("causality") == "parameter"


def test_string_parameters_reach_the_fmu_and_are_validated(fmus_built, tmp_path):
    d = scenario({"src": {"fmu": "step", "parameters": {"t_step": 0.0}},
                  "tf": {"fmu": "transfer_function", "parameters": {"num": "2", "den": "1, 3, 2"}}},
                 [("src.y", "tf.u")], stop=2.0, step=0.01)
    res = run_scenario(write(tmp_path, d))
    assert res.ok, res.error
    t = res.time
    np.testing.assert_allclose(res.signal("tf.y"), 1 - 2 * np.exp(-t) + np.exp(-2 * t), atol=1e-13)
    d["components"]["tf"]["parameters"]["num"] = "1, 2, 3, 4"
    with pytest.raises(ScenarioError, match=r"tf \(transfer_function\): invalid parameters: num: expected a proper"):
        check_scenario(write(tmp_path, d))


def test_sum_n_inputs_past_its_signs_are_not_asked_for_and_refused_when_connected(fmus_built, tmp_path):
    d = scenario({"a": {"fmu": "constant", "parameters": {"value": 2.0}},
                  "b": {"fmu": "constant", "parameters": {"value": 5.0}},
                  "s": {"fmu": "sum_n", "parameters": {"signs": "+-"}}},
                 [("a.y", "s.u1"), ("b.y", "s.u2")], stop=0.1, step=0.1)
    res = run_scenario(write(tmp_path, d))
    assert res.ok and res.signal("s.y")[0] == -3.0
    d["connections"].append({"from": "a.y", "to": "s.u4"})
    with pytest.raises(ScenarioError, match=r"s\.u4: connected from a\.y, but s \(sum_n\) does not use this input"):
        check_scenario(write(tmp_path, d))


def test_a_reset_input_may_stay_unconnected_but_a_signal_input_may_not(fmus_built, tmp_path):
    d = scenario({"i": {"fmu": "integrator", "inputs": {"u": 2.0}}}, stop=1.0, step=0.1)
    res = run_scenario(write(tmp_path, d), no_fmi=True)
    assert res.ok and res.signal("i.y")[-1] == pytest.approx(2.0)
    del d["components"]["i"]["inputs"]
    with pytest.raises(ScenarioError, match=r"i: input u is not connected"):
        check_scenario(write(tmp_path, d))
