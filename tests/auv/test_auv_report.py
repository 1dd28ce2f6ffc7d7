"""The auv report: failed runs are reported the way the paper does ("failed at t = ... s")."""
from __future__ import annotations

from pathlib import Path

from orchestration import run_scenario
from orchestration.reports.auv import status

SCEN = Path(__file__).resolve().parents[2] / "scenarios" / "auv"


def test_status_of_a_failed_and_of_a_good_run():
    bad = run_scenario(SCEN / "case3_method2_b78.toml", no_fmi=True)
    assert status(bad).startswith(f"failed at t = {bad.error.time:.2f} s (ctrl: ")
    assert "singular" in status(bad)
    good = run_scenario(SCEN / "case3_proposed.toml", no_fmi=True, stop=0.5)
    assert status(good) == "ok"
