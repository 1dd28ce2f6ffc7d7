"""The marine report (``make marine``) runs end to end and writes its tables and figures."""
from __future__ import annotations

import csv

import pytest


@pytest.mark.slow
def test_report_writes_tables_and_figures(tmp_path, capsys):
    from orchestration.reports import marine

    assert marine.main(["--no-fmi", "--out", str(tmp_path)]) == 0
    for name in ("acceptance.csv", "reproduction.csv", "supply_dp.png", "otter_heading.png",
                 "supply_dp/supply_dp.csv", "otter_heading/otter_heading.csv",
                 "heading_autopilot.png", "heading_autopilot/heading_autopilot.csv", "dp_sea_state.png"):
        assert (tmp_path / name).is_file(), name
    rows = list(csv.reader(open(tmp_path / "acceptance.csv")))
    assert rows[0] == ["case", "check", "measured", "threshold", "verdict"]
    assert {r[0] for r in rows[1:]} == {"supply_dp", "otter_heading", "heading_autopilot", "dp_sea_state"}
    assert all(r[-1] == "pass" for r in rows[1:]), rows
    assert "Acceptance checks" in capsys.readouterr().out


def test_report_fails_when_a_check_fails(tmp_path, monkeypatch):
    """A case whose check fails makes the report exit 1 (and still write its tables)."""
    from orchestration.reports import marine

    case = marine.CASES["supply_dp"]
    monkeypatch.setattr(marine, "CASES", {"supply_dp": marine.Case(case.scenario, case.title, None, 6,
                                                                   lambda res: [("always", "1", "0", False)], None)})
    assert marine.main(["--no-fmi", "--out", str(tmp_path)]) == 1
    assert "FAIL" in (tmp_path / "acceptance.csv").read_text()


def test_report_refuses_an_unusable_out(tmp_path, capsys):
    from orchestration.reports import marine

    f = tmp_path / "file"
    f.write_text("x")
    assert marine.main(["--no-fmi", "--out", str(f)]) == 2
    assert "error:" in capsys.readouterr().err
