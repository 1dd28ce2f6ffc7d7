"""Bench case `variable_step`: the damped-oscillator demo with its error-controlled step against
the fixed step that reaches the same accuracy (0.005 s), with FMUs: steps, doStep rounds, errors
against the closed form and process CPU time (median), side by side."""
from __future__ import annotations

import math
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Callable

from orchestration.bench.core import Row
from orchestration.paths import PROJECT

DEMO = PROJECT / "scenarios/demo/variable_step.toml"
W, ZETA = 2.0, 0.3      # the demo's oscillator (its header)


def _error(res) -> float:
    wd = W * math.sqrt(1 - ZETA * ZETA)
    return max(abs(x - math.exp(-ZETA * W * t) * (math.cos(wd * t) + ZETA * W / wd * math.sin(wd * t)))
               for t, x in zip(res.time, res.signal("pos.y")))


def case_variable_step(repeat: int) -> Row:
    from orchestration.master.api import check_scenario
    from orchestration.master.execution import execute

    text = DEMO.read_text(encoding="utf-8")
    fixed_text = (text.replace("variable_step = true\n", "").replace("step_tolerance = 1e-4\n", "")
                  .replace("max_step = 0.5\n", "").replace("step = 0.01", "step = 0.005"))
    out: Row = {"case": "variable_step: damped oscillator demo, 30 s, FMUs; fixed step of equal accuracy (5 ms)"}
    with tempfile.TemporaryDirectory() as tmp:
        fixed = Path(tmp) / "fixed.toml"
        fixed.write_text(fixed_text, encoding="utf-8")
        for side, path in (("variable", DEMO), ("fixed", fixed)):
            st = check_scenario(path)
            res = execute(st)      # warm-up, and the figures of the run
            if res.error is not None:
                raise RuntimeError(f"benchmark run failed: {res.error}")
            vs = (res.coupling or {}).get("variable_step")
            out[f"{side}_steps"] = vs["accepted"] if vs else res.steps
            out[f"{side}_dostep_rounds"] = vs["step_rounds"] if vs else res.steps
            out[f"{side}_error"] = _error(res)
            cpu = []
            for _ in range(repeat):
                c0 = time.process_time()
                execute(st)
                cpu.append(time.process_time() - c0)
            out[f"{side}_cpu_s"] = statistics.median(cpu)
            if side == "fixed":     # the variable step runs on the Python loop: the fixed one there too
                out["fixed_python_loop_cpu_s"] = _python_loop(st, repeat)
    return out


def _python_loop(st, repeat: int) -> float:
    from orchestration.master.cloop import LOOP_ENV
    from orchestration.master.execution import execute

    before = os.environ.get(LOOP_ENV)
    os.environ[LOOP_ENV] = "python"
    try:
        cpu = []
        for _ in range(repeat):
            c0 = time.process_time()
            execute(st)
            cpu.append(time.process_time() - c0)
        return statistics.median(cpu)
    finally:
        if before is None:
            del os.environ[LOOP_ENV]
        else:
            os.environ[LOOP_ENV] = before


CASES: dict[str, Callable[[int], Row]] = {"variable_step": case_variable_step}
