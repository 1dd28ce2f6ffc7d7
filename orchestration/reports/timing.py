"""Alternating FMU / no-FMI runs of one scenario, and their medians: the timing the AUV report's
performance table (perf.csv) and the ``make bench`` cases (orchestration/bench/) share."""
from __future__ import annotations

import statistics
from pathlib import Path


def median_runs(scenario: Path, repeat: int, stop: float | None = None, **kw) -> dict[str, float]:
    from orchestration.master.api import run_scenario

    fmu, py, prof = [], [], []
    steps, sim = 0, 0.0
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
    # the median of the pairs' own ratios: each pair ran back to back, so a slow drift of the
    # machine cancels in it, and a burst that hit one side of one pair moves it by one rank only
    pairs = statistics.median(a / b for a, b in zip(fmu, py))
    return {"steps": steps, "sim_time_s": sim, "fmu_wall_s": f, "nofmi_wall_s": p, "fmu_steps_per_s": steps / f,
            "nofmi_steps_per_s": steps / p, "fmu_over_nofmi": f / p, "fmu_over_nofmi_fastest": min(fmu) / min(py),
            "fmu_over_nofmi_pair_median": pairs,
            "rtf_fmu": sim / f, "rtf_nofmi": sim / p,
            "profile_on_over_off": statistics.median(prof) / f}


