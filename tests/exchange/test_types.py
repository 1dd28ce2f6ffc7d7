"""Every scalar FMI type in a slot (issue 12): the interface, the checks, the values given.

The Modelica Reference FMUs in ``tests/data/refmus`` carry one port of every type (Feedthrough),
an Integer output alone (Stair, Resource); the widening rules and the value checks are tested on
the rule functions and on small model descriptions.
"""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from orchestration import run_scenario
from orchestration.errors import ScenarioError
from orchestration.fmi.describe import read_fmu
from orchestration.fmi.vartypes import convert, widening_problem
from orchestration.master.api import check_scenario

from tests.core.helpers import scenario, write

pytestmark = pytest.mark.fmu

REFMUS = Path(__file__).resolve().parents[1] / "data" / "refmus"
OPTION = {"Option 1": 1, "Option 2": 2}


def beside(tmp_path: Path, *fmus: str) -> None:
    """Copy Reference FMUs ("fmi2/Stair") next to the scenario, named "Stair2.fmu" / "Stair3.fmu"."""
    for f in fmus:
        version, name = f.split("/")
        shutil.copy(REFMUS / version / f"{name}.fmu", tmp_path / f"{name}{version[-1]}.fmu")


def problems(path: Path, **kw) -> list[str]:
    with pytest.raises(ScenarioError) as ei:
        check_scenario(path, **kw)
    return ei.value.problems


# -- the interface: types as the FMU declares them ------------------------------------------------
def test_fmi3_types_are_kept_as_declared():
    itf = read_fmu(REFMUS / "fmi3" / "Feedthrough.fmu")
    v = itf.variables
    assert (v["Float32_continuous_input"].fmi_type, v["Float32_continuous_input"].machine_type) == ("Float32", "Float32")
    assert v["UInt16_output"].fmi_type == "UInt16" and v["Int64_input"].machine_type == "Int64"
    assert v["String_input"].start == "Set me!"
    assert itf.items(v["Enumeration_input"]) == OPTION
    assert not itf.unsupported, itf.unsupported


def test_fmi2_types_map_to_their_machine_types():
    v = read_fmu(REFMUS / "fmi2" / "Feedthrough.fmu").variables
    assert [v[n].machine_type for n in ("Float64_continuous_input", "Int32_input", "Boolean_input",
                                         "String_input", "Enumeration_input")] == \
        ["Float64", "Int32", "Boolean", "String", "Enumeration"]
    assert v["Boolean_input"].start is False


def test_fmi3_array_dimensions_name_their_structural_parameter():
    v = read_fmu(REFMUS / "fmi3" / "StateSpace.fmu").variables
    assert v["A"].dims == ("n", "n") and v["u"].dims == ("m",)


def _info(fmu: Path, pipe_to_head: bool = False) -> subprocess.CompletedProcess:
    cmd = f"{sys.executable} -m orchestration info {fmu}" + (" | head -3" if pipe_to_head else "")
    return subprocess.run(cmd, shell=True, capture_output=True, text=True, timeout=60)


def test_info_shows_fmi3_types_items_and_dimensions():
    out = _info(REFMUS / "fmi3" / "Feedthrough.fmu").stdout
    assert "Int16_output" in out and " Int16 " in out and " Float32 " in out
    assert "[items: Option 1 = 1, Option 2 = 2]" in out
    assert "Float64[n,n]" in _info(REFMUS / "fmi3" / "StateSpace.fmu").stdout


def test_info_piped_into_head_ends_quietly():
    res = _info(REFMUS / "fmi3" / "Feedthrough.fmu", pipe_to_head=True)
    assert len(res.stdout.splitlines()) == 3
    assert "BrokenPipeError" not in res.stderr and "Traceback" not in res.stderr, res.stderr


# -- the rules ----------------------------------------------------------------------------------
@pytest.mark.parametrize("src, dst", [
    ("Float64", "Float64"), ("Int32", "Float64"), ("UInt32", "Float64"), ("Boolean", "Float64"),
    ("Enumeration", "Float64"), ("Float32", "Float64"), ("Int16", "Float32"), ("Int8", "Int16"),
    ("UInt8", "Int16"), ("Boolean", "Int8"), ("Enumeration", "Int32"), ("String", "String"),
])
def test_widening_connections_are_accepted(src, dst):
    items = OPTION if "Enumeration" in (src, dst) else None
    assert widening_problem(src, items, dst, items) is None


