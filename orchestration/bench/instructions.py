"""Bench case ``auv_instructions``: AUV Case 1 FMU / no-FMI in executed instructions per step.

Wall-clock ratios on a shared 2-core machine move by 10-30 % with the load (docs/benchmarks.md);
the count of instructions a run executes does not. Each side runs in its own process under
valgrind's cachegrind (no cache simulation) twice, to two stop times, and the difference over the
difference of steps is the loop's cost per step, without start-up, loading and instantiation.
``fmu_over_nofmi_instructions`` is that cost through the FMUs over the cost without them.

It is a measure of work, not of time: it does not see cache misses or the cores' contention, which
the wall-clock case ``auv`` does. Both are reported; the target (issue 14: at most 1.25) is the
wall-clock one, and this one says whether a change moved the work when the machine is too loaded
to tell by the clock. Under valgrind, OpenBLAS runs one thread (its idle threads spin, and their
instructions would count) and hashing is seeded, so two runs of the same tree agree to about
0.1 % per step. Skipped, with the reason in the row, where valgrind is not installed.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys

from orchestration.bench.core import Row

STOPS = (1.0, 6.0)          # s of simulated time: the difference is 500 steps of 0.01 s
_RUN = ("import sys; from orchestration.master.api import run_scenario; "
        "from orchestration.reports.auv import SCEN; "
        "r = run_scenario(SCEN / 'case1_ic1.toml', no_fmi=sys.argv[1] == 'nofmi', stop=float(sys.argv[2])); "
        "print('steps', r.steps, r.ok)")


def _instructions(mode: str, stop: float) -> tuple[int, int]:
    """(instructions executed, steps) of one run in a fresh process under cachegrind."""
    env = dict(os.environ, PYTHONHASHSEED="0", OPENBLAS_NUM_THREADS="1")
    cmd = ["valgrind", "--tool=cachegrind", "--cache-sim=no", "--cachegrind-out-file=/dev/null",
           sys.executable, "-c", _RUN, mode, repr(stop)]
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=1800)
    refs = re.search(r"I\s+refs:\s+([\d,]+)", p.stderr)
    steps = re.search(r"steps (\d+) True", p.stdout)
    if p.returncode != 0 or refs is None or steps is None:
        raise RuntimeError(f"the run under valgrind failed (exit {p.returncode}): {p.stderr[-500:]}{p.stdout[-300:]}")
    return int(refs.group(1).replace(",", "")), int(steps.group(1))


def case_auv_instructions(repeat: int) -> Row:
    row: Row = {"case": "auv_instructions: Case 1 IC1, instructions per step (valgrind), FMU / no-FMI"}
    if shutil.which("valgrind") is None:
        row["skipped"] = "valgrind is not installed"
        return row
    per_step = {}
    for mode in ("fmu", "nofmi"):
        (i0, s0), (i1, s1) = (_instructions(mode, stop) for stop in STOPS)
        per_step[mode] = (i1 - i0) / (s1 - s0)
        row[f"{mode}_instructions_per_step"] = round(per_step[mode])
    row["fmu_over_nofmi_instructions"] = per_step["fmu"] / per_step["nofmi"]
    return row


CASES = {"auv_instructions": case_auv_instructions}
