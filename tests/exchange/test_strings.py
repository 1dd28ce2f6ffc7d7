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
