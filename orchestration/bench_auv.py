"""``make bench`` case for seed 000: AUV Case 1 IC1 (30 s at 0.01 s, seven blocks as FMUs).

Targets (issue 3): FMU / no-FMI <= 1.5 and a real-time factor >= 20 on one core.
"""
from __future__ import annotations


def case_auv(repeat: int) -> dict:
    from orchestration.reports.auv import bench

    return bench(repeat)


CASES = {"auv": case_auv}
