"""sweep --format and the stored tables' column names (issue 27): each run's table is
runs/<key>.npz (names without units, a ``units`` array) and, as asked, the same table as CSV and
MAT beside it; a sweep stored before (NPZ names carrying their units) resumes and re-evaluates."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.io

from orchestration.cli import main
from orchestration.master.resultfiles import read_result
from orchestration.sweep import load_run_table, run_sweep

from .test_sweep import SMALL, _write

pytestmark = pytest.mark.fmu


def test_sweep_format_writes_each_run_s_table_in_each_format_equal_to_its_npz(fmus_built, tmp_path, capsys):
    path = _write(tmp_path, SMALL.format(extra=""))
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--workers", "1", "--out", str(out), "-q", "--no-plot",
                 "--format", "csv,mat"]) == 0
    res = run_sweep(path, workers=1, out_dir=out, progress=False)       # resumed: every run is done
    assert len(res.skipped) == 4
    for rec in res.records:
        labels, table = load_run_table(out, rec)
        assert labels == ["time", "src.y", "plant.y"]
        with np.load(out / rec["result"]) as z:
            assert list(z["units"]) == ["s", "", ""]
        key = rec["result"][len("runs/"):-len(".npz")]
        for fmt in ("csv", "mat"):
            cols, _units, data = read_result(out / "runs" / f"{key}.{fmt}")
            assert cols == labels and np.array_equal(data, table), fmt
        m = scipy.io.loadmat(out / "runs" / f"{key}.mat")
        assert np.array_equal(m["plant_y"][:, 0], table[:, 2])
    assert main(["sweep", str(path), "--out", str(out), "--format", "xls"]) == 2
    assert "--format: expected a comma-separated list of csv, npz, mat, h5, got 'xls'" in capsys.readouterr().err


def test_a_sweep_stored_with_units_in_its_npz_names_reevaluates_alike(fmus_built, tmp_path):
    path = _write(tmp_path, SMALL.format(extra=""))
    out = tmp_path / "out"
    first = run_sweep(path, workers=1, out_dir=out, progress=False)
    for rec in first.records:    # rewrite each table as the sweeps before issue 27 stored it
        labels, table = load_run_table(out, rec)
        np.savez_compressed(out / rec["result"], columns=np.array(["time [s]"] + labels[1:]), data=table)
    path.write_text(path.read_text() + 'y_peak = { fn = "max", signal = "plant.y" }\n', encoding="utf-8")
    again = run_sweep(path, workers=1, out_dir=out, progress=False)
    assert again.executed == [] and again.reevaluated == [0, 1, 2, 3]
    for old, new in zip(first.records, again.records):
        assert new["metrics"]["y_final"] == old["metrics"]["y_final"] and "y_peak" in new["metrics"]
