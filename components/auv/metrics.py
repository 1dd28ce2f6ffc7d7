"""Metrics of the AUV GNPPC cases (spec auv_gnppc.md §7-§8): arrays in, numbers out.

[reconstructed] definitions (paper Table 5 uses RMSE and TECI as in its ref [14], formulas lost):

    RMSE_R = sqrt(mean_k |Theta_k|^2)        RMSE_b = sqrt(mean_k |b_e,k|^2)
    TECI_T = mean_k |tau_a,Omega,k|^2        TECI_F = mean_k |tau_a,nu,k|^2   (applied wrench)

``teci(..., total=True)`` gives the plain sum times dt instead ("total energy"); rankings are the
same because all methods have the same number of samples. Everything takes the recorded result
columns (time, e = [Theta; b_e], rho, z, tau_a, ...) as NumPy arrays.
"""
from __future__ import annotations

import numpy as np

__all__ = ["error_norms", "rmse", "teci", "inside_envelope", "last_time_outside", "settling_time",
           "saturated", "last_saturated", "relative_rms", "table5_rows"]


def error_norms(e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """E_R = |Theta| (rad) and E_b = |b_e| (m) per sample from e = [Theta; b_e] (N, 6)."""
    e = np.asarray(e, dtype=float)
    return np.linalg.norm(e[:, :3], axis=1), np.linalg.norm(e[:, 3:6], axis=1)


def rmse(e: np.ndarray) -> tuple[float, float]:
    """(RMSE_R [rad], RMSE_b [m]) over all samples."""
    er, eb = error_norms(e)
    return float(np.sqrt(np.mean(er ** 2))), float(np.sqrt(np.mean(eb ** 2)))


def teci(tau_a: np.ndarray, dt: float | None = None, total: bool = False) -> tuple[float, float]:
    """(TECI_T [N2.m2], TECI_F [N2]) of the applied wrench (N, 6): mean of squared norms.

    ``total=True`` returns the sum of squared norms times ``dt`` instead.
    """
    tau_a = np.asarray(tau_a, dtype=float)
    t2 = np.sum(tau_a[:, :3] ** 2, axis=1)
    f2 = np.sum(tau_a[:, 3:6] ** 2, axis=1)
    if total:
        if dt is None:
            raise ValueError("teci(total=True): expected the sample time dt, got None")
        return float(np.sum(t2) * dt), float(np.sum(f2) * dt)
    return float(np.mean(t2)), float(np.mean(f2))


def inside_envelope(z: np.ndarray) -> np.ndarray:
    """(N,) bool: every |z_i| <= 1 (the error is inside its envelope +-rho)."""
    return np.all(np.abs(np.asarray(z, dtype=float)) <= 1.0, axis=1)


def last_time_outside(time: np.ndarray, z: np.ndarray, t_from: float = -np.inf,
                      t_to: float = np.inf) -> float | None:
    """Last sample time in [t_from, t_to] with some |z_i| > 1 (None if always inside)."""
    time = np.asarray(time, dtype=float)
    m = (~inside_envelope(z)) & (time >= t_from) & (time <= t_to)
    return float(time[m][-1]) if m.any() else None


def settling_time(time: np.ndarray, x: np.ndarray, threshold: float) -> float:
    """First time after which ``x`` (N,) stays below ``threshold`` for good (inf if never)."""
    time = np.asarray(time, dtype=float)
    above = np.flatnonzero(np.asarray(x, dtype=float) >= threshold)
    if len(above) == 0:
        return float(time[0])
    if above[-1] == len(time) - 1:
        return float("inf")
    return float(time[above[-1] + 1])


def saturated(tau_a: np.ndarray, limits, rel_tol: float = 1e-9) -> np.ndarray:
    """(N, 6) bool: |tau_a,i| at its limit."""
    lim = np.asarray(limits, dtype=float)
    return np.abs(np.asarray(tau_a, dtype=float)) >= lim * (1.0 - rel_tol)


def last_saturated(time: np.ndarray, tau_a: np.ndarray, limits, channels=slice(0, 6),
                   t_from: float = -np.inf, t_to: float = np.inf) -> float | None:
    """Last time in [t_from, t_to] at which any of ``channels`` is at its limit."""
    time = np.asarray(time, dtype=float)
    s = saturated(tau_a, limits)[:, channels].any(axis=1) & (time >= t_from) & (time <= t_to)
    return float(time[s][-1]) if s.any() else None


def relative_rms(estimate: np.ndarray, truth: np.ndarray) -> float:
    """RMS(|estimate - truth|) / RMS(|truth|) over the samples given (N, n)."""
    est, tru = np.asarray(estimate, dtype=float), np.asarray(truth, dtype=float)
    return float(np.sqrt(np.mean(np.sum((est - tru) ** 2, axis=1))) / np.sqrt(np.mean(np.sum(tru ** 2, axis=1))))


def table5_rows(results: dict[str, dict]) -> list[dict]:
    """Paper Table 5 layout: one row per method with RMSE_R, RMSE_b, TECI_T, TECI_F.

    ``results`` maps a method label to ``{"e": (N, 6), "tau_a": (N, 6)}``.
    """
    rows = []
    for label, r in results.items():
        rr, rb = rmse(r["e"])
        tt, tf = teci(r["tau_a"])
        rows.append({"method": label, "RMSE_R_rad": rr, "RMSE_b_m": rb, "TECI_T_N2m2": tt, "TECI_F_N2": tf})
    return rows
