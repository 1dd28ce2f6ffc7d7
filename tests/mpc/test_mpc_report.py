"""The seed-002 report runs end to end (no-FMI) and writes its tables and figures."""
from __future__ import annotations

import csv

import pytest


@pytest.mark.slow
def test_report_writes_tables_and_figures(tmp_path, capsys):
    from orchestration.reports import mpc

    assert mpc.main(["--no-fmi", "--out", str(tmp_path)]) == 0
    for name in ("metrics.csv", "constraints.csv", "sweep.csv", "bench.csv", "theta_dT1.png",
                 "case_a_states.png", "case_b_states.png", "case_a/case_a.csv", "case_b/case_b.csv"):
        assert (tmp_path / name).is_file(), name
    rows = {r[0]: r for r in csv.reader(open(tmp_path / "metrics.csv"))}
    assert rows["t_sp [s]"][1:] == ["20", "19", "19", "50", "50", "50"]
    assert "Timing metrics" in capsys.readouterr().out
