"""Metrics of the Squid MPC runs (docs/seeds/mpc.md §6; definitions [reconstructed], the paper gives none).

Pure functions: arrays in, numbers out.

* :func:`settling_time`: time after ``t_start`` from which ``|e| <= band`` holds for good inside
  the window ``[t_start, t_end)`` (the sample after the last exit from the band), 0 if the signal
  never leaves the band. ``t_sp``: e = theta - theta_ref from 10 s, window 10-110 s; ``t_du``: from
  150 s, window 150-250 s; ``t_dy``: from 250 s to the end. Band 0.005 rad (5 % of the 0.1 rad
  step).
* :func:`constraint_audit`: extreme values of dT1, theta, u against their bounds and the largest
  slack.
* :func:`step_time_stats`: median and 99th percentile of measured per-step times.
"""
from __future__ import annotations

import numpy as np

__all__ = ["BAND", "settling_time", "timing_metrics", "constraint_audit", "step_time_stats"]

#: Settling band [rad]: 5 % of the 0.1 rad set-point step.
BAND = 0.005


def settling_time(t: np.ndarray, e: np.ndarray, t_start: float, t_end: float = np.inf,
                  band: float = BAND) -> float:
    """Time from ``t_start`` until ``|e| <= band`` for good within ``[t_start, t_end)`` [s].

    Parameters
    ----------
    t : (N,) sample times [s], increasing
    e : (N,) error samples
    Returns ``nan`` when the band is left at the last sample of the window (never settles
    within it).
    """
    t = np.asarray(t, float)
    e = np.asarray(e, float)
    tol = 1e-9 * max(1.0, abs(t_start))
    m = (t >= t_start - tol) & (t < t_end - tol)
    idx = np.nonzero(m)[0]
    if idx.size == 0:
        raise ValueError(f"window [{t_start}, {t_end}) contains no samples")
    out = idx[np.abs(e[idx]) > band]
    if out.size == 0:
        return 0.0
    last = out[-1]
    if last == idx[-1]:
        return float("nan")
    return float(t[last + 1] - t_start)


def timing_metrics(t, theta, theta_ref, band: float = BAND, t_sp=(10.0, 110.0), t_du=(150.0, 250.0),
                   t_dy=(250.0, np.inf)) -> dict[str, float]:
    """``{"t_sp", "t_du", "t_dy"}`` [s] of one run (windows as in docs/seeds/mpc.md §6)."""
    e = np.asarray(theta, float) - np.asarray(theta_ref, float)
    return {"t_sp": settling_time(t, e, t_sp[0], t_sp[1], band=band),
            "t_du": settling_time(t, e, t_du[0], t_du[1], band=band),
            "t_dy": settling_time(t, e, t_dy[0], t_dy[1], band=band)}


def constraint_audit(dT1, theta, surge, epsilon, u_bounds=(-2.0, 2.0), theta_bounds=(-0.2, 0.2),
                     surge_bounds=(-5.0, 5.0)) -> dict[str, float]:
    """Extremes against the bounds (docs/seeds/mpc.md §3.3, §6): hard MV bound, soft theta and u bounds.

    Returns max|dT1|, the largest violation of each bound (<= 0 means respected, the margin),
    max|theta|, max|u| and the largest slack epsilon.
    """
    dT1, theta, surge, epsilon = (np.asarray(a, float) for a in (dT1, theta, surge, epsilon))

    def viol(x, lo_hi):
        lo, hi = lo_hi
        return float(max(np.max(x - hi), np.max(lo - x)))

    return {"max_abs_dT1": float(np.max(np.abs(dT1))),
            "dT1_violation": viol(dT1, u_bounds),
            "max_abs_theta": float(np.max(np.abs(theta))),
            "theta_violation": viol(theta, theta_bounds),
            "max_abs_u": float(np.max(np.abs(surge))),
            "u_violation": viol(surge, surge_bounds),
            "max_epsilon": float(np.max(epsilon))}


def step_time_stats(seconds) -> dict[str, float]:
    """Median and 99th percentile [s] of per-step times, and the number of steps."""
    s = np.asarray(seconds, float)
    return {"median": float(np.median(s)), "p99": float(np.percentile(s, 99)), "n": int(s.size)}
