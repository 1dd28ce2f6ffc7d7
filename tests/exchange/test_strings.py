"""String variables per tick: a String output into a String input, recorded in run.json."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from orchestration import run_scenario
from orchestration.cli import main
from orchestration.master.api import check_scenario

from tests.core.helpers import scenario, write

REFMUS = Path(__file__).resolve().parents[1] / "data" / "refmus"


def _chain(tmp_path: Path, version: str, text: str = "hello, world") -> Path:
    name = f"Feedthrough{version[3]}.fmu"
    shutil.copy(REFMUS / version / "Feedthrough.fmu", tmp_path / name)
    return write(tmp_path, scenario(
        {"a": {"fmu": name, "inputs": {"String_input": text}}, "b": name, "c": name},
        [("a.String_output", "b.String_input"), ("b.String_output", "c.String_input")], stop=0.3, step=0.1,
        output={"variables": ["c.String_output", "b.String_output", "c.Int32_output"]}))


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_a_string_goes_along_a_chain_of_connections_and_is_recorded(tmp_path, version):
    p = _chain(tmp_path, version, "héllo, wörld")
    st = check_scenario(p)
    assert st.components[1].string_inputs == {"String_input": (0, "String_output")}
    assert "String_input" not in st.components[1].inputs          # not in the loop's float array
    res = run_scenario(p)
    assert res.ok, res.error
    assert res.columns == ["time", "c.Int32_output"]                # numbers only in the table
    assert res.strings == {"c.String_output": [(0.0, "héllo, wörld")], "b.String_output": [(0.0, "héllo, wörld")]}
    # without the connection, c keeps its start value
    data = json.loads(json.dumps(_data_without_second_link(p)))
    res2 = run_scenario(write(tmp_path, data, "one.toml"))
    assert res2.strings["c.String_output"] == [(0.0, "Set me!")]


def _data_without_second_link(p: Path) -> dict:
    from orchestration import toml_read
    data = toml_read.loads(p.read_text())
    data["connections"] = data["connections"][:1]
    return data


def test_run_json_holds_the_string_outputs_as_a_change_log(tmp_path):
    out = tmp_path / "out"
    assert main(["run", str(_chain(tmp_path, "fmi3")), "--out", str(out), "--no-plot", "-q"]) == 0
    info = json.loads((out / "run.json").read_text())
    assert info["strings"]["c.String_output"] == [{"time": 0.0, "value": "hello, world"}]


def test_string_outputs_not_listed_are_named_in_a_note(tmp_path):
    shutil.copy(REFMUS / "fmi2" / "Feedthrough.fmu", tmp_path / "Feedthrough2.fmu")
    st = check_scenario(write(tmp_path, scenario({"a": "Feedthrough2.fmu"}, stop=0.3, step=0.1)))
    assert any("a: output not recorded: String_output (String)" in n and "a String output listed in "
               "[output].variables is recorded in run.json" in n for n in st.notes), st.notes


def test_a_string_connection_round_trips_through_ssp(tmp_path):
    from orchestration.exchange.ssp_write import export_ssp

    p = _chain(tmp_path, "fmi3")
    ssp = export_ssp(p, tmp_path / "s.ssp")
    back = check_scenario(ssp)
    assert back.components[2].string_inputs == {"String_input": (1, "String_output")}


# -- FMI 3 arrays of Strings -----------------------------------------------------------------------
def _string_array_fmus(tmp_path: Path) -> None:
    """``src.fmu``: a String array output S of 3 elements and a Float64 output; ``dst.fmu``: a
    String array input T of 3 elements (neither is loaded: check and the unit test only)."""
    from tests.exchange.test_check_refuses import fake_fmu

    def xml(variables: str, outputs: str) -> str:
        return ('<?xml version="1.0"?><fmiModelDescription fmiVersion="3.0" modelName="m" instantiationToken="{1}">'
                '<CoSimulation modelIdentifier="m"/><ModelVariables>' + variables + '</ModelVariables><ModelStructure>'
                + outputs + '</ModelStructure></fmiModelDescription>')
    fake_fmu(tmp_path / "src.fmu", xml('<String name="S" valueReference="1" causality="output"><Dimension start="3"/>'
                                       '</String><Float64 name="y" valueReference="3" causality="output"/>',
                                       '<Output valueReference="1"/><Output valueReference="3"/>'),
             libs=("binaries/x86_64-linux/m.so",))
    fake_fmu(tmp_path / "dst.fmu", xml('<String name="T" valueReference="2" causality="input"><Dimension start="3"/>'
                                       '</String>', ""), libs=("binaries/x86_64-linux/m.so",))


def test_a_connection_into_an_array_of_strings_is_refused(tmp_path):
    """The master sets no array of Strings (a fixed value neither): the FMU would read every
    element of the array for each reference the set names, past the values it is given."""
    from orchestration.errors import ScenarioError

    _string_array_fmus(tmp_path)
    p = write(tmp_path, scenario({"a": "src.fmu", "b": "dst.fmu"}, [("a.S", "b.T")], stop=1.0, step=0.5))
    with pytest.raises(ScenarioError) as ei:
        check_scenario(p)
    assert "connection a.S -> b.T: T is an array of Strings, which this master does not set" in ei.value.problems


def test_an_element_of_an_array_of_strings_is_got_with_the_whole_array(tmp_path):
    """fmi3GetString of one reference of an array gives all its elements (FMI 3.0 2.2.6.2): a
    recorded String array (or one element of it) is got by one reference per array into a buffer
    of every element, as the numeric gets do. Named element by element, the FMU was asked for 3
    references of 3 elements each into a buffer of 3 (here a conformant FMU refuses that; one
    that does not check nValues writes past the buffer)."""
    import ctypes
    from types import SimpleNamespace

    from orchestration.fmi.arrays import sized
    from orchestration.fmi.describe import read_fmu
    from orchestration.fmi.typed import make_get_strings

    _string_array_fmus(tmp_path)
    itf, bad = sized(read_fmu(tmp_path / "src.fmu"))
    assert bad == [] and itf.arrays["S"] == ["S[1]", "S[2]", "S[3]"]
    texts, calls = [b"one", b"two", b"three"], []

    @ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t,
                      ctypes.POINTER(ctypes.c_char_p), ctypes.c_size_t)
    def get_string(_c, vrs, nvr, values, n_values):
        calls.append(([vrs[i] for i in range(nvr)], n_values))
        if any(vrs[i] != 1 for i in range(nvr)) or n_values != 3 * nvr:
            return 3                                    # fmi3Error: nValues does not fit the arrays
        for i in range(n_values):
            values[i] = texts[i % 3]
        return 0

    def check(status, call, t):
        assert status == 0, f"{call} returned {status}"
    inst = SimpleNamespace(fmi3=True, prefix="fmi3", _f={"fmi3GetString": get_string}, c=1,
                           cs=SimpleNamespace(itf=itf), vr={v.name: v.vr for v in itf.variables.values()}, check=check)
    assert make_get_strings(inst, ["S[1]", "S[2]", "S[3]"])(0.0) == ["one", "two", "three"]
    assert make_get_strings(inst, ["S[3]", "S[2]"])(0.0) == ["three", "two"]
    assert calls == [([1], 3), ([1], 3)]
