"""run --format csv,npz,mat,h5 and one set of column names (issue 27).

Every format is read back with its own library (numpy, scipy.io.loadmat, h5py) and compared with
the CSV, which holds every value to 17 significant digits and so reads back bit-identical: the
comparisons are exact. The column names are RunResult.columns everywhere; the units are a mapping
beside them (the CSV header alone keeps ``name [unit]``).
"""
from __future__ import annotations

import json
import re
import sys

import numpy as np
import pytest
import scipy.io

from orchestration import run_scenario
from orchestration.cli import main
from orchestration.errors import EXIT_FAIL, EXIT_OK, EXIT_USAGE, UsageError
from orchestration.files import LOCK_NAME
from orchestration.master.recorder import read_csv
from orchestration.master.resultfiles import (MATLAB_KEYWORDS, MATLAB_NAME_MAX, matlab_names, parse_formats,
                                              read_result, split_labels)

from tests.core.helpers import scenario, write

from orchestration.paths import PROJECT

AUV = PROJECT / "scenarios" / "auv" / "case1_ic1.toml"
STOP = 0.1
MATLAB_IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


@pytest.fixture(scope="module")
def auv_all(tmp_path_factory):
    """AUV Case 1 without FMI (units on its ports, vector ports: plant.b[1] in m), 0.1 s, in all four formats."""
    pytest.importorskip("h5py", reason="h5py is the optional hdf5 extra (pip install .[hdf5])")
    out = tmp_path_factory.mktemp("formats")
    res = run_scenario(AUV, no_fmi=True, stop=STOP, out_dir=out, formats="csv,npz,mat,h5")
    assert res.ok, res.error
    return res, out


def _csv(res):
    labels, table = read_csv(res.files["csv"])
    return labels, table


def test_every_format_holds_the_csv_exactly_under_the_result_s_column_names(auv_all):
    res, out = auv_all
    stem = AUV.stem
    assert {k: p.name for k, p in res.files.items()} == {f: f"{stem}.{f}" for f in ("csv", "npz", "mat", "h5")}
    labels, table = _csv(res)
    assert np.array_equal(table, res.table) and table.shape[0] == round(STOP / 0.01) + 1
    # the CSV keeps "name [unit]" in its header; split, it gives the result's names and units
    assert labels[0] == "time [s]" and "plant.b[1] [m]" in labels
    assert split_labels(labels) == (res.columns, res.units)
    with np.load(res.files["npz"]) as z:
        assert list(z["columns"]) == res.columns
        assert list(z["units"]) == [res.units[c] for c in res.columns]
        assert np.array_equal(z["data"], table)
    import h5py
    with h5py.File(res.files["h5"], "r") as f:
        assert list(f.keys()) == res.columns                      # one dataset per column, in order
        for i, c in enumerate(res.columns):
            assert np.array_equal(f[c][()], table[:, i]), c
            assert f[c].attrs["unit"] == res.units[c]
        assert list(f.attrs["columns"]) == res.columns
    info = json.loads((out / "run.json").read_text())
    assert info["units"] == res.units and info["units"]["plant.b[1]"] == "m"
    assert info["files"] == {f: f"{stem}.{f}" for f in ("csv", "npz", "mat", "h5")}


def test_the_mat_file_has_a_matlab_variable_per_column_and_the_name_table(auv_all):
    res, _out = auv_all
    _labels, table = _csv(res)
    m = scipy.io.loadmat(res.files["mat"])
    names = [str(c[0]) for c in m["names"].ravel()]
    assert [str(c[0]) for c in m["columns"].ravel()] == res.columns
    assert [str(c[0]) if c.size else "" for c in m["units"].ravel()] == [res.units[c] for c in res.columns]
    assert names[:2] == ["time", "ref_R_d_1"] and "plant_b_1" in names
    for i, n in enumerate(names):
        assert m[n].shape == (len(table), 1), n                   # a column vector
        assert np.array_equal(m[n][:, 0], table[:, i]), n
    assert len(set(names)) == len(names)
    # every reader: the same names, units and table as the CSV
    for fmt in ("npz", "mat", "h5"):
        cols, units, data = read_result(res.files[fmt])
        assert (cols, units) == (res.columns, res.units) and np.array_equal(data, table), fmt


@pytest.mark.parametrize("columns, expected", [
    (["time", "plant.y", "obs.x[3]"], ["time", "plant_y", "obs_x_3"]),
    (["a.b_c", "a.b.c", "a.b[c]"], ["a_b_c", "a_b_c_2", "a_b_c_3"]),        # unique after sanitising
    (["x.end", "_u.v", "9.q", "names", "k.for"], ["x_end", "x__u_v", "x_9_q", "names_2", "k_for"]),
])
def test_matlab_names_are_identifiers_matlab_accepts(columns, expected):
    assert matlab_names(columns) == expected


def test_matlab_names_stay_within_63_characters_and_unique():
    long = ["ctrl." + "k" * 80 + f"[{i}]" for i in range(12)] + ["end", "for", "if"]
    names = matlab_names(long)
    assert len(set(names)) == len(names) == len(long)
    for n in names:
        assert MATLAB_IDENTIFIER.fullmatch(n) and len(n) <= MATLAB_NAME_MAX and n not in MATLAB_KEYWORDS, n
    assert names[-3:] == ["end_", "for_", "if_"]


