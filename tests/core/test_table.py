"""The table source (issue 25): named columns of a CSV or NPZ file, hold / linear / cubic
interpolation, extrapolation held or refused; its maths against closed forms, its errors by
message, and the block in a scenario as an FMU and without FMI (the file's path relative to the
scenario's folder, the columns' units from the header)."""
from __future__ import annotations

import os

import numpy as np
import pytest

from components.core.block import ParameterError
from components.generic.table import Table, read_table
from orchestration import run_scenario
from orchestration.cli import main
from orchestration.errors import ScenarioError
from orchestration.master.api import check_scenario

from tests.core.helpers import scenario, write

EXACT = 1e-12
T = np.arange(0.0, 4.0 + 0.5, 1.0)            # rows at 0, 1, 2, 3, 4 s


def _csv(tmp_path, name="tab.csv", times=T, header="time [s],cube [m],lin"):
    rows = "\n".join(f"{float(t)!r},{float(t) ** 3!r},{2 * float(t) + 1!r}" for t in times)
    p = tmp_path / name
    p.write_text(f"{header}\n{rows}\n", encoding="utf-8")
    return p


def test_hold_linear_and_cubic_against_closed_forms(tmp_path):
    f = str(_csv(tmp_path))
    hold, lin, cub = (Table(file=f, columns="cube, lin", interpolation=i) for i in ("hold", "linear", "cubic"))
    for t in np.linspace(0.0, 4.0, 17):
        assert hold.outputs(t, None)[0] == np.floor(t) ** 3          # the last row at or before t
        a, b = np.floor(min(t, 3.0)), np.floor(min(t, 3.0)) + 1
        chord = a ** 3 + (b ** 3 - a ** 3) * (t - a)                 # the chord between the rows around t
        assert lin.outputs(t, None)[0] == pytest.approx(chord, abs=EXACT)
        assert lin.outputs(t, None)[1] == pytest.approx(2 * t + 1, abs=EXACT)   # a line is its own interpolant
        assert cub.outputs(t, None)[0] == pytest.approx(t ** 3, abs=1e-9)  # not-a-knot reproduces a cubic
    assert list(lin.outputs(1.0, None)[2:]) == [0.0] * 6                # the outputs after the last column
    # a clock a rounding error short of a row counts as that row
    assert hold.outputs(3 * 0.1 * 10 - 1e-15, None)[0] == 27.0


def test_extrapolation_holds_or_refuses(tmp_path):
    f = str(_csv(tmp_path))
    held = Table(file=f, columns="lin")
    assert held.outputs(-1.0, None)[0] == 1.0 and held.outputs(9.0, None)[0] == 9.0
    strict = Table(file=f, columns="lin", extrapolation="error")
    assert strict.outputs(4.0, None)[0] == 9.0
    with pytest.raises(ValueError, match=r'^t = 4\.5 s is outside the table\'s times \[0, 4\] s \(extrapolation = "error"\)$'):
        strict.outputs(4.5, None)


def test_npz_in_both_layouts(tmp_path):
    own = tmp_path / "own.npz"
    np.savez(own, columns=np.array(["time [s]", "lin [m/s]"]), data=np.column_stack([T, 2 * T + 1]))
    named = tmp_path / "named.npz"
    np.savez(named, time=T, lin=2 * T + 1)
    for f in (own, named):
        assert Table(file=str(f), columns="lin").outputs(2.5, None)[0] == 6.0
    assert read_table(own).units == ["s", "m/s"]


@pytest.mark.parametrize("content, match", [
    ("time,a\n0,1\n1,2\n1,3\n", r"the time column 'time' must increase strictly; row 3 has t = 1 after 1"),
    ("time,a\n0,1\n1,x\n", r"cannot be read: could not convert string to float: 'x'"),
    ("time,a\n0,1\n1\n", r"row 2 has 1 values, the header 2 names"),
    ("time,a\n0,nan\n", r"row 1, column 'a' is nan \(expected a finite number\)"),
    ("", r"empty file"),
])
def test_bad_files_are_named(tmp_path, content, match):
    p = tmp_path / "bad.csv"
    p.write_text(content, encoding="utf-8")
    with pytest.raises(ParameterError, match=match):
        Table(file=str(p), columns="a")


