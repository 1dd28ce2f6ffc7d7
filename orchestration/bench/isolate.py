"""``make bench`` case ``isolate``: ``--isolate`` against in-process, and a helper process per component.

Two loops, each run in-process, under ``--isolate`` (the whole run - every FMU and the tick loop -
in one helper process, orchestration/master/grouped.py) and with every FMU in a helper process of
its own (``isolate="each"``, ``isolation = "process"`` on every component,
orchestration/master/isolated.py), in turn (``--repeat`` rounds, medians; set-up excluded: the
loop's wall time per base step, as the master sees it):

* the native 3-FMU loop of case ``native`` (C lag, C P controller, C saturation; h = 1 ms, 20 000
  steps): sub-microsecond FMU calls, so what remains is the cost of the exchanges themselves;
* AUV Case 1 IC1 (seven PythonFMU blocks, 0.01 s), the first 10 s (1000 steps).

Reported per loop: microseconds per step each way; ``isolated_over_inprocess``, the ratio of
``--isolate`` (issue 24's target: at most 2); its exchanges per step (one per chunk of ticks);
and the per-component helpers' cost (``each_*``): their ratio, their round trips per step
(counted by the channel) and the round-trip latency they imply, (each - in-process) per step /
round trips per step: the floor of a per-component helper's cost per tick (docs/master.md,
"Isolation").
"""
from __future__ import annotations

import shutil
import statistics
import tempfile
import time
from pathlib import Path

NATIVE_STEPS = 20_000
AUV_STOP = 10.0


def _per_step(path: Path, isolate: bool | str, stop: float | None = None) -> tuple[float, float]:
    """(seconds per base step of the loop, round trips per step) of one run."""
    from orchestration.master.api import check_scenario
    from orchestration.master.execution import Execution, horizon

    st = check_scenario(path, stop=stop, isolate=isolate)
    t_stop, n = horizon(st, stop)
    run = Execution(st, n, t_stop)
    end = run.run()
    if end.error is not None:
        raise RuntimeError(f"benchmark run failed: {end.error}")
    trips = sum(getattr(a, "round_trips", 0) for a in run.adapters)
    if run.grouped is not None:
        trips = run.grouped.round_trips
    return end.loop_wall / max(n, 1), trips / max(n, 1)


def _pairs(path: Path, repeat: int, stop: float | None = None) -> dict[str, float]:
    ways: list[bool | str] = [False, True, "each"]
    times: dict = {w: [] for w in ways}
    trips: dict = {}
    _per_step(path, True, 0.5)    # warm-up: extraction, imports
    for i in range(max(1, repeat)):
        for way in (ways if i % 2 == 0 else ways[::-1]):
            s, r = _per_step(path, way, stop)
            times[way].append(s)
            trips[way] = r
    a, b, c = (statistics.median(times[w]) for w in ways)
    per_trip = (c - a) / trips["each"] if trips["each"] else float("nan")
    return {"inprocess_us_per_step": 1e6 * a, "isolated_us_per_step": 1e6 * b, "isolated_over_inprocess": b / a,
            "isolated_over_inprocess_pair_median": statistics.median(y / x for x, y in zip(times[False], times[True])),
            "isolated_exchanges_per_step": trips[True],
            "each_us_per_step": 1e6 * c, "each_over_inprocess": c / a,
            "each_round_trips_per_step": trips["each"], "each_round_trip_us": 1e6 * per_trip}


def case_isolate(repeat: int) -> dict:
    from orchestration.fmi.channel import unavailable

    why = unavailable()
    if why is not None:
        return {"case": f"isolate: skipped ({why})"}
    row: dict = {"case": "isolate: --isolate (one helper process) and a helper per component against in-process, "
                         f"per step (native 3-FMU loop; AUV Case 1 IC1, first {AUV_STOP:g} s)"}
    tmp = Path(tempfile.mkdtemp(prefix="bench-isolate-"))
    try:
        from orchestration.bench.native import H, SCENARIO, NativeBenchUnavailable, build
        try:
            build(tmp)
            scen = tmp / "native.toml"
            scen.write_text(SCENARIO.format(stop=NATIVE_STEPS * H, h=H, d=tmp), encoding="utf-8")
            row.update({f"native_{k}": v for k, v in _pairs(scen, repeat).items()})
        except NativeBenchUnavailable as exc:
            row["native"] = f"skipped ({exc})"
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    from orchestration.reports.auv import SCEN

    t0 = time.perf_counter()
    row.update({f"auv_{k}": v for k, v in _pairs(SCEN / "case1_ic1.toml", repeat, AUV_STOP).items()})
    row["auv_bench_wall_s"] = time.perf_counter() - t0
    return row


CASES = {"isolate": case_isolate}
