"""Timing of one MPC controller step (QP included) by replaying a recorded run.

The controller is deterministic (cold-started active-set QP) and its only state is u(k-1), so
feeding it the recorded estimates x^(k|k) and set-points of a closed-loop run reproduces the very
QPs of that run; each step, ``outputs`` (build the QP vectors, solve, receding horizon) plus
``advance`` is timed with ``time.perf_counter``. Used by ``orchestration.reports.mpc`` and
``make bench``.
"""
from __future__ import annotations

import time

import numpy as np

from components.mpc.controller import MpcController
from components.mpc.metrics import step_time_stats

__all__ = ["time_controller_steps"]


def time_controller_steps(x_hat: np.ndarray, theta_ref: np.ndarray, repeats: int = 3,
                          Ts: float = 1.0, **params) -> dict[str, float]:
    """Median / 99th-percentile wall time [s] of one controller step over a recorded run.

    Parameters
    ----------
    x_hat : (N, 8) recorded estimates fed to the controller
    theta_ref : (N,) recorded set-points [rad]
    repeats : the run is replayed this many times (the first replay warms caches up and is
        included); all steps of all replays enter the statistics.
    params : MpcParams overrides (e.g. ``w_du=0.75``, ``solver=1``).

    Returns ``{"median", "p99", "n"}`` (seconds, seconds, number of timed steps).
    """
    x_hat = np.asarray(x_hat, float)
    theta_ref = np.asarray(theta_ref, float).reshape(-1)
    n = x_hat.shape[0]
    inputs = np.empty((n, 9))
    inputs[:, :8] = x_hat
    inputs[:, 8] = theta_ref
    times = []
    clock = time.perf_counter
    for _ in range(repeats):
        ctrl = MpcController(Ts=Ts, **params)
        for k in range(n):
            u = inputs[k]
            t = k * Ts
            t0 = clock()
            ctrl.outputs(t, u)
            ctrl.advance(t, Ts, u)
            times.append(clock() - t0)
    return step_time_stats(times)
