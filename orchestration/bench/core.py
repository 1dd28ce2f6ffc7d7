"""Bench case `core`: the demo loop of five generic FMUs, what --profile costs, what recording costs."""
from __future__ import annotations

import statistics
import time
from pathlib import Path
from typing import Any, Callable

from orchestration.paths import PROJECT
from orchestration.reports.timing import median_runs

#: One benchmark case's row of bench.csv: its name ("case") and its figures.
Row = dict[str, object]


def _observer_costs(scenario: Path, repeat: int) -> Row:
    """Process CPU time of three runs of the same structure, FMU and no-FMI:

    * ``bare``: the loop with no observer at all (nothing recorded);
    * ``off``: a normal run, ``execute(profile=False)``: the recorder is the only observer;
    * ``on``: ``execute(profile=True)``: the profiler observer times every operation.

    ``profile_on_over_off`` is what ``--profile`` costs; with it off the profiler is not attached,
    so nothing of it is in the loop (tests/swap/test_profile.py proves it is not even built).
    ``recorder_over_bare`` is what the recorder and the observer calls cost. The three variants run
    in rotated order, many times; the ratios are of median process CPU times (the machine is
    shared with other jobs).
    """
    from orchestration.master.api import check_scenario
    from orchestration.master.execution import Execution, execute, horizon

    out: Row = {}
    for mode, no_fmi in (("fmu", False), ("nofmi", True)):
        st = check_scenario(scenario, no_fmi=no_fmi)
        t_stop, n = horizon(st)
        runs: dict[str, Callable[[], Any]] = {
            "bare": lambda: Execution(st, n, t_stop).run(),
            "off": lambda: execute(st, ticks=n),
            "on": lambda: execute(st, profile=True, ticks=n)}
        times: dict[str, list[float]] = {k: [] for k in runs}
        execute(st)   # warm-up: FMU extraction, imports
        for i in range(max(11, 4 * repeat + 1)):
            # Rotate the order so no side always runs first or last (caches, CPU frequency).
            for key in list(runs)[i % 3:] + list(runs)[:i % 3]:
                c0 = time.process_time()
                res = runs[key]()
                times[key].append(time.process_time() - c0)
                if res.error is not None:
                    raise RuntimeError(f"benchmark run failed: {res.error}")
        # CPU time of this process, median of many runs: on a machine shared with other jobs the
        # wall-time ratios of runs this short swing by +-5 % (a preemption lands on one side).
        med = {k: statistics.median(v) for k, v in times.items()}
        out[f"recorder_over_bare_{mode}"] = med["off"] / med["bare"]
        out[f"profile_on_over_off_{mode}"] = med["on"] / med["off"]
    return out


def case_core(repeat: int) -> Row:
    scen = PROJECT / "scenarios/demo/lag_loop.toml"
    r = median_runs(scen, repeat)
    return {"case": "core: demo loop, 5 generic FMUs, h = 1 ms, 5 s", **r, **_observer_costs(scen, repeat)}


CASES: dict[str, Callable[[int], Row]] = {"core": case_core}
