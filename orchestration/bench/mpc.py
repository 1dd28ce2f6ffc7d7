"""``make bench`` case for seed 002: one MPC controller step (QP included) over Case A.

Case A is run once through the FMUs; its recorded estimates and set-points are replayed through a
fresh controller (DAQP, the default, and OSQP, the cross-check) to time the step alone.
Target (issue 5): median <= 1 ms.
"""
from __future__ import annotations

from typing import Any

from orchestration.master.scenario import PROJECT


def case_mpc(repeat: int) -> dict:
    from orchestration.reports.mpc import bench

    daqp = bench(no_fmi=False, repeats=max(3, repeat), solver=0)
    osqp = bench(no_fmi=True, repeats=max(1, repeat // 2), solver=1)
    row: dict[str, Any] = {"case": "mpc: one controller step over Case A (QP included)"}
    for name, d in (("daqp", daqp), ("osqp", osqp)):
        for k, v in d.items():
            row[f"{name}_{k}"] = v
    fmu_vs = _case_a_ratio(repeat)
    row.update(fmu_vs)
    return row


def _case_a_ratio(repeat: int) -> dict:
    from orchestration.bench.common import median_runs

    r = median_runs(PROJECT / "scenarios/mpc/case_a.toml", max(1, repeat))
    return {"case_a_fmu_over_nofmi": r["fmu_over_nofmi"], "case_a_rtf_fmu": r["rtf_fmu"]}


CASES = {"mpc": case_mpc}
