"""An FMU's request to end the simulation is a clean early end of the run, as FMPy treats it."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from orchestration import run_scenario
from orchestration.cli import main

from tests.core.helpers import scenario, write

REFMUS = Path(__file__).resolve().parents[1] / "data" / "refmus"


def _stair(tmp_path: Path, version: str) -> str:
    name = f"Stair{version[3]}.fmu"
    shutil.copy(REFMUS / version / "Stair.fmu", tmp_path / name)
    return name


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_the_stair_fmus_request_to_stop_at_9_s_ends_the_run_cleanly_as_fmpy_does(tmp_path, version, loop):
    import fmpy

    name = _stair(tmp_path, version)
    res = run_scenario(write(tmp_path, scenario({"s": name}, stop=10.0, step=0.2)))
    assert res.ok, res.error
    assert res.terminated is not None and res.terminated.component == "s"
    assert res.terminated.time == pytest.approx(8.8)
    assert res.termination_note.startswith("s asked to end the simulation in its step from t = 8.8 s (")
    assert "the run ended there cleanly at t = 9 s, every row kept" in res.termination_note
    ref = fmpy.simulate_fmu(str(tmp_path / name), fmi_type="CoSimulation", stop_time=10.0, output_interval=0.2,
                            output=["counter"])
    assert len(ref) == len(res.time) == 46
    np.testing.assert_allclose(res.time, ref["time"], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(res.signal("s.counter"), ref["counter"].astype(float))


def test_the_components_after_it_finish_the_step_and_the_last_row_is_recorded(fmus_built, tmp_path, loop):
    name = _stair(tmp_path, "fmi3")
    comps = {"s": name, "plant": {"fmu": "lag", "parameters": {"T": 0.5, "K": 1.0}}}
    early = run_scenario(write(tmp_path, scenario(comps, [("s.counter", "plant.u")], stop=10.0, step=0.2), "a.toml"))
    # the same loop stopped at 9 s by its stop time: the same rows, the lag included
    at9 = run_scenario(write(tmp_path, scenario(comps, [("s.counter", "plant.u")], stop=9.0, step=0.2), "b.toml"))
    assert early.ok and early.terminated is not None
    assert early.time[-1] == pytest.approx(9.0)
    np.testing.assert_array_equal(early.table, at9.table)
    assert early.signal("plant.y")[-1] != early.signal("plant.y")[-2]     # the lag took the last step


def test_the_command_exits_0_with_the_note_and_run_json_says_so(tmp_path, capsys, loop):
    name = _stair(tmp_path, "fmi2")
    out = tmp_path / "out"
    code = main(["run", str(write(tmp_path, scenario({"s": name}, stop=10.0, step=0.2))), "--out", str(out),
                 "--no-plot", "-q"])
    assert code == 0
    assert "note: s asked to end the simulation in its step from t = 8.8 s (fmi2DoStep returned Discard with " \
           "fmi2Terminated): the run ended there cleanly at t = 9 s" in capsys.readouterr().out
    info = json.loads((out / "run.json").read_text())
    assert info["ok"] is True and info["error"] is None
    assert info["terminated"]["component"] == "s" and info["terminated"]["time"] == pytest.approx(8.8)
    assert info["steps_done"] == 45
    assert (out / "scen.csv").read_text().strip().splitlines()[-1].split(",") == ["9", "10"]
