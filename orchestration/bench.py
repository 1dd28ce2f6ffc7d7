"""Benchmarks (``make bench``): speed reported as ratios measured side by side in one process.

Never a timed assertion in a test: machines differ and are noisy. Each case alternates the runs it
compares (FMU, no-FMI, FMU, ...) and reports medians, so a load burst hits both sides alike;
``*_fastest`` is the ratio of the two fastest runs, the other end of the machine's noise band.

Cases:
* ``core``: the demo closed loop of five generic FMUs (source, sum, gain, saturation, lag);
  steps/s through the FMUs and in-process, their ratio, the real-time factor, and the cost of
  ``--profile``: on (every call wrapped in a timer) over off, and off over a copy of ``execute``
  with the profile branches stripped (``profile_off_over_baseline_*``, target <= 1.02).
* seed cases (AUV Case 1, helideck SS4, MPC step time, sweep speed-up) register themselves in
  ``CASES`` when their scenarios exist.

Usage: ``python -m orchestration.bench [--repeat N] [--only NAME ...] [--out results/bench]``
"""
from __future__ import annotations

import argparse
import csv
import importlib
import os
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Callable

from .scenario import PROJECT

Row = dict[str, object]


def _median_runs(scenario: Path, repeat: int, stop: float | None = None, **kw) -> dict[str, float]:
    from .api import run_scenario

    fmu, py, prof = [], [], []
    steps = sim = 0
    for _ in range(repeat):
        a = run_scenario(scenario, no_fmi=False, stop=stop, **kw)
        b = run_scenario(scenario, no_fmi=True, stop=stop, **kw)
        if not (a.ok and b.ok):
            raise RuntimeError(f"benchmark run failed: {a.error or b.error}")
        fmu.append(a.wall_time)
        py.append(b.wall_time)
        steps, sim = a.steps, a.sim_time
    for _ in range(max(1, repeat // 2)):
        prof.append(run_scenario(scenario, no_fmi=False, stop=stop, profile=True, **kw).wall_time)
    f, p = statistics.median(fmu), statistics.median(py)
    return {"steps": steps, "sim_time_s": sim, "fmu_wall_s": f, "nofmi_wall_s": p, "fmu_steps_per_s": steps / f,
            "nofmi_steps_per_s": steps / p, "fmu_over_nofmi": f / p, "fmu_over_nofmi_fastest": min(fmu) / min(py),
            "rtf_fmu": sim / f, "rtf_nofmi": sim / p,
            "profile_on_over_off": statistics.median(prof) / f}


def _execute_without_profile():
    """``execution.execute`` with every profile branch removed, compiled from its own source.

    The baseline for "profiling compiled in but off": the same function, the same loop, minus the
    ``if profile:`` / ``if prof is not None:`` statements (derived at run time, so it cannot drift
    from the real one). ``execute(profile=False)`` runs exactly the unwrapped operations, so the
    ratio is expected to be 1 within the machine's noise; this measures it instead of assuming it.
    """
    import ast
    import inspect
    import textwrap

    from . import execution

    tree = ast.parse(textwrap.dedent(inspect.getsource(execution.execute)))

    def mentions_profile(node: ast.AST) -> bool:
        return any(isinstance(n, ast.Name) and n.id in ("profile", "prof") for n in ast.walk(node))

    class Strip(ast.NodeTransformer):
        def visit_If(self, node: ast.If):
            self.generic_visit(node)
            return None if mentions_profile(node.test) else node

    def branches(t: ast.AST) -> int:
        return sum(isinstance(n, ast.If) and mentions_profile(n.test) for n in ast.walk(t))

    before = branches(tree)
    stripped = ast.fix_missing_locations(Strip().visit(tree))
    if before == 0 or branches(stripped):  # pragma: no cover - execute() changed shape
        raise RuntimeError(f"expected profile branches to strip from execution.execute, found {before}")
    ns: dict = {}
    exec(compile(stripped, execution.__file__, "exec"), execution.__dict__, ns)
    return ns["execute"]


def _profile_off_overhead(scenario: Path, repeat: int) -> Row:
    """Wall time of execute(profile=False) over the profile-free copy, FMU and no-FMI.

    The three variants (off, stripped baseline, on) run in rotated order, many times; the ratios
    are of median process CPU times (the machine is shared with other jobs)."""
    from .api import check_scenario
    from .execution import execute

    baseline = _execute_without_profile()
    out: Row = {}
    for mode, no_fmi in (("fmu", False), ("nofmi", True)):
        st = check_scenario(scenario, no_fmi=no_fmi)
        times: dict[str, list[float]] = {"off": [], "base": [], "on": []}
        runs = {"off": lambda: execute(st), "base": lambda: baseline(st), "on": lambda: execute(st, profile=True)}
        execute(st)   # warm-up: FMU extraction, imports
        for i in range(max(11, 4 * repeat + 1)):
            # Rotate the order so no side always runs first or last (caches, CPU frequency).
            for key in list(runs)[i % 3:] + list(runs)[:i % 3]:
                c0 = time.process_time()
                res = runs[key]()
                times[key].append(time.process_time() - c0)
                if not res.ok:
                    raise RuntimeError(f"benchmark run failed: {res.error}")
        # CPU time of this process, median of many runs: on a machine shared with other jobs the
        # wall-time ratios of runs this short swing by +-5 % (a preemption lands on one side).
        med = {k: statistics.median(v) for k, v in times.items()}
        out[f"profile_off_over_baseline_{mode}"] = med["off"] / med["base"]
        out[f"profile_on_over_off_{mode}"] = med["on"] / med["off"]
    return out


def case_core(repeat: int) -> Row:
    scen = PROJECT / "scenarios/demo/lag_loop.toml"
    r = _median_runs(scen, repeat)
    return {"case": "core: demo loop, 5 generic FMUs, h = 1 ms, 5 s", **r, **_profile_off_overhead(scen, repeat)}


CASES: dict[str, Callable[[int], Row]] = {"core": case_core}
# Seed systems add their cases in orchestration/bench_<seed>.py with a CASE_<NAME> function.
for _mod in ("bench_auv", "bench_helideck", "bench_mpc", "bench_sweep"):
    try:
        m = importlib.import_module(f"orchestration.{_mod}")
    except ModuleNotFoundError:
        continue
    CASES.update(getattr(m, "CASES", {}))


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m orchestration.bench", description="co-simulation benchmarks")
    ap.add_argument("--repeat", type=int, default=3, help="alternating repeats per side (median)")
    ap.add_argument("--only", nargs="*", help=f"cases to run: {', '.join(CASES)}")
    ap.add_argument("--out", type=Path, default=PROJECT / "results" / "bench")
    args = ap.parse_args(argv)
    names = args.only or list(CASES)
    unknown = [n for n in names if n not in CASES]
    if unknown:
        print(f"error: unknown case(s) {unknown}; available: {', '.join(CASES)}", file=sys.stderr)
        return 2
    from .build import build
    build(quiet=True)  # the FMUs must match the source this process imports
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    rows = []
    for name in names:
        row = CASES[name](args.repeat)
        rows.append(row)
        print(f"\n[{name}] {row.get('case', '')}")
        for k, v in row.items():
            if k != "case":
                print(f"  {k:<28} {_fmt(v)}")
    args.out.mkdir(parents=True, exist_ok=True)
    keys = sorted({k for r in rows for k in r})
    with open(args.out / "bench.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=["case"] + [k for k in keys if k != "case"])
        w.writeheader()
        for r in rows:
            w.writerow(r)
    print(f"\nwritten {args.out / 'bench.csv'}")
    return 0


if __name__ == "__main__":
    from .execution import exit_main
    raise SystemExit(exit_main(main()))
