"""``make bench`` case for seed 002: one MPC controller step (QP included) over Case A.

Case A is run once through the FMUs; its recorded estimates and set-points are replayed through a
fresh controller (DAQP, the default, and OSQP, the cross-check) to time the step alone.
Target (issue 5): median <= 1 ms.
"""
from __future__ import annotations

from typing import Any

from orchestration.paths import PROJECT


def case_mpc(repeat: int) -> dict:
    daqp = controller_step(no_fmi=False, repeats=max(3, repeat), solver=0)
    osqp = controller_step(no_fmi=True, repeats=max(1, repeat // 2), solver=1)
    row: dict[str, Any] = {"case": "mpc: one controller step over Case A (QP included)"}
    for name, d in (("daqp", daqp), ("osqp", osqp)):
        for k, v in d.items():
            row[f"{name}_{k}"] = v
    fmu_vs = _case_a_ratio(repeat)
    row.update(fmu_vs)
    return row


def _case_a_ratio(repeat: int) -> dict:
    from orchestration.reports.timing import median_runs

    r = median_runs(PROJECT / "scenarios/mpc/case_a.toml", max(1, repeat))
    return {"case_a_fmu_over_nofmi": r["fmu_over_nofmi"], "case_a_rtf_fmu": r["rtf_fmu"]}


def controller_step(no_fmi: bool = True, repeats: int = 5, solver: int = 0) -> dict[str, float]:
    """Median / 99th-percentile time [s] of one MPC step (QP included) over Case A.

    Runs Case A once, then replays its recorded estimates and set-points through a fresh
    controller ``repeats`` times (:func:`components.mpc.bench.time_controller_steps`).
    """
    from components.mpc.bench import time_controller_steps
    from orchestration.reports.mpc import CASES, run_case

    res = run_case(CASES["A"], no_fmi)
    return time_controller_steps(res.signal("est.x_hat"), res.signal("ref.y"), repeats=repeats, solver=solver)


CASES = {"mpc": case_mpc}