@pytest.mark.parametrize("src, dst, why", [
    ("Float64", "Float32", "fewer significant bits"), ("Float64", "Int32", "without rounding"),
    ("Int64", "Float64", r"beyond 2\^53"), ("Int32", "Float32", r"beyond 2\^24"),
    ("Int16", "Int8", "narrower"), ("UInt32", "Int32", "narrower"), ("Int8", "UInt8", "narrower"),
    ("Int32", "Boolean", "narrower"), ("String", "Float64", "equal types"), ("Float64", "String", "equal types"),
    ("Int32", "Enumeration", "not every value"),
])
def test_lossy_connections_are_refused(src, dst, why):
    problem = widening_problem(src, OPTION if src == "Enumeration" else None, dst, OPTION if dst == "Enumeration" else None)
    assert problem is not None and re.search(why, problem), problem


def test_an_enumeration_connects_only_into_one_that_has_its_items():
    assert widening_problem("Enumeration", OPTION, "Enumeration", {**OPTION, "Option 3": 3}) is None
    assert "not every value" in widening_problem("Enumeration", {**OPTION, "Option 3": 3}, "Enumeration", OPTION)


@pytest.mark.parametrize("mtype, value, want", [
    ("Int8", -128, -128), ("UInt64", 2**64 - 1, 2**64 - 1), ("Boolean", True, True), ("String", "hi", "hi"),
    ("Enumeration", "Option 2", 2), ("Enumeration", 1, 1), ("Float32", 1.5, 1.5), ("Float64", 3, 3),
])
def test_values_of_every_type_are_accepted(mtype, value, want):
    got, problem = convert("p", mtype, mtype, value, OPTION)
    assert problem is None and got == want and type(got) is type(want)


@pytest.mark.parametrize("mtype, value, match", [
    ("Int8", 128, r"p is Int8, got 128; expected an integer in \[-128, 127\]"),
    ("UInt16", -1, r"expected an integer in \[0, 65535\]"),
    ("Int32", 1.5, r"p is Int32, got 1\.5; expected an integer"),
    ("Int32", True, "expected an integer"),
    ("Boolean", 1, r"p is Boolean \(true/false\), got 1"),
    ("String", 3, "expected a text in quotes"),
    ("Enumeration", "Option 3", r"expected one of its items by name or by value: 'Option 1' = 1, 'Option 2' = 2"),
    ("Enumeration", 7, "expected one of its items"),
    ("Float32", 1e39, "within the range of a Float32"),
    ("Float64", "x", r"p is Float64, got 'x'; expected a number"),
    ("Binary", "666f6f", "Binary values .* are not exchanged"),
])
def test_values_outside_the_type_are_refused(mtype, value, match):
    got, problem = convert("p", mtype, mtype, value, OPTION)
    assert got is None and re.search(match, problem), problem


def test_declared_min_and_max_bound_a_value():
    assert convert("p", "Int32", "Int32", 11, None, 1, 10)[1] == \
        "p is Int32, got 11; expected a value in its declared [min, max] = [1, 10]"
    assert convert("p", "Int32", "Int32", 10, None, 1, 10) == (10, None)


# -- check: unconnected inputs of a third-party FMU keep their start values -----------------------
@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_feedthrough_alone_passes_check_with_its_inputs_noted(tmp_path, version):
    beside(tmp_path, f"{version}/Feedthrough")
    st = check_scenario(write(tmp_path, scenario({"ft": f"Feedthrough{version[-1]}.fmu"})))
    note = next(n for n in st.notes if "not connected" in n)
    assert note.startswith(f"ft: inputs of Feedthrough{version[-1]}.fmu not connected, they keep their start value: ")
    assert "Boolean_input = false" in note and "String_input = 'Set me!'" in note and "Enumeration_input = 1" in note


def test_stair_alone_passes_check(tmp_path):
    beside(tmp_path, "fmi2/Stair")
    st = check_scenario(write(tmp_path, scenario({"s": "Stair2.fmu"}, stop=10.0, step=0.5)))
    assert st.components[0].itf.variables["counter"].machine_type == "Int32"


def test_unconnected_input_of_our_block_is_still_a_problem(tmp_path, fmus_built):
    p = write(tmp_path, scenario({"plant": "lag"}))
    assert "plant: input u is not connected; connect it or set a value in [components.plant.inputs]" in problems(p)


