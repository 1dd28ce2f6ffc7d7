"""`check`: every validation rule, each with its message; all problems reported at once."""
from __future__ import annotations

import pytest

from orchestration import ScenarioError, check_scenario
from orchestration.cli import main

from .helpers import scenario, toml_text, write


def good() -> dict:
    """A constant into a lag: the valid scenario every case below edits."""
    return scenario({"src": {"fmu": "constant", "parameters": {"value": 1.0}}, "plant": "lag"},
                    [("src.y", "plant.u")], stop=1.0, step=0.01, start=0.0)


def check(tmp_path, content):
    return check_scenario(write(tmp_path, content), no_fmi=True)


def problems(tmp_path, content) -> str:
    with pytest.raises(ScenarioError) as info:
        check(tmp_path, content)
    return str(info.value)


def test_good_scenario_passes(tmp_path):
    st = check(tmp_path, good())
    assert [c.name for c in st.components] == ["src", "plant"]


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match="no such scenario file"):
        check_scenario(tmp_path / "nope.toml")


def test_broken_toml(tmp_path):
    assert "broken TOML" in problems(tmp_path, "[simulation\nstop = 1")


def test_unknown_block_lists_available(tmp_path):
    d = good()
    d["components"]["plant"]["fmu"] = "lagg"
    msg = problems(tmp_path, d)
    assert "unknown block 'lagg' (did you mean lag?)" in msg and "available blocks:" in msg and "saturation_3" in msg


def test_unknown_component_in_connection_lists_components(tmp_path):
    d = good()
    d["connections"][0]["from"] = "srx.y"
    assert "unknown component 'srx' (did you mean 'src'?); components: src, plant" in problems(tmp_path, d)


def test_unknown_variable_lists_the_components_ports(tmp_path):
    d = good()
    d["connections"][0]["to"] = "plant.v"
    msg = problems(tmp_path, d)
    assert "plant has no variable 'v'" in msg and "its inputs: u" in msg


def test_input_used_as_source(tmp_path):
    d = good()
    d["connections"].append({"from": "plant.u", "to": "plant.u"})
    msg = problems(tmp_path, d)
    assert "plant.u is an input and cannot be a connection source (expected an output); its outputs: y" in msg


def test_input_driven_twice(tmp_path):
    d = scenario({"src": {"fmu": "constant", "parameters": {"value": 1.0}}, "src2": "constant", "plant": "lag"},
                 [("src.y", "plant.u"), ("src2.y", "plant.u")])
    assert "plant.u is driven twice: by src.y and by src2.y" in problems(tmp_path, d)


def test_unit_mismatch(tmp_path):
    # The generic blocks leave units unspecified, so the rule is checked on two declared units.
    from orchestration.fmi.describe import Interface, Variable
    from orchestration.master.scenario import Component, Connection, Scenario
    from orchestration.master.structure import resolve
    from pathlib import Path

    a = Interface("a", "python", "a")
    a.variables["y"] = Variable("y", 0, "output", "continuous", "Real", "m")
    a.output_deps["y"] = ()
    b = Interface("b", "python", "b")
    b.variables["u"] = Variable("u", 0, "input", "continuous", "Real", "rad")
    scen = Scenario(Path("x.toml"), 0.0, 1.0, 0.1, "gauss-seidel",
                    {"a": Component("a", "a", None, None), "b": Component("b", "b", None, None)},
                    [Connection("a.y", "b.u")], None, 1)
    probs: list[str] = []
    resolve(scen, {"a": a, "b": b}, True, probs)
    assert probs[0] == "connection a.y -> b.u: unit mismatch a.y [m] -> b.u [rad]"
    # An empty unit is "unspecified" and matches anything (OMSimulator #1428 reported a false mismatch).
    b.variables["u"].unit = ""
    probs = []
    resolve(scen, {"a": a, "b": b}, True, probs)
    assert probs == []


def test_unconnected_input_is_an_error_unless_set(tmp_path):
    d = good()
    del d["connections"]
    assert "plant: input u is not connected; connect it or set a value in [components.plant.inputs]" in problems(tmp_path, d)
    d["components"]["plant"]["inputs"] = {"u": 2.0}
    check(tmp_path, d)


