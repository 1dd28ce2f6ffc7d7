"""A run's metrics from its recorded table: the built-in functions and a seed package's own.

Built-in metrics (:data:`METRICS`) are functions ``(t, e, band) -> float`` of ``e = signal -
reference`` on the samples inside the metric's window. A package metric
``"components.<module>:<function>"`` is called as ``fn(t, *signals, **args)`` (``fn(*signals,
**args)`` with ``time = false``) and returns a number, a 1-D array or a dict of numbers, flattened
to ``name``, ``name[1]``, ``name.key`` columns. Only ``components.*`` can be named: a sweep file is
data and names no other code.
"""
from __future__ import annotations

import importlib
import math
import re
from typing import Any, Callable

import numpy as np

from orchestration.sweep.spec import MetricSpec

#: Relative tolerance on window ends: a window edge on a sample time must include that sample
#: although t = t0 + k*h carries rounding (k*h is exact to a few ulp of t).
WINDOW_RTOL = 1e-9


def metric_rms(t: np.ndarray, e: np.ndarray, band: float | None = None) -> float:
    """Root mean square of the samples (the recording interval is uniform)."""
    return float(np.sqrt(np.mean(e * e)))


def metric_max_abs(t, e, band=None) -> float:
    return float(np.max(np.abs(e)))


def metric_max(t, e, band=None) -> float:
    return float(np.max(e))


def metric_min(t, e, band=None) -> float:
    return float(np.min(e))


def metric_mean(t, e, band=None) -> float:
    return float(np.mean(e))


def metric_final(t, e, band=None) -> float:
    return float(e[-1])


def metric_iae(t, e, band=None) -> float:
    """Integral of ``|e|`` over the window, trapezoidal rule [signal unit x s]."""
    a = np.abs(e)
    return float(np.sum(0.5 * (a[1:] + a[:-1]) * np.diff(t))) if len(t) > 1 else 0.0


def metric_settling_time(t, e, band=None) -> float:
    """Time from the window's first sample after which ``|e| <= band`` to the window's end [s].

    0 if ``e`` never leaves the band; NaN if it is outside the band at the last sample.
    """
    out = np.flatnonzero(np.abs(e) > band)
    if out.size == 0:
        return 0.0
    if out[-1] == len(e) - 1:
        return math.nan
    return float(t[out[-1] + 1] - t[0])


METRICS: dict[str, Callable[..., float]] = {
    "rms": metric_rms, "max_abs": metric_max_abs, "max": metric_max, "min": metric_min,
    "mean": metric_mean, "final": metric_final, "iae": metric_iae, "settling_time": metric_settling_time,
}


def _window_mask(t: np.ndarray, window: tuple[float, float] | None) -> np.ndarray:
    if window is None:
        return np.ones(len(t), dtype=bool)
    t0, t1 = window
    tol = WINDOW_RTOL * max(1.0, abs(t0), abs(t1))
    return (t >= t0 - tol) & (t <= t1 + tol)


def resolve_dotted(path: str) -> Callable:
    """"components.mpc.metrics:timing_metrics" -> the function (ValueError says why not)."""
    if ":" not in path:
        raise ValueError(f"expected 'components.<module>:<function>', got {path!r}")
    mod_name, fn_name = path.split(":", 1)
    if not (mod_name == "components" or mod_name.startswith("components.")):
        raise ValueError(f"expected a function in the components package ('components.<module>:<function>'), "
                         f"got module {mod_name!r}")
    try:
        mod = importlib.import_module(mod_name)
    except ImportError as exc:
        raise ValueError(f"cannot import {mod_name!r}: {exc}") from None
    fn = getattr(mod, fn_name, None)
    if not callable(fn):
        public = [n for n in dir(mod) if not n.startswith("_") and callable(getattr(mod, n))
                  and getattr(getattr(mod, n), "__module__", None) == mod.__name__]
        raise ValueError(f"{mod_name} has no function {fn_name!r}; functions: {', '.join(public) or '(none)'}")
    return fn


def vector_names(columns: list[str]) -> list[str]:
    """Vector ports among recorded columns: "comp.x" for "comp.x[1]", "comp.x[2]", ..."""
    return list(dict.fromkeys(m.group(1) for c in columns if (m := re.match(r"^(.*)\[1\]$", c))))


def _column_index(columns: list[str], name: str) -> int | list[int]:
    """A scalar column's index, or a vector port's element indices ("comp.x" -> x[1], x[2], ...)."""
    if name in columns:
        return columns.index(name)
    idx, k = [], 1
    while f"{name}[{k}]" in columns:
        idx.append(columns.index(f"{name}[{k}]"))
        k += 1
    if not idx:
        raise KeyError(f"no recorded signal {name!r}")
    return idx


def compute_metrics(columns: list[str], table: np.ndarray, specs: list[MetricSpec]) -> dict[str, float]:
    """Every metric of one run. ``columns`` are "time", "comp.var", ... (no units).

    A signal is a recorded scalar column (N,) or, for a package function, a whole vector port
    "comp.x" (N, n). Raises ValueError naming the metric when one cannot be computed.
    """
    pos = {c: i for i, c in enumerate(columns)}
    t_all = table[:, 0]
    out: dict[str, float] = {}
    for m in specs:
        try:
            mask = _window_mask(t_all, m.window)
            if not mask.any():
                raise ValueError(f"window {list(m.window)} holds no sample of this run "
                                 f"(t from {t_all[0]:g} to {t_all[-1]:g} s)")
            t = t_all[mask]
            sub = table[mask]
            sigs = [sub[:, pos[s] if s in pos else _column_index(columns, s)] for s in m.signals]
            if m.fn in METRICS:
                e = sigs[0]
                if isinstance(m.reference, str):
                    e = e - sub[:, pos[m.reference]]
                elif m.reference is not None:
                    e = e - float(m.reference)
                out[m.name] = METRICS[m.fn](t, e, m.band)
            else:
                val = resolve_dotted(m.fn)(*([t] if m.time else []), *sigs, **m.args)
                out.update(_flatten_metric(m.name, val))
        except Exception as exc:  # reported as this run's failure, naming the metric
            raise ValueError(f"metric {m.name!r} ({m.fn}): {type(exc).__name__}: {exc}") from exc
    return out


def _flatten_metric(name: str, val: Any) -> dict[str, float]:
    if isinstance(val, dict):
        out = {}
        for k, v in val.items():
            out.update(_flatten_metric(f"{name}.{k}", v))
        return out
    arr = np.asarray(val, dtype=float)
    if arr.ndim == 0:
        return {name: float(arr)}
    if arr.ndim == 1:
        return {f"{name}[{i + 1}]": float(x) for i, x in enumerate(arr)}
    raise TypeError(f"expected a number, a 1-D array or a dict of numbers, got an array of shape {arr.shape}")