def test_the_default_is_csv_and_npz_as_before(tmp_path):
    out = tmp_path / "out"
    res = run_scenario(write(tmp_path, scenario({"src": "step"})), out_dir=out, no_fmi=True)
    assert sorted(p.name for p in out.iterdir()) == [LOCK_NAME, "run.json", "scen.csv", "scen.npz"]
    assert res.columns == ["time", "src.y"] and res.units == {"time": "s", "src.y": ""}


def test_without_csv_the_streamed_rows_are_removed_after_a_complete_run(tmp_path):
    out = tmp_path / "out"
    res = run_scenario(write(tmp_path, scenario({"src": "step"})), out_dir=out, no_fmi=True, formats=["mat"])
    assert sorted(p.name for p in out.iterdir()) == [LOCK_NAME, "run.json", "scen.mat"]
    assert res.csv_path is None and json.loads((out / "run.json").read_text())["csv"] is None


def _fault_loop(mode: int) -> dict:
    """step -> fault -> lag; mode 1: the fault block raises at t = 0.2 s."""
    return scenario({"src": {"fmu": "step", "parameters": {"t_step": 0.0, "y0": 0.0, "y1": 1.0}},
                     "fault": {"fmu": "fault", "parameters": {"t_fail": 0.2, "mode": mode}},
                     "plant": {"fmu": "lag", "parameters": {"T": 0.5, "K": 1.0}}},
                    [("src.y", "fault.u"), ("fault.y", "plant.u")], stop=0.5, step=0.001)


def test_a_failed_run_writes_every_format_as_partial_and_a_good_one_removes_them(tmp_path, capsys):
    pytest.importorskip("h5py", reason="h5py is the optional hdf5 extra (pip install .[hdf5])")
    out = tmp_path / "out"
    bad = write(tmp_path, _fault_loop(1))
    assert main(["run", str(bad), "--out", str(out), "--no-fmi", "-q", "--no-plot", "--format", "csv,mat,h5"]) \
        == EXIT_FAIL
    err = capsys.readouterr().err
    assert f"in {out / 'scen.csv.partial'}, scen.mat.partial and scen.h5.partial (named .partial" in err, err
    assert sorted(p.name for p in out.iterdir()) == [LOCK_NAME, "run.json", "scen.csv.partial", "scen.h5.partial",
                                                     "scen.mat.partial"]
    _cols, rows = read_csv(out / "scen.csv.partial")
    for name in ("scen.mat.partial", "scen.h5.partial"):
        assert np.array_equal(read_result(out / name)[2], rows), name
    assert rows[-1, 0] < 0.2 + 1e-9
    good = write(tmp_path, _fault_loop(0))
    assert main(["run", str(good), "--out", str(out), "--no-fmi", "-q", "--no-plot", "--format", "npz"]) == EXIT_OK
    assert sorted(p.name for p in out.iterdir()) == [LOCK_NAME, "run.json", "scen.npz"]


def test_an_unknown_format_is_bad_usage(tmp_path, capsys):
    scen = write(tmp_path, scenario({"src": "step"}))
    assert main(["run", str(scen), "--out", str(tmp_path / "o"), "--no-fmi", "--format", "csv,xlsx"]) == EXIT_USAGE
    assert "error: --format: expected a comma-separated list of csv, npz, mat, h5, got 'xlsx'" in capsys.readouterr().err
    with pytest.raises(UsageError, match="expected at least one of csv, npz, mat, h5"):
        parse_formats(" , ")


def test_h5_without_h5py_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "h5py", None)     # import h5py now raises ImportError
    with pytest.raises(UsageError, match=r"--format h5: needs the Python package h5py, which is not installed: "
                                         r"pip install 'marine-fmu\[hdf5\]'"):
        parse_formats("csv,h5")


def test_to_pandas_has_the_same_names_time_as_index_and_the_units(tmp_path):
    pd = pytest.importorskip("pandas", reason="pandas is the optional pandas extra (pip install .[pandas])")
    res = run_scenario(AUV, no_fmi=True, stop=STOP)
    df = res.to_pandas()
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == res.columns[1:] and df.index.name == "time"
    assert np.array_equal(df.index.to_numpy(), res.time)
    assert np.array_equal(df["plant.b[1]"].to_numpy(), res.signal("plant.b[1]"))
    assert df.attrs["units"] == res.units and df.attrs["units"]["plant.b[1]"] == "m"


def test_to_pandas_without_pandas_names_the_extra(tmp_path, monkeypatch):
    res = run_scenario(write(tmp_path, scenario({"src": "step"})), no_fmi=True)
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match=r"RunResult.to_pandas\(\) needs pandas, which is not installed: "
                                          r"pip install 'marine-fmu\[pandas\]'"):
        res.to_pandas()


def test_an_npz_of_before_with_units_in_its_names_still_reads(tmp_path):
    old = tmp_path / "old.npz"
    np.savez(old, columns=np.array(["time [s]", "plant.b[1] [m]", "sat.delta"]), data=np.eye(3))
    cols, units, data = read_result(old)
    assert cols == ["time", "plant.b[1]", "sat.delta"] and units == {"time": "s", "plant.b[1]": "m", "sat.delta": ""}
    assert np.array_equal(data, np.eye(3))