@pytest.mark.parametrize("key,value,expected", [
    ("stop", -1.0, "expected stop > start"),
    ("stop", float("nan"), "expected a finite number of seconds"),
    ("step", 0.0, "expected a step > 0 s"),
    ("step", float("inf"), "expected a finite number of seconds"),
    ("step", 0.3, "not a whole number of steps"),
])
def test_bad_times(tmp_path, key, value, expected):
    d = good()
    d["simulation"][key] = value
    assert expected in problems(tmp_path, d)


@pytest.mark.parametrize("value", [0, 1.5, -2, "two"])
def test_step_multiple_must_be_a_positive_integer(tmp_path, value):
    d = good()
    d["components"]["plant"]["step_multiple"] = value
    assert "step_multiple: expected a positive integer" in problems(tmp_path, d)


def test_duplicate_component_names_are_refused(tmp_path):
    text = toml_text(good()) + '\n[components.plant]\nfmu = "lag"\n'
    assert "broken TOML" in problems(tmp_path, text)


def test_path_outside_project_and_scenario_folder(tmp_path):
    d = good()
    d["components"]["plant"]["fmu"] = "/etc/passwd.fmu"
    assert "outside the project and the scenario's folder" in problems(tmp_path, d)


def test_unknown_keys_and_parameters_with_suggestions(tmp_path):
    d = good()
    d["simulation"]["stpo"] = 3
    d["components"]["plant"]["parameters"] = {"TT": 1.0}
    msg = problems(tmp_path, d)
    assert "[simulation]: unknown key 'stpo' (did you mean 'stop'?)" in msg
    assert "plant has no parameter 'TT' (did you mean 'T'?); available: T, K, x0" in msg


def test_all_problems_are_reported_at_once(tmp_path):
    d = good()
    d["simulation"]["step"] = -1
    d["connections"][0]["to"] = "plant.w"
    d["components"]["extra"] = {"fmu": "nosuch"}
    msg = problems(tmp_path, d)
    assert "expected a step > 0 s" in msg and "unknown block 'nosuch'" in msg


def test_algebraic_loop_is_named_and_a_delay_breaks_it(tmp_path):
    d = scenario({"a": "gain", "b": {"fmu": "sum", "inputs": {"u2": 1.0}}},
                 [("a.y", "b.u1"), ("b.y", "a.u")], stop=1.0, step=0.1)
    msg = problems(tmp_path, d)
    assert "algebraic loop through a, b" in msg and "delay = 1" in msg
    d["connections"][1].update(delay=1, initial=0.0)
    check(tmp_path, d)


def test_plant_controller_pair_is_not_a_false_loop(tmp_path):
    # lag (state-only output) <-> gain (feedthrough): a per-FMU graph would call this a loop.
    d = scenario({"plant": "lag", "ctrl": "gain"}, [("plant.y", "ctrl.u"), ("ctrl.y", "plant.u")], stop=1.0, step=0.1)
    st = check(tmp_path, d)
    assert st.phase_a[0][0] == 0  # the plant's output is got first


def test_cli_check_exit_codes(tmp_path, capsys):
    good_path = write(tmp_path, good(), "good.toml")
    d = good()
    d["connections"][0]["to"] = "plant.v"
    bad = write(tmp_path, d, "bad.toml")
    assert main(["check", str(good_path), "--no-fmi"]) == 0
    assert main(["check", str(bad), "--no-fmi"]) == 2
    err = capsys.readouterr().err
    assert "plant has no variable 'v'" in err and "Traceback" not in err
    assert main(["check", str(tmp_path / "missing.toml")]) == 2
    assert main(["frobnicate"]) == 2


def test_plot_entries_must_be_recorded_outputs(tmp_path):
    d = good()
    d["output"] = {"variables": ["plant.y"], "plot": ["plant.y", "src.y"]}
    assert "[output].plot: 'src.y' is not a recorded output; recorded: plant.y" in problems(tmp_path, d)
    d["output"] = {"plot": ["plant.y", "src.y"]}
    check(tmp_path, d)


def test_unconnected_vector_input_is_named_by_its_port(tmp_path):
    d = scenario({"sat": "saturation_3", "src": "constant"}, [("src.y", "sat.u[2]")], stop=1.0, step=0.1)
    assert "sat: inputs u[1], u[3] are not connected" in problems(tmp_path, d)
    del d["connections"]
    assert "sat: input u is not connected" in problems(tmp_path, d)
