"""Bench case `core`: the demo loop of five generic FMUs, and what the profile switch costs."""
from __future__ import annotations

import statistics
import time
from pathlib import Path
from typing import Callable

from orchestration.master.scenario import PROJECT

from orchestration.bench.common import Row, median_runs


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

    from orchestration.master import execution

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
    from orchestration.master.api import check_scenario
    from orchestration.master.execution import execute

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
    r = median_runs(scen, repeat)
    return {"case": "core: demo loop, 5 generic FMUs, h = 1 ms, 5 s", **r, **_profile_off_overhead(scen, repeat)}


CASES: dict[str, Callable[[int], Row]] = {"core": case_core}
