"""An Integer output into an Enumeration input (issue 25): accepted, and each value checked
against the enumeration's items as the run goes. The Reference FMUs' Stair counts the seconds
(1, 2, 3, ... an Int32 output) into Feedthrough's Enumeration input, whose items are 1 and 2:
valid up to t = 1.5 s, refused at the first value 3 (t = 2 s), with the rows before it kept."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from orchestration import run_scenario
from orchestration.cli import main
from orchestration.master.api import check_scenario

from tests.core.helpers import scenario, write

REFMUS = Path(__file__).resolve().parents[1] / "data" / "refmus" / "fmi2"
STEP = 0.5


def _stair_into_enum(tmp_path: Path, stop: float) -> Path:
    for m in ("Stair", "Feedthrough"):
        shutil.copy(REFMUS / f"{m}.fmu", tmp_path / f"{m}.fmu")
    return write(tmp_path, scenario({"stair": "Stair.fmu", "ft": "Feedthrough.fmu"},
                                    [("stair.counter", "ft.Enumeration_input")], stop=stop, step=STEP,
                                    output={"variables": ["stair.counter", "ft.Enumeration_output"]}))


@pytest.mark.parametrize("loop", ["c", "python"])
def test_valid_integers_pass_into_the_enumeration(tmp_path, monkeypatch, loop):
    monkeypatch.setenv("MARINE_FMU_LOOP", loop)
    p = _stair_into_enum(tmp_path, 1.5)
    check_scenario(p)       # refused as lossy before issue 25
    res = run_scenario(p)
    assert res.ok, res.error
    counter = res.signal("stair.counter")
    np.testing.assert_array_equal(counter, [1, 1, 2, 2])
    np.testing.assert_array_equal(res.signal("ft.Enumeration_output"), counter)   # passed through as it is


@pytest.mark.parametrize("loop", ["c", "python"])
def test_a_value_that_is_no_item_stops_the_run_naming_it(tmp_path, monkeypatch, loop):
    monkeypatch.setenv("MARINE_FMU_LOOP", loop)
    res = run_scenario(_stair_into_enum(tmp_path, 5.0))
    assert not res.ok
    msg = str(res.error)
    assert msg == ("ft.Enumeration_input failed at t = 2 s: connection stair.counter -> ft.Enumeration_input: value 3 "
                   "is not an item of the enumeration Option (its items: 1 'Option 1', 2 'Option 2')"), msg
    np.testing.assert_array_equal(res.time, np.arange(0, 2, STEP))     # the rows before it are kept
    assert res.signal("ft.Enumeration_output")[-1] == 2


def test_the_command_exits_1_and_keeps_the_rows(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(_stair_into_enum(tmp_path, 5.0)), "--out", str(out), "--no-plot", "-q"]) == 1
    err = capsys.readouterr().err
    assert "value 3 is not an item of the enumeration Option" in err and "results up to t = 1.5 s" in err
