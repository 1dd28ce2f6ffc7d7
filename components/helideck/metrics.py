"""Metrics of the helideck runs (docs/seeds/helideck.md §14 acceptance checks) as pure functions: arrays in, numbers out.

Signals are the logged columns of a run (time ``t`` (N,), vectors (N, 3)); windows are in seconds.
"""
from __future__ import annotations

import numpy as np

__all__ = ["in_funnel", "funnel_margin", "guard_event_times", "outside_windows", "events_only_in_windows",
           "max_abs", "rms", "saturated", "saturated_fraction", "saturation_episodes", "kappa_settle_times",
           "opposite_side_growth", "relative_rms_error", "sigma_table"]


def in_funnel(e, rho_l, rho_u) -> bool:
    """rho_l < e < rho_u at every sample and in every channel (check 1a)."""
    e, rl, ru = (np.asarray(a, float) for a in (e, rho_l, rho_u))
    return bool(np.all((rl < e) & (e < ru)))


def funnel_margin(e, rho_l, rho_u) -> np.ndarray:
    """Smallest normalised distance to a boundary per channel, min over time of
    min((e - rho_l), (rho_u - e)) / (rho_u - rho_l); in (0, 0.5] when inside."""
    e, rl, ru = (np.asarray(a, float) for a in (e, rho_l, rho_u))
    return np.min(np.minimum(e - rl, ru - e) / (ru - rl), axis=0)


def guard_event_times(t, n_guard) -> np.ndarray:
    """Logged times at which the cumulative guard counter increased."""
    n = np.asarray(n_guard, float).ravel()
    t = np.asarray(t, float)
    inc = np.flatnonzero(np.diff(n) > 0) + 1
    out = list(t[inc])
    if n.size and n[0] > 0:
        out.insert(0, t[0])
    return np.asarray(out)


def outside_windows(t, starts, width) -> np.ndarray:
    """Boolean mask of the samples not inside any [s, s + width] for s in ``starts``."""
    t = np.asarray(t, float)
    mask = np.ones(t.shape, bool)
    for s in starts:
        mask &= ~((t >= s) & (t <= s + width))
    return mask


def events_only_in_windows(times, starts, width) -> bool:
    """Every time in ``times`` lies inside some [s, s + width] (check 1b)."""
    times = np.asarray(times, float)
    return bool(not np.any(outside_windows(times, starts, width)))


def max_abs(t, x, t0=-np.inf, t1=np.inf, mask=None) -> np.ndarray:
    """max |x| over t0 <= t <= t1 (and ``mask``), per column."""
    t = np.asarray(t, float)
    sel = (t >= t0) & (t <= t1)
    if mask is not None:
        sel &= mask
    return np.max(np.abs(np.asarray(x, float)[sel]), axis=0)


def rms(t, x, t0=-np.inf, t1=np.inf, mask=None) -> np.ndarray:
    t = np.asarray(t, float)
    sel = (t >= t0) & (t <= t1)
    if mask is not None:
        sel &= mask
    x = np.asarray(x, float)[sel]
    return np.sqrt(np.mean(x * x, axis=0))


def saturated(delta) -> np.ndarray:
    """Boolean (N, n): the saturation excess is non-zero."""
    return np.asarray(delta, float) != 0.0


def saturated_fraction(t, delta, t0, t1) -> np.ndarray:
    """Fraction of samples in [t0, t1) with a non-zero saturation excess, per channel."""
    t = np.asarray(t, float)
    sel = (t >= t0) & (t < t1)
    return np.mean(saturated(delta)[sel], axis=0)


def saturation_episodes(t, delta_i) -> list[tuple[float, float, int]]:
    """Maximal runs of logged samples with delta != 0 in one channel: (t_start, t_end, sign)."""
    t = np.asarray(t, float)
    d = np.asarray(delta_i, float)
    on = d != 0.0
    out = []
    i, n = 0, len(d)
    while i < n:
        if on[i]:
            j = i
            while j + 1 < n and on[j + 1]:
                j += 1
            s = int(np.sign(np.sum(np.sign(d[i:j + 1]))))
            out.append((float(t[i]), float(t[j]), s))
            i = j + 1
        else:
            i += 1
    return out


def kappa_settle_times(t, kappa, delta, tol=1e-3) -> list[float]:
    """For every end of saturation (any channel), the time until ||kappa|| < tol for good
    (inf if it never settles before the next saturation or the end of the run)."""
    t = np.asarray(t, float)
    nk = np.linalg.norm(np.asarray(kappa, float), axis=1)
    sat = np.any(saturated(delta), axis=1)
    out = []
    ends = np.flatnonzero(sat[:-1] & ~sat[1:])
    for k in ends:
        nxt = np.flatnonzero(sat[k + 1:])
        stop = k + 1 + (nxt[0] if nxt.size else len(t) - k - 1)
        seg = nk[k + 1:stop]
        bad = np.flatnonzero(seg >= tol)
        if bad.size == 0:
            out.append(0.0)
        elif bad[-1] == seg.size - 1:
            out.append(float("inf"))
        else:
            out.append(float(t[k + 1 + bad[-1] + 1] - t[k]))
    return out


def opposite_side_growth(t, delta_i, relax_l_i, relax_u_i, n_guard, after=10.0) -> float:
    """Largest growth of the *non-driven* side's relaxation during and ``after`` seconds past each
    saturation episode of one channel (check 3d); intervals with a guard action are excluded.

    Under negative saturation (tau_c < tau_min, delta > 0) only rho_u may relax (beta side), under
    positive saturation only rho_l (alpha side). Returns 0 when the check holds exactly.
    """
    t = np.asarray(t, float)
    rl, ru = np.asarray(relax_l_i, float), np.asarray(relax_u_i, float)
    guard = np.diff(np.asarray(n_guard, float).ravel()) > 0
    worst = 0.0
    for t0, t1, s in saturation_episodes(t, delta_i):
        other = rl if s > 0 else ru
        sel = (t[1:] >= t0) & (t[1:] <= t1 + after) & ~guard
        if np.any(sel):
            worst = max(worst, float(np.max(np.diff(other)[sel], initial=0.0)))
    return worst


def relative_rms_error(t, f, f_hat, ref, t0, t1) -> np.ndarray:
    """rms(f - f_hat) / rms(ref) over [t0, t1], per column (check 4)."""
    return rms(t, np.asarray(f, float) - np.asarray(f_hat, float), t0, t1) / rms(t, ref, t0, t1)


def sigma_table(q_s, qdot_s, qddot_s) -> dict[str, float]:
    """Standard deviations of the ship motion in the units of docs/seeds/helideck.md §11.3 (m, m/s, m/s2, deg, deg/s)."""
    q, v, a = (np.asarray(x, float) for x in (q_s, qdot_s, qddot_s))
    r2d = 180.0 / np.pi
    return {"heave": float(np.std(q[:, 0])), "heave_rate": float(np.std(v[:, 0])),
            "heave_acc": float(np.std(a[:, 0])), "roll_deg": float(np.std(q[:, 1]) * r2d),
            "roll_rate_deg": float(np.std(v[:, 1]) * r2d), "pitch_deg": float(np.std(q[:, 2]) * r2d),
            "pitch_rate_deg": float(np.std(v[:, 2]) * r2d)}