def test_check_command_prints_the_notes(tmp_path, capsys):
    from orchestration.cli import main

    beside(tmp_path, "fmi2/Feedthrough")
    assert main(["check", str(write(tmp_path, scenario({"ft": "Feedthrough2.fmu"})))]) == 0
    assert "  note: ft: inputs of Feedthrough2.fmu not connected" in capsys.readouterr().out


def test_lossy_connection_is_refused_with_both_types(tmp_path):
    beside(tmp_path, "fmi3/Feedthrough")
    p = write(tmp_path, scenario({"a": "Feedthrough3.fmu", "b": "Feedthrough3.fmu"},
                                 [("a.Float64_continuous_output", "b.Float32_continuous_input"),
                                  ("a.Int32_output", "b.Int16_input")]))
    got = problems(p)
    assert any(q.startswith("connection a.Float64_continuous_output -> b.Float32_continuous_input: type mismatch "
                            "Float64_continuous_output (Float64) -> Float32_continuous_input (Float32)") for q in got), got
    assert any("type mismatch Int32_output (Int32) -> Int16_input (Int16): the destination's range is narrower" in q
               for q in got), got


def test_binary_input_is_refused_by_name_where_a_value_is_given(tmp_path):
    beside(tmp_path, "fmi3/Feedthrough")
    p = write(tmp_path, scenario({"ft": {"fmu": "Feedthrough3.fmu", "inputs": {"Binary_input": "00"}}}))
    assert ("[components.ft.inputs]: Binary_input is Binary: Binary values (byte strings) are not exchanged by "
            "this master") in problems(p)


# -- parameters of every type, in the file and in --set -------------------------------------------
def _typed_params_fmu(tmp_path: Path) -> str:
    from .test_check_refuses import fake_fmu, fmi3_xml

    v = ('<Int8 name="n" valueReference="1" causality="parameter" variability="fixed" start="0"/>'
         '<UInt16 name="k" valueReference="2" causality="parameter" variability="fixed" start="1" min="1" max="100"/>'
         '<Boolean name="on" valueReference="3" causality="parameter" variability="fixed" start="false"/>'
         '<Float32 name="g" valueReference="4" causality="parameter" variability="fixed" start="1"/>'
         '<Float64 name="y" valueReference="5" causality="output"/>')
    fake_fmu(tmp_path / "typed.fmu", fmi3_xml(v), libs=("binaries/x86_64-linux/m.so",))
    return "typed.fmu"


def test_parameters_of_every_type_are_checked_against_their_type(tmp_path):
    fmu = _typed_params_fmu(tmp_path)
    good = check_scenario(write(tmp_path, scenario({"x": {"fmu": fmu, "parameters": {"n": -5, "k": 100, "on": True, "g": 0.5}}})))
    assert {v.name: val for v, val in good.components[0].params} == {"n": -5, "k": 100, "on": True, "g": 0.5}
    bad = problems(write(tmp_path, scenario({"x": {"fmu": fmu, "parameters": {"n": 200, "k": 0, "on": 1, "g": 1e40}}})))
    assert bad == [
        "[components.x.parameters]: n is Int8, got 200; expected an integer in [-128, 127] (Int8)",
        "[components.x.parameters]: k is UInt16, got 0; expected a value in its declared [min, max] = [1, 100]",
        "[components.x.parameters]: on is Boolean (true/false), got 1",
        "[components.x.parameters]: g is Float32, got 1e+40; expected a number within the range of a Float32 "
        "(+-3.402823e+38)",
    ]


def test_set_on_the_command_line_is_checked_the_same_way(tmp_path):
    from orchestration.cli import _parse_value

    fmu = _typed_params_fmu(tmp_path)
    p = write(tmp_path, scenario({"x": fmu}))
    assert problems(p, overrides={"x.n": _parse_value("-129")}) == \
        ["[components.x.parameters]: n is Int8, got -129; expected an integer in [-128, 127] (Int8)"]
    assert problems(p, overrides={"x.on": _parse_value("yes")}) == \
        ["[components.x.parameters]: on is Boolean (true/false), got 'yes'"]
    assert check_scenario(p, overrides={"x.on": _parse_value("true")}).components[0].params[0][1] is True
    assert _parse_value('"Option 2"') == "Option 2" and _parse_value("Fast") == "Fast"


