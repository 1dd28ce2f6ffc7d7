"""``make bench``: run the chosen cases side by side and write bench.csv."""
from __future__ import annotations

import argparse
import csv
import importlib
import os
import platform
import sys
from pathlib import Path
from typing import Callable

from orchestration.errors import EXIT_USAGE
from orchestration.paths import PROJECT

from orchestration.bench.core import CASES as CORE_CASES, Row


def all_cases() -> dict[str, Callable[[int], Row]]:
    """Every case: `core` here, then the seed systems' tables (orchestration/bench/<seed>.py)."""
    cases: dict[str, Callable[[int], Row]] = dict(CORE_CASES)
    for mod in ("native", "native_logs", "auv", "instructions", "helideck", "mpc", "sweep", "isolate", "varstep"):
        try:
            m = importlib.import_module(f"orchestration.bench.{mod}")
        except ModuleNotFoundError:
            continue
        cases.update(getattr(m, "CASES", {}))
    return cases


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def main(argv: list[str] | None = None) -> int:
    CASES = all_cases()
    ap = argparse.ArgumentParser(prog="python -m orchestration.bench", description="co-simulation benchmarks")
    ap.add_argument("--repeat", type=int, default=3, help="alternating repeats per side (median)")
    ap.add_argument("--only", nargs="*", help=f"cases to run: {', '.join(CASES)}")
    ap.add_argument("--out", type=Path, default=PROJECT / "results" / "bench")
    args = ap.parse_args(argv)
    names = args.only or list(CASES)
    unknown = [n for n in names if n not in CASES]
    # Checked before minutes of benchmarks run, not when their results are to be written.
    problems = [f"unknown case(s) {unknown}; available: {', '.join(CASES)}"] if unknown else []
    if args.repeat < 1:
        problems.append(f"--repeat: expected a positive number of repeats, got {args.repeat}")
    from orchestration.master.api import output_dir_problems
    problems += output_dir_problems(args.out, "--out")
    if problems:
        for problem in problems:
            print(f"error: {problem}", file=sys.stderr)
        return EXIT_USAGE
    from orchestration.build import build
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
