"""``make bench`` cases for seed 000: AUV Case 1 IC1 (30 s at 0.01 s, seven blocks as FMUs).

* ``auv``: FMU / no-FMI <= 1.5 and a real-time factor >= 20 on one core (issue 3).
* ``auv_calls``: the C tick loop (``MARINE_FMU_LOOP=c``, master/cloop.py) and the three ways the
  Python loop can make the per-step FMI calls of PythonFMU FMUs (``MARINE_FMU_LOOP=python`` with
  ``MARINE_FMU_CALLS``: the C module, bare PyDLL pointers, FMPy's ctypes functions), run
  alternately, as ratios to the Python loop's C module path. It reproduces the account of the
  FMI boundary in docs/benchmarks.md.
"""
from __future__ import annotations

import os
import statistics


def case_auv(repeat: int) -> dict:
    from orchestration.reports.auv import performance

    return performance(repeat)


def case_auv_calls(repeat: int) -> dict:
    from orchestration.master.api import run_scenario
    from orchestration.fmi.calls import c_module
    from orchestration.master.cloop import plan_module
    from orchestration.reports.auv import SCEN

    path = SCEN / "case1_ic1.toml"
    # (MARINE_FMU_LOOP, MARINE_FMU_CALLS) per side: the C loop, then the Python loop's call paths
    sides = {"cloop": ("c", "c")} if plan_module() is not None else {}
    sides.update({m: ("python", m) for m in (("c", "raw", "ffi") if c_module() is not None else ("raw", "ffi"))})
    modes = [m for m in sides if m != "cloop"]
    walls: dict[str, list[float]] = {m: [] for m in sides}
    old = {k: os.environ.get(k) for k in ("MARINE_FMU_LOOP", "MARINE_FMU_CALLS")}
    try:
        for _ in range(max(1, repeat)):
            for m, (loop, calls) in sides.items():
                os.environ["MARINE_FMU_LOOP"], os.environ["MARINE_FMU_CALLS"] = loop, calls
                r = run_scenario(path)
                if not r.ok:
                    raise RuntimeError(f"benchmark run failed: {r.error}")
                walls[m].append(r.wall_time)
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    med = {m: statistics.median(w) for m, w in walls.items()}
    row: dict = {"case": "auv_calls: Case 1 IC1 through the FMUs: the C loop, and the Python loop's FMI call paths"}
    for m in sides:
        row[f"{m}_wall_s"] = med[m]
    for m in [s for s in sides if s != modes[0]]:
        row[f"{m}_over_{modes[0]}"] = med[m] / med[modes[0]]
    return row


CASES = {"auv": case_auv, "auv_calls": case_auv_calls}
