"""``make bench`` case for seed 001: helideck sea state 4 (+10 %), 150 s at dt = 1 ms, 7 FMUs.

Target (issue 4): SS4 through the FMUs in under 3 minutes on one core. Reported: wall time and
real-time factor of the FMU run, the no-FMI run side by side, and their ratio. ``repeat`` is
capped at 1 here: one SS4 pair already takes over a minute.
"""
from __future__ import annotations

from orchestration.paths import PROJECT


def case_helideck(repeat: int) -> dict:
    from orchestration.master.api import run_scenario

    path = PROJECT / "scenarios/helideck/ss4.toml"
    a = run_scenario(path, no_fmi=False)
    b = run_scenario(path, no_fmi=True)
    if not (a.ok and b.ok):
        raise RuntimeError(f"benchmark run failed: {a.error or b.error}")
    return {"case": "helideck: SS4 +10 %, 150 s at 1 ms, 7 blocks", "steps": a.steps,
            "fmu_wall_s": a.wall_time, "nofmi_wall_s": b.wall_time, "fmu_over_nofmi": a.wall_time / b.wall_time,
            "rtf_fmu": a.real_time_factor, "rtf_nofmi": b.real_time_factor,
            "fmu_us_per_step": 1e6 * a.wall_time / a.steps, "nofmi_us_per_step": 1e6 * b.wall_time / b.steps}


CASES = {"helideck": case_helideck}