def test_missing_column_wrong_file_and_choices(tmp_path):
    f = str(_csv(tmp_path))
    with pytest.raises(ParameterError, match=r"no column 'lim'; its columns: time, cube, lin"):
        Table(file=f, columns="lim")
    with pytest.raises(ParameterError, match=r"expected a \.csv or \.npz file, got '\.txt'"):
        (tmp_path / "t.txt").write_text("time,a\n0,1\n")
        Table(file=str(tmp_path / "t.txt"), columns="a")
    with pytest.raises(ParameterError, match=r"cannot be read"):
        (tmp_path / "t.npz").write_bytes(b"not a zip")
        Table(file=str(tmp_path / "t.npz"), columns="a")
    with pytest.raises(ParameterError, match=r"interpolation: expected one of hold, linear, cubic, got 'spline'"):
        Table(file=f, columns="lin", interpolation="spline")
    with pytest.raises(ParameterError, match=r"columns: expected at most 8 columns, got 9"):
        Table(file=f, columns=",".join(["lin"] * 9))


# -- in a scenario ---------------------------------------------------------------------------------
def _scen(tmp_path, **params):
    (tmp_path / "data").mkdir(exist_ok=True)
    _csv(tmp_path / "data")
    p = {"file": "data/tab.csv", "columns": "cube, lin", "interpolation": "cubic"} | params
    return write(tmp_path, scenario({"tab": {"fmu": "table", "parameters": p}}, stop=4.0, step=0.25,
                                    output={"variables": ["tab.y[1]", "tab.y[2]"]}))


@pytest.mark.parametrize("no_fmi", [False, True])
def test_a_table_in_a_scenario_with_its_path_from_the_scenario_folder(fmus_built, tmp_path, monkeypatch, no_fmi):
    path = _scen(tmp_path)
    monkeypatch.chdir(tmp_path / "data")          # not where the path is taken from
    st = check_scenario(path, no_fmi=no_fmi)
    assert st.column_names() == ["tab.y[1] [m]", "tab.y[2]"]      # the header's units
    res = run_scenario(path, no_fmi=no_fmi)
    assert res.ok, res.error
    np.testing.assert_allclose(res.signal("tab.y[1]"), res.time ** 3, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.signal("tab.y[2]"), 2 * res.time + 1, rtol=0, atol=EXACT)


def test_table_problems_are_found_by_check(fmus_built, tmp_path):
    with pytest.raises(ScenarioError, match=r"tab\.file: no such file: .*nothere\.csv"):
        check_scenario(_scen(tmp_path, file="nothere.csv"))
    with pytest.raises(ScenarioError, match=r"invalid parameters: table .*tab\.csv: no column 'cubic'; its columns: "
                                            r"time, cube, lin"):
        check_scenario(_scen(tmp_path, columns="cubic"))
    with pytest.raises(ScenarioError, match=r"tab\.file: .*data is not a regular file"):
        check_scenario(_scen(tmp_path, file="data"))


@pytest.mark.parametrize("no_fmi", [False, True])
def test_extrapolation_error_ends_the_run_with_exit_1(fmus_built, tmp_path, no_fmi, capsys):
    path = _scen(tmp_path, extrapolation="error", interpolation="linear")
    d = path.read_text().replace("stop = 4.0", "stop = 5.0")
    path.write_text(d)
    res = run_scenario(path, no_fmi=no_fmi)
    assert not res.ok and "is outside the table's times [0, 4] s" in str(res.error), res.error
    assert res.time[-1] == 4.0
    args = ["run", str(path), "--out", str(tmp_path / "out"), "--no-plot", "-q"] + (["--no-fmi"] if no_fmi else [])
    assert main(args) == 1
    assert os.path.exists(tmp_path / "out" / "scen.csv.partial")
