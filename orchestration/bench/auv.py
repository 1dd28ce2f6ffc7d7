"""``make bench`` cases for seed 000: AUV Case 1 IC1 (30 s at 0.01 s, seven blocks as FMUs).

* ``auv``: FMU / no-FMI <= 1.5 and a real-time factor >= 20 on one core (issue 3).
* ``auv_calls``: the three ways the master can make the per-step FMI calls of PythonFMU FMUs
  (``MARINE_FMU_CALLS``: the C module, bare PyDLL pointers, FMPy's ctypes functions), run
  alternately, as ratios to the C module. It reproduces the account of the FMI boundary in docs/benchmarks.md.
"""
from __future__ import annotations

import os
import statistics


def case_auv(repeat: int) -> dict:
    from orchestration.reports.auv import bench

    return bench(repeat)


def case_auv_calls(repeat: int) -> dict:
    from orchestration.master.api import run_scenario
    from orchestration.fmi.calls import c_module
    from orchestration.reports.auv import SCEN

    path = SCEN / "case1_ic1.toml"
    modes = ("c", "raw", "ffi") if c_module() is not None else ("raw", "ffi")
    walls: dict[str, list[float]] = {m: [] for m in modes}
    old = os.environ.get("MARINE_FMU_CALLS")
    try:
        for _ in range(max(1, repeat)):
            for m in modes:
                os.environ["MARINE_FMU_CALLS"] = m
                r = run_scenario(path)
                if not r.ok:
                    raise RuntimeError(f"benchmark run failed: {r.error}")
                walls[m].append(r.wall_time)
    finally:
        if old is None:
            os.environ.pop("MARINE_FMU_CALLS", None)
        else:
            os.environ["MARINE_FMU_CALLS"] = old
    med = {m: statistics.median(w) for m, w in walls.items()}
    row: dict = {"case": "auv_calls: Case 1 IC1 through the FMUs, per-step FMI call path"}
    for m in modes:
        row[f"{m}_wall_s"] = med[m]
    for m in modes[1:]:
        row[f"{m}_over_{modes[0]}"] = med[m] / med[modes[0]]
    return row


CASES = {"auv": case_auv, "auv_calls": case_auv_calls}