# -- run: a third-party FMU with inputs left at their start values --------------------------------
@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_feedthrough_runs_beside_our_blocks_with_its_other_inputs_at_start(tmp_path, fmus_built, version, loop):
    beside(tmp_path, f"{version}/Feedthrough")
    ft = f"Feedthrough{version[-1]}.fmu"
    p = write(tmp_path, scenario({"src": {"fmu": "step", "parameters": {"t_step": 0.5, "y0": 0.0, "y1": 2.5}},
                                  "ft": ft, "plant": {"fmu": "lag", "parameters": {"T": 0.5, "K": 1.0}}},
                                 [("src.y", "ft.Float64_continuous_input"), ("ft.Float64_continuous_output", "plant.u")],
                                 stop=1.0, step=0.1,
                                 output={"variables": ["src.y", "ft.Float64_continuous_output", "plant.y"]}))
    res = run_scenario(p)
    assert res.ok, res.error
    assert (res.signal("ft.Float64_continuous_output") == res.signal("src.y")).all()
    assert res.signal("plant.y")[-1] > 0.5


# -- run: every numeric type through connections, fixed values and the record --------------------
FMI2_TYPED = {"Int32": 7, "Boolean": True, "Enumeration": "Option 2"}
FMI3_TYPED = {"Float32": 0.25, "Int8": -7, "UInt8": 200, "Int16": -30000, "UInt16": 60000, "Int32": -2**31,
              "UInt32": 2**32 - 1, "Int64": -2**53, "UInt64": 2**53, "Boolean": True, "Enumeration": 2}


def _expected(value) -> float:
    return {"Option 2": 2.0, True: 1.0}.get(value, value) if isinstance(value, (str, bool)) else float(value)


@pytest.mark.parametrize("version, typed", [("fmi2", FMI2_TYPED), ("fmi3", FMI3_TYPED)])
def test_every_type_flows_from_one_feedthrough_into_another(tmp_path, fmus_built, version, typed, loop):
    """a's inputs take fixed values of every type; a's outputs drive b's inputs of the same type;
    b's outputs are recorded, and a's Int32 output widens into our lag's Real input."""
    beside(tmp_path, f"{version}/Feedthrough")
    ft = f"Feedthrough{version[-1]}.fmu"
    port = {t: ("Float32_discrete" if t == "Float32" else t) for t in typed}
    inputs = {f"{port[t]}_input": v for t, v in typed.items()}
    inputs["String_input"] = "set by the scenario"
    conns = [(f"a.{port[t]}_output", f"b.{port[t]}_input") for t in typed]
    conns.append(("a.Int32_output", "plant.u"))
    p = write(tmp_path, scenario({"a": {"fmu": ft, "inputs": inputs}, "b": ft,
                                  "plant": {"fmu": "lag", "parameters": {"T": 1.0, "K": 1.0}}}, conns,
                                 stop=0.5, step=0.1,
                                 output={"variables": [f"b.{port[t]}_output" for t in typed] + ["plant.y"]}))
    res = run_scenario(p)
    assert res.ok, res.error
    for t, v in typed.items():
        got = res.signal(f"b.{port[t]}_output")
        assert (got == _expected(v)).all(), (t, got)
    # the lag integrates the widened Int32 (-2^31 in FMI 3, 7 in FMI 2): it moved towards it
    y = res.signal("plant.y")
    assert y[0] == 0.0 and np.sign(y[-1]) == np.sign(_expected(typed["Int32"])) and y[-1] != 0.0


def test_our_block_drives_a_third_party_real_and_receives_its_integer(tmp_path, fmus_built, loop):
    beside(tmp_path, "fmi3/Feedthrough")
    p = write(tmp_path, scenario({"src": {"fmu": "step", "parameters": {"t_step": 0.25, "y0": 0.0, "y1": 3.0}},
                                  "ft": {"fmu": "Feedthrough3.fmu", "inputs": {"UInt16_input": 9}},
                                  "plant": {"fmu": "lag", "parameters": {"T": 0.5, "K": 1.0}}},
                                 [("src.y", "ft.Float64_discrete_input"), ("ft.UInt16_output", "plant.u")],
                                 stop=0.5, step=0.05,
                                 output={"variables": ["ft.Float64_discrete_output", "ft.UInt16_output", "plant.y"]}))
    res = run_scenario(p)
    assert res.ok, res.error
    assert res.signal("ft.Float64_discrete_output")[-1] == 3.0 and (res.signal("ft.UInt16_output") == 9.0).all()
    assert 0.0 < res.signal("plant.y")[-1] < 9.0


def test_a_real_output_of_our_block_into_an_integer_input_is_refused(tmp_path, fmus_built):
    beside(tmp_path, "fmi2/Feedthrough")
    p = write(tmp_path, scenario({"src": "step", "ft": "Feedthrough2.fmu"}, [("src.y", "ft.Int32_input")]))
    assert ("connection src.y -> ft.Int32_input: type mismatch y (Real) -> Int32_input (Integer): a float does "
            "not fit an integer without rounding") in problems(p)


def test_a_string_connects_only_to_a_string_without_delay(tmp_path):
    beside(tmp_path, "fmi2/Feedthrough")
    p = write(tmp_path, scenario({"a": "Feedthrough2.fmu", "b": "Feedthrough2.fmu"},
                                 [("a.String_output", "b.Float64_continuous_input")]))
    with pytest.raises(ScenarioError, match=r"type mismatch String_output \(String\) -> Float64_continuous_input "
                                            r"\(Real\): only equal types"):
        check_scenario(p)
    p = write(tmp_path, scenario({"a": "Feedthrough2.fmu", "b": "Feedthrough2.fmu"},
                                 [("a.String_output", "b.String_input", {"delay": 1})]))
    with pytest.raises(ScenarioError, match=r"a String connection takes no delay and no transformation"):
        check_scenario(p)


def test_a_64_bit_value_the_loop_cannot_hold_exactly_is_refused(tmp_path):
    beside(tmp_path, "fmi3/Feedthrough")
    p = write(tmp_path, scenario({"ft": {"fmu": "Feedthrough3.fmu", "inputs": {"Int64_input": 2**53 + 1}}}))
    assert ("[components.ft.inputs]: Int64_input is Int64, got 9007199254740993; expected a value within +-2^53 "
            "(exact in the master's value array)") in problems(p)


def test_enumeration_input_by_an_unknown_name_is_refused_with_its_items(tmp_path):
    beside(tmp_path, "fmi2/Feedthrough")
    p = write(tmp_path, scenario({"ft": {"fmu": "Feedthrough2.fmu", "inputs": {"Enumeration_input": "Option 9"}}}))
    assert ("[components.ft.inputs]: Enumeration_input is Enumeration, got 'Option 9'; expected one of its items "
            "by name or by value: 'Option 1' = 1, 'Option 2' = 2") in problems(p)


# -- alone, against FMPy's own co-simulation of the same FMU --------------------------------------
@pytest.mark.parametrize("fmu, var, stop, step", [
    ("fmi2/Stair", "counter", 8.0, 0.2), ("fmi3/Stair", "counter", 8.0, 0.2),   # it asks to stop at 9 s
    ("fmi2/Resource", "y", 1.0, 0.1), ("fmi3/Resource", "y", 1.0, 0.1),
])
def test_integer_outputs_alone_equal_fmpy_simulate_fmu(tmp_path, fmu, var, stop, step):
    import fmpy

    beside(tmp_path, fmu)
    name = f"{fmu.split('/')[1]}{fmu[3]}.fmu"
    res = run_scenario(write(tmp_path, scenario({"m": name}, stop=stop, step=step)))
    assert res.ok, res.error
    assert res.columns == ["time", f"m.{var}"]
    ref = fmpy.simulate_fmu(str(tmp_path / name), fmi_type="CoSimulation", stop_time=stop, output_interval=step,
                            output=[var])
    assert len(ref) == len(res.time)
    np.testing.assert_allclose(res.time, ref["time"], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(res.signal(f"m.{var}"), ref[var].astype(float))
    assert res.signal(f"m.{var}")[-1] != res.signal(f"m.{var}")[0] or var == "y"


def test_a_scenario_with_inputs_left_at_start_exports_to_ssp_and_runs_back(tmp_path):
    from orchestration.exchange.ssp_write import export_ssp

    beside(tmp_path, "fmi2/Feedthrough")
    p = write(tmp_path, scenario({"a": {"fmu": "Feedthrough2.fmu", "inputs": {"Float64_continuous_input": 2.0}},
                                  "b": "Feedthrough2.fmu"},
                                 [("a.Float64_continuous_output", "b.Float64_discrete_input")], stop=0.3, step=0.1,
                                 output={"variables": ["b.Float64_discrete_output"]}))
    ssp = export_ssp(p, tmp_path / "ft.ssp")
    res = run_scenario(ssp)
    assert res.ok, res.error
    assert (res.signal("b.Float64_discrete_output") == 2.0).all()
