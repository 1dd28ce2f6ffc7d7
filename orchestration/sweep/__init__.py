"""Parameter sweeps and Monte Carlo runs of one scenario, serially or on Dask.

``python -m orchestration sweep SWEEP.toml [--workers N] [--scheduler ADDRESS] [--out DIR]``

A sweep file names a scenario, the parameters to vary and the metrics to collect::

    title = "Lag loop: P gain sweep"
    [sweep]
    scenario = "../demo/lag_loop.toml"   # relative to this file
    stop = 3.0                 # optional: stop every run earlier than the scenario does [s]
    no_fmi = false             # run the blocks' Python classes instead of the FMUs
    combine = "grid"           # "grid": every combination of the axes; "zip": axes paired in order
    samples = 1                # random draws per grid point (Monte Carlo)
    seed = 0                   # seed of the random draws
    runs_per_process = 50      # a runner process is replaced after this many runs
    timeout = 600.0            # optional: a run taking longer is killed and recorded [s]

    [parameters]               # scenario parameter overrides ("comp.param", as `run --set`)
    ctrl.k = { values = [1.0, 2.0, 4.0] }          # a list (vectors as lists of lists)
    plant.T = { linspace = [0.2, 1.0, 5] }         # start, stop, number of points (both ends in)
    ship.seed = { range = [1, 21] }                # integers as Python's range (stop excluded)
    plant.K = { uniform = [0.5, 2.0] }             # random: low, high
    ref.y1 = { normal = [1.0, 0.1] }               # random: mean, standard deviation
    dist.seed = { integers = [0, 1000] }           # random integers, high excluded
    stop = { values = [2.0, 4.0] }                 # the stop time itself can be an axis

    [metrics]                  # name = { fn = ..., signal = "comp.var", ... }
    e_rms = { fn = "rms", signal = "plant.y", reference = "ref.y", window = [1.0, 3.0] }
    t_s = { fn = "settling_time", signal = "plant.y", reference = 0.8, band = 0.02, window = [1.0, 3.0] }
    mpc = { fn = "components.mpc.metrics:timing_metrics", signals = ["plant.theta", "ref.y"] }
    teci = { fn = "components.auv.metrics:teci", signals = ["sat.y"], time = false }

The deterministic axes (values, linspace, range) give the grid points; every grid point is run
``samples`` times with the random parameters drawn anew. The draw of parameter ``p`` in sample
``s`` comes from ``numpy.random.default_rng([seed, s, crc32(p)])``: it does not depend on the grid,
on the order of the runs or on the machine, so every grid point sees the same random draws (common
random numbers) and a sweep can be extended without changing the draws already made.

Metrics. Built-in functions (:data:`METRICS`) of ``e = signal - reference`` (reference: another
recorded signal or a number, default 0) over the samples with ``window[0] <= t <= window[1]``
(default: the whole run): ``rms``, ``max_abs``, ``max``, ``min``, ``mean``, ``final`` (last sample),
``iae`` (trapezoidal integral of ``|e|``), ``settling_time`` (time from the window start after which
``|e| <= band`` holds to the window's end; 0 if never out of the band, NaN if out at the end). A
seed package's metric function is named by dotted path ``"components.<module>:<function>"``; it is
called as ``fn(t, *signals, **args)`` on the window's samples (``fn(*signals, **args)`` with
``time = false``; a signal may be a whole vector port, ``"sat.y"`` -> an (N, n) array) and returns
a number, a 1-D array or tuple (-> ``name[1]``, ``name[2]``...) or a dict of numbers (-> ``name.key``). Only ``components.*`` is
importable from a sweep file: a sweep file is data, like a scenario, and names no other code.

Execution. Each run executes in a *runner*: a fresh Python subprocess started from this checkout
(``python -m orchestration.sweep --runner``) that loads its own FMUs (FMU objects do not pickle),
serves runs one at a time over a pipe, and is replaced after ``runs_per_process`` runs. Why a
subprocess rather than recycling Dask's own workers (worker lifetime, a restart plugin): it works
unchanged on any existing cluster (nothing to configure on it), an FMU that crashes its process
(PythonFMU defect A) kills only the runner (the run is recorded as ``crashed`` and a new runner
takes the next one, while the Dask worker and its other tasks carry on), a hung run can be killed
(``timeout``), and the leak of PythonFMU's instantiations (FMI notes item C) is bounded by
recycling. Serially (``--workers 1``) the same runner serves every run, without Dask; with Dask,
each run is one task (fine-grained load balancing and progress) and every worker thread keeps its
own runner. The driver writes every file: the workers need no shared file system, only the same
checkout (same ``components`` source hash, FMUs built; a mismatch fails the runs and says so).

Results (``--out``, default ``results/sweeps/<sweep name>/``): ``runs/<key>.npz`` (the run's table,
the same format as ``run`` writes) and ``runs/<key>.json`` (parameters, status, error, metrics),
``index.csv`` (one row per planned run: parameters, status, metrics, error, file), ``summary.csv``
(n, mean, std, min, max of every metric over the ok runs where it is finite, over all runs and per
grid point) and ``plots/<metric>.png`` (each metric against each varied parameter). ``check
SWEEP.toml`` runs the checks of :func:`load_sweep` alone. ``key`` is a fingerprint of what determines the run (the
scenario file's contents, the overrides, stop, no_fmi, the ``components`` source hash), so a sweep
started again skips every run already done (resume), also after the grid was extended; runs whose
metrics changed in the sweep file are re-evaluated from their stored tables without simulating.
A failed run (status ``failed``, ``crashed`` or ``timeout``) is recorded with its message and does
not stop the others; ``--retry-failed`` runs them again.

Determinism: a run's table and metrics depend only on its parameters, never on the process that
ran it, the worker count or the order (a test compares serial and distributed bit by bit).
"""
from __future__ import annotations

import csv
import dataclasses
import hashlib
import importlib
import inspect
import io
import itertools
import json
import math
import os
import re
import select
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time as _time
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

try:  # Python 3.11+
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

from orchestration.errors import ScenarioError
from orchestration.master.scenario import FMU_DIR, PROJECT, _closest, _inside, split_ref

# ============================================================================================
# errors and plain data
# ============================================================================================
TOP_KEYS = ("title", "description", "sweep", "parameters", "metrics")
SWEEP_KEYS = ("scenario", "stop", "no_fmi", "combine", "samples", "seed", "runs_per_process", "timeout")
GRID_KINDS = ("values", "linspace", "range")
RANDOM_KINDS = ("uniform", "normal", "integers")
AXIS_KINDS = GRID_KINDS + RANDOM_KINDS
BUILTIN_KEYS = ("fn", "signal", "reference", "window", "band")
DOTTED_KEYS = ("fn", "signals", "window", "args", "time")
STATUSES = ("ok", "failed", "crashed", "timeout")
#: Runs served by one runner process before it is replaced (FMI notes item C: every PythonFMU
#: instantiation leaks; measured here about 0.3 MB per 100 instantiations, see `make bench`).
RUNS_PER_PROCESS = 50
#: Seconds a runner may take to start (import numpy, scipy, fmpy, the project) before it counts
#: as broken; generous because the machine may be loaded.
RUNNER_START_TIMEOUT = 120.0
#: Seconds a runner waits for its next run before it exits by itself.
RUNNER_IDLE_S = 600.0
#: Relative tolerance on window ends: a window edge on a sample time must include that sample
#: although t = t0 + k*h carries rounding (k*h is exact to a few ulp of t).
WINDOW_RTOL = 1e-9


class SweepError(ScenarioError):
    """A sweep file (or the scenario it names) is wrong; ``problems`` lists every problem."""


@dataclass(frozen=True)
class Axis:
    """One varied parameter: ``name`` is "comp.param" or "stop"."""

    name: str
    kind: str                      # one of AXIS_KINDS
    spec: Any                      # as written in the file
    values: tuple = ()             # the grid values (grid kinds only)

    @property
    def random(self) -> bool:
        return self.kind in RANDOM_KINDS

    def draw(self, seed: int, sample: int) -> Any:
        """This parameter's value in random sample ``sample`` (depends on nothing else)."""
        rng = np.random.default_rng([seed, sample, zlib.crc32(self.name.encode())])
        a, b = self.spec
        if self.kind == "uniform":
            return float(rng.uniform(a, b))
        if self.kind == "normal":
            return float(rng.normal(a, b))
        return int(rng.integers(a, b))


@dataclass(frozen=True)
class MetricSpec:
    name: str
    fn: str                        # a key of METRICS or "components.module:function"
    signals: tuple[str, ...]       # built-in: one signal; dotted: the signals passed after t
    reference: str | float | None = None
    window: tuple[float, float] | None = None
    band: float | None = None
    args: dict = field(default_factory=dict)
    time: bool = True              # dotted: pass the sample times first

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["signals"] = list(self.signals)
        d["window"] = list(self.window) if self.window else None
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "MetricSpec":
        return cls(d["name"], d["fn"], tuple(d["signals"]), d.get("reference"),
                   tuple(d["window"]) if d.get("window") else None, d.get("band"), dict(d.get("args") or {}),
                   bool(d.get("time", True)))


@dataclass(frozen=True)
class Run:
    index: int                     # position in the plan (the ``run`` column of the index)
    params: dict                   # varied name -> value, in file order
    group: int                     # grid point (runs of one grid point differ in random draws only)
    key: str                       # fingerprint; the result files are runs/<key>.npz|json

    @property
    def overrides(self) -> dict:
        return {k: v for k, v in self.params.items() if k != "stop"}


@dataclass
class Sweep:
    source: Path
    title: str
    scenario: Path
    scenario_start: float
    scenario_stop: float
    stop: float | None
    no_fmi: bool
    combine: str
    samples: int
    seed: int
    runs_per_process: int
    timeout: float | None
    axes: list[Axis]
    metrics: list[MetricSpec]
    runs: list[Run]
    metrics_key: str
    source_hash: str


@dataclass
class SweepResult:
    """What ``run_sweep`` did: every planned run's record, and what ran this time."""

    sweep: Sweep
    out_dir: Path
    records: list[dict]            # one per planned run, in plan order (status "pending" if not run)
    executed: list[int]            # plan indices simulated by this call
    reevaluated: list[int]         # plan indices whose metrics were recomputed from stored tables
    skipped: list[int]             # plan indices already done before this call
    wall_s: float
    index_path: Path
    summary_path: Path | None = None
    plots: list[Path] = field(default_factory=list)
    interrupted: bool = False
    workers: int = 1

    def count(self, status: str) -> int:
        return sum(1 for r in self.records if r["status"] == status)

    @property
    def ok(self) -> bool:
        return not self.interrupted and all(r["status"] == "ok" for r in self.records)


# ============================================================================================
# built-in metrics: (t, e) -> float, e = signal - reference on the window's samples
# ============================================================================================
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


def _resolve_dotted(path: str) -> Callable:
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


def _vector_names(columns: list[str]) -> list[str]:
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
                val = _resolve_dotted(m.fn)(*([t] if m.time else []), *sigs, **m.args)
                out.update(_flatten_metric(m.name, val))
        except Exception as exc:  # noqa: BLE001 - reported as this run's failure, naming the metric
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


# ============================================================================================
# loading and planning: every problem collected, nothing run
# ============================================================================================
def _num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v))


def _int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _check_keys(where: str, table: dict, allowed: tuple[str, ...], problems: list[str]) -> None:
    for k in table:
        if k not in allowed:
            close = _closest(k, allowed)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            problems.append(f"{where}: unknown key {k!r}{hint}; allowed: {', '.join(allowed)}")


def _flatten_parameters(table: dict, prefix: str, out: list[tuple[str, Any]], problems: list[str]) -> None:
    """``ctrl.k = {...}`` (TOML dotted keys make nested tables) -> [("ctrl.k", {...})]."""
    for k, v in table.items():
        name = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict) and not any(kind in v for kind in AXIS_KINDS) and v:
            _flatten_parameters(v, name, out, problems)
        else:
            out.append((name, v))


def _parse_axis(name: str, spec: Any, problems: list[str]) -> Axis | None:
    where = f"[parameters] {name}"
    if not isinstance(spec, dict):
        problems.append(f"{where}: expected a table such as {{ values = [...] }} (one of {', '.join(AXIS_KINDS)}), "
                        f"got {spec!r}")
        return None
    kinds = [k for k in spec if k in AXIS_KINDS]
    _check_keys(where, spec, AXIS_KINDS, problems)
    if len(kinds) != 1:
        problems.append(f"{where}: expected exactly one of {', '.join(AXIS_KINDS)}, got "
                        f"{', '.join(kinds) if kinds else 'none'}")
        return None
    kind = kinds[0]
    v = spec[kind]
    if kind == "values":
        def ok(x):
            return _num(x) or isinstance(x, bool) or (isinstance(x, list) and x and all(_num(y) for y in x))
        if not isinstance(v, list) or not v or not all(ok(x) for x in v):
            problems.append(f"{where}: values expected a non-empty list of numbers, booleans or lists of numbers, "
                            f"got {v!r}")
            return None
        return Axis(name, kind, v, tuple(v))
    if kind == "linspace":
        if not (isinstance(v, list) and len(v) == 3 and _num(v[0]) and _num(v[1]) and _int(v[2]) and v[2] >= 1):
            problems.append(f"{where}: linspace expected [start, stop, number of points >= 1], got {v!r}")
            return None
        vals = [float(x) for x in np.linspace(float(v[0]), float(v[1]), v[2])]
        return Axis(name, kind, v, tuple(vals))
    if kind == "range":
        if not (isinstance(v, list) and len(v) in (2, 3) and all(_int(x) for x in v) and (len(v) == 2 or v[2] != 0)):
            problems.append(f"{where}: range expected [start, stop] or [start, stop, step] of integers "
                            f"(stop excluded, as Python's range), got {v!r}")
            return None
        vals = tuple(range(*v))
        if not vals:
            problems.append(f"{where}: range {v!r} is empty (stop is excluded, as in Python's range)")
            return None
        return Axis(name, kind, v, vals)
    # random kinds
    if kind == "integers":
        if not (isinstance(v, list) and len(v) == 2 and all(_int(x) for x in v) and v[0] < v[1]):
            problems.append(f"{where}: integers expected [low, high] with low < high (high excluded), got {v!r}")
            return None
    elif not (isinstance(v, list) and len(v) == 2 and all(_num(x) for x in v)):
        what = "[low, high]" if kind == "uniform" else "[mean, standard deviation]"
        problems.append(f"{where}: {kind} expected {what} (two finite numbers), got {v!r}")
        return None
    elif kind == "uniform" and not v[0] < v[1]:
        problems.append(f"{where}: uniform expected low < high, got {v!r}")
        return None
    elif kind == "normal" and v[1] < 0:
        problems.append(f"{where}: normal expected a standard deviation >= 0, got {v[1]!r}")
        return None
    return Axis(name, kind, tuple(v))


def _parse_metric(name: str, spec: Any, available: list[str], start: float, stop_min: float,
                  problems: list[str]) -> MetricSpec | None:
    where = f"[metrics] {name}"
    if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", name):
        problems.append(f"{where}: a metric name must be an identifier (letters, digits, _)")
    if not isinstance(spec, dict):
        problems.append(f"{where}: expected a table {{ fn = ..., signal = ... }}, got {spec!r}")
        return None
    fn = spec.get("fn")
    if not isinstance(fn, str) or not fn:
        problems.append(f"{where}: missing 'fn': one of {', '.join(METRICS)} or 'components.<module>:<function>'")
        return None
    ok = True
    dotted = fn not in METRICS
    if dotted and ":" not in fn:
        close = _closest(fn, METRICS)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        problems.append(f"{where}: unknown metric function {fn!r}{hint}; built-in: {', '.join(METRICS)}; "
                        f"or 'components.<module>:<function>'")
        return None
    _check_keys(where, spec, DOTTED_KEYS if dotted else BUILTIN_KEYS, problems)

    vectors = _vector_names(available)

    def check_signal(s: Any, what: str, vector_ok: bool = False) -> bool:
        if isinstance(s, str) and s in vectors and not vector_ok:
            problems.append(f"{where}: {what} {s!r} is a vector port; built-in metrics take one element, "
                            f"e.g. '{s}[1]'")
            return False
        if not isinstance(s, str) or not (s in available or (vector_ok and s in vectors)):
            close = _closest(s, available + (vectors if vector_ok else [])) if isinstance(s, str) else []
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            problems.append(f"{where}: {what} {s!r} is not recorded by the scenario{hint}; recorded: "
                            f"{', '.join(available)}" + (f"; vector ports: {', '.join(vectors)}"
                                                        if vector_ok and vectors else ""))
            return False
        return True

    if dotted:
        signals = spec.get("signals")
        if not isinstance(signals, list) or not signals:
            problems.append(f"{where}: signals expected a non-empty list of recorded signals, got {signals!r}")
            signals, ok = [], False
        for s in signals:
            ok &= check_signal(s, "signal", vector_ok=True)
        use_time = spec.get("time", True)
        if not isinstance(use_time, bool):
            problems.append(f"{where}: time expected true (call fn(t, *signals)) or false (fn(*signals)), "
                            f"got {use_time!r}")
            use_time, ok = True, False
        args = spec.get("args", {})
        if not isinstance(args, dict):
            problems.append(f"{where}: args expected a table of keyword arguments, got {args!r}")
            args, ok = {}, False
        try:
            f = _resolve_dotted(fn)
        except ValueError as exc:
            problems.append(f"{where}: fn: {exc}")
            return None
        try:
            inspect.signature(f).bind(*[np.zeros(1)] * (len(signals) + use_time), **args)
        except TypeError as exc:
            names = (["t"] if use_time else []) + [str(x) for x in signals] + [f"{k}=..." for k in args]
            problems.append(f"{where}: {fn} cannot be called as fn({', '.join(names)}): {exc}")
            ok = False
        except ValueError:  # builtins without a signature: found out at run time
            pass
        reference, band = None, None
    else:
        use_time = True
        signal_ = spec.get("signal")
        if signal_ is None:
            problems.append(f"{where}: missing 'signal' (a recorded 'comp.var')")
            ok = False
        else:
            ok &= check_signal(signal_, "signal")
        signals = [signal_]
        reference = spec.get("reference")
        if isinstance(reference, str):
            ok &= check_signal(reference, "reference")
        elif reference is not None and not _num(reference):
            problems.append(f"{where}: reference expected a recorded signal or a number, got {reference!r}")
            ok = False
        band = spec.get("band")
        if fn == "settling_time":
            if not _num(band) or band <= 0:
                problems.append(f"{where}: settling_time needs band expected a number > 0, got {band!r}")
                ok = False
        elif band is not None:
            problems.append(f"{where}: band applies to settling_time only, not {fn!r}")
            ok = False
        args = {}
    window = spec.get("window")
    if window is not None:
        if not (isinstance(window, list) and len(window) == 2 and all(_num(x) for x in window)
                and window[0] < window[1]):
            problems.append(f"{where}: window expected [t0, t1] with t0 < t1 [s], got {window!r}")
            ok = False
        elif window[0] < start - 1e-12 or window[1] > stop_min + 1e-9 * max(1.0, abs(stop_min)):
            problems.append(f"{where}: window {window} expected inside [{start:g}, {stop_min:g}] s "
                            f"(the start and the shortest run's stop time)")
            ok = False
        else:
            window = (float(window[0]), float(window[1]))
    if not ok:
        return None
    return MetricSpec(name, fn, tuple(signals), reference, tuple(window) if window else None,
                      float(band) if band is not None else None, dict(args), use_time)


def _digest(obj: Any) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _scenario_ref(path: Path) -> str:
    """How a worker finds the scenario: relative to its own checkout when inside the project."""
    rp = path.resolve()
    try:
        return rp.relative_to(PROJECT.resolve()).as_posix()
    except ValueError:
        return str(rp)


def load_sweep(path: str | Path, fmu_dir: Path = FMU_DIR) -> Sweep:
    """Read and check a sweep file and plan its runs; raises :class:`SweepError` listing every
    problem (of the sweep file, of the scenario, and of each varied value against the scenario)."""
    from components import source_hash

    from orchestration.master.scenario import load_raw
    from orchestration.master.structure import load_interfaces, resolve

    path = Path(path)
    problems: list[str] = []
    if not path.is_file():
        raise SweepError([f"no such sweep file: {path}"], str(path))
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise SweepError([f"broken TOML: {exc}"], str(path)) from None
    except UnicodeDecodeError as exc:
        raise SweepError([f"not a UTF-8 text file: {exc}"], str(path)) from None
    _check_keys("top level", data, TOP_KEYS, problems)
    sw = data.get("sweep")
    if not isinstance(sw, dict):
        problems.append("missing [sweep] table (scenario = 'path/to/scenario.toml', ...)")
        sw = {}
    _check_keys("[sweep]", sw, SWEEP_KEYS, problems)

    # -- options --------------------------------------------------------------------------------
    scen_path = None
    if "scenario" not in sw:
        if isinstance(data.get("sweep"), dict):
            problems.append("[sweep]: missing 'scenario' (a scenario file, relative to the sweep file)")
    elif not isinstance(sw["scenario"], str) or not sw["scenario"]:
        problems.append(f"[sweep].scenario: expected a path to a scenario file, got {sw['scenario']!r}")
    else:
        p = Path(sw["scenario"])
        p = p if p.is_absolute() else path.parent / p
        if not _inside(p, [PROJECT.resolve(), path.parent.resolve()]):
            problems.append(f"[sweep].scenario: {sw['scenario']!r} resolves to {p.resolve()}, outside the project "
                            f"and the sweep file's folder")
        elif not p.is_file():
            problems.append(f"[sweep].scenario: no such scenario file: {p}")
        else:
            scen_path = p.resolve()
    stop = sw.get("stop")
    if stop is not None and not _num(stop):
        problems.append(f"[sweep].stop: expected a finite number of seconds, got {stop!r}")
        stop = None
    no_fmi = sw.get("no_fmi", False)
    if not isinstance(no_fmi, bool):
        problems.append(f"[sweep].no_fmi: expected true or false, got {no_fmi!r}")
        no_fmi = False
    combine = sw.get("combine", "grid")
    if combine not in ("grid", "zip"):
        problems.append(f"[sweep].combine: expected 'grid' or 'zip', got {combine!r}")
        combine = "grid"
    samples = sw.get("samples", 1)
    if not _int(samples) or samples < 1:
        problems.append(f"[sweep].samples: expected a positive integer, got {samples!r}")
        samples = 1
    seed = sw.get("seed", 0)
    if not _int(seed) or seed < 0:
        problems.append(f"[sweep].seed: expected an integer >= 0, got {seed!r}")
        seed = 0
    rpp = sw.get("runs_per_process", RUNS_PER_PROCESS)
    if not _int(rpp) or rpp < 1:
        problems.append(f"[sweep].runs_per_process: expected a positive integer, got {rpp!r}")
        rpp = RUNS_PER_PROCESS
    timeout = sw.get("timeout")
    if timeout is not None and not (_num(timeout) and timeout > 0):
        problems.append(f"[sweep].timeout: expected a number of seconds > 0, got {timeout!r}")
        timeout = None

    # -- parameters -----------------------------------------------------------------------------
    raw_params = data.get("parameters", {})
    flat: list[tuple[str, Any]] = []
    if not isinstance(raw_params, dict):
        problems.append(f"[parameters]: expected a table of 'comp.param = {{ values = [...] }}', got {raw_params!r}")
    else:
        _flatten_parameters(raw_params, "", flat, problems)
    axes = [a for a in (_parse_axis(n, s, problems) for n, s in flat) if a is not None]
    grid_axes = [a for a in axes if not a.random]
    rand_axes = [a for a in axes if a.random]
    if combine == "zip" and len({len(a.values) for a in grid_axes}) > 1:
        problems.append("[sweep].combine = 'zip': expected axes of one length, got "
                        + ", ".join(f"{a.name} ({len(a.values)})" for a in grid_axes))
    if samples > 1 and not rand_axes:
        problems.append(f"[sweep].samples = {samples}: no parameter is drawn at random "
                        f"({', '.join(RANDOM_KINDS)}), so the samples would be identical runs")
    for a in grid_axes:
        seen = set()
        for v in a.values:
            k = json.dumps(v)
            if k in seen:
                problems.append(f"[parameters] {a.name}: value {v!r} is listed twice (the runs would be identical)")
            seen.add(k)

    # -- the scenario: loaded and resolved once, then with each varied value ----------------------
    start, scen_stop, available = 0.0, math.inf, []
    scen = itfs = None
    if scen_path is not None:
        sp: list[str] = []
        scen = load_raw(scen_path, sp, fmu_dir)
        if scen is not None:
            itfs = load_interfaces(scen, no_fmi, sp)
            st = resolve(scen, itfs, no_fmi, sp, None)
            if st is not None:
                available = [f"{st.components[ci].name}.{v}" for ci, v in st.recorded]
            start, scen_stop = scen.start, scen.stop
        problems += [f"scenario {scen_path.name}: {p}" for p in sp]
        if sp:
            scen = None
    stops = []
    for a in grid_axes + rand_axes:
        if a.name == "stop":
            if a.random:
                problems.append("[parameters] stop: the stop time can be varied by values, linspace or range, "
                                f"not drawn at random ({a.kind})")
            else:
                stops += list(a.values)
        elif split_ref(a.name) is None:
            problems.append(f"[parameters] {a.name}: expected 'component.parameter' or 'stop'")
    if stop is not None:
        stops.append(stop)
    for s in stops:
        if not _num(s) or not (start < s <= scen_stop):
            problems.append(f"stop = {s!r}: expected a stop time after the scenario's start ({start:g} s) and "
                            f"not after its stop ({scen_stop:g} s)")
    if scen is not None:
        base: list[str] = []
        resolve(scen, itfs, no_fmi, base, None)
        seen_problems = set(base)
        for a in axes:
            if a.name == "stop" or split_ref(a.name) is None:
                continue
            vals = list(a.values) if not a.random else [a.draw(seed, s) for s in range(samples)]
            shown = 0
            for v in dict.fromkeys(json.dumps(x) for x in vals):
                pp: list[str] = []
                resolve(scen, itfs, no_fmi, pp, {a.name: json.loads(v)})
                new = [p for p in pp if p not in seen_problems]
                for p in new:
                    seen_problems.add(p)
                    if shown < 5:
                        problems.append(f"[parameters] {a.name} = {v}: {p.replace(f'--set {a.name}: ', '')}")
                    shown += 1
            if shown > 5:
                problems.append(f"[parameters] {a.name}: ... and {shown - 5} more problems of this kind")

    # -- metrics ----------------------------------------------------------------------------------
    raw_metrics = data.get("metrics", {})
    metrics: list[MetricSpec] = []
    axis_stops = [s for a in grid_axes if a.name == "stop" for s in a.values if _num(s) and start < s <= scen_stop]
    stop_min = min(axis_stops) if axis_stops else (stop if stop is not None else scen_stop)
    if not isinstance(raw_metrics, dict):
        problems.append(f"[metrics]: expected a table of 'name = {{ fn = ..., signal = ... }}', got {raw_metrics!r}")
    elif scen is not None:
        for name, spec in raw_metrics.items():
            m = _parse_metric(name, spec, available, start, stop_min, problems)
            if m is not None:
                metrics.append(m)
        taken = {a.name for a in axes} | {"run", "status", "wall_s", "worker", "error", "result"}
        for c in sorted({m.name for m in metrics} & taken):
            problems.append(f"[metrics] {c}: the name is taken by a parameter or an index column")

    if problems or scen_path is None:
        raise SweepError(problems, str(path))

    # -- the plan ---------------------------------------------------------------------------------
    src_hash = source_hash()
    scen_digest = hashlib.sha256(scen_path.read_bytes()).hexdigest()[:16]
    if grid_axes:
        points = (list(itertools.product(*[a.values for a in grid_axes])) if combine == "grid"
                  else list(zip(*[a.values for a in grid_axes])))
    else:
        points = [()]
    runs: list[Run] = []
    keys: dict[str, int] = {}
    for g, point in enumerate(points):
        for s in range(samples):
            drawn = {a.name: a.draw(seed, s) for a in rand_axes}
            values = dict(zip([a.name for a in grid_axes], point)) | drawn
            params = {a.name: values[a.name] for a in axes}  # file order
            run_stop = params.get("stop", stop)
            key = _digest({"scenario": _scenario_ref(scen_path), "scenario_sha": scen_digest,
                           "overrides": {k: v for k, v in params.items() if k != "stop"}, "stop": run_stop,
                           "no_fmi": no_fmi, "components": src_hash})
            if key in keys:
                problems.append(f"runs {keys[key]} and {len(runs)} have the same parameters {params}")
            keys[key] = len(runs)
            runs.append(Run(len(runs), params, g, key))
    if problems:
        raise SweepError(problems, str(path))
    return Sweep(path, str(data.get("title", "")), scen_path, start, scen_stop, stop, no_fmi, combine, samples,
                 seed, rpp, float(timeout) if timeout is not None else None, axes, metrics, runs,
                 _digest([m.to_dict() for m in metrics]), src_hash)


# ============================================================================================
# the runner: a subprocess serving runs one at a time (python -m orchestration.sweep --runner)
# ============================================================================================
def _column_labels(columns: list[str], units: dict[str, str]) -> list[str]:
    """Columns with units, as the recorder's CSV/NPZ header writes them."""
    out = ["time [s]"]
    for c in columns[1:]:
        u = units.get(c, "")
        out.append(f"{c} [{u}]" if u else c)
    return out


def _run_one(req: dict) -> tuple[dict, np.ndarray | None, list[str]]:
    """Execute one run (inside the runner): (reply, table, column labels)."""
    from orchestration.master.api import run_scenario

    ref = Path(req["scenario"])
    path = ref if ref.is_absolute() else PROJECT / ref
    specs = [MetricSpec.from_dict(d) for d in req["metrics"]]
    reply: dict[str, Any] = {"status": "failed", "error": None, "metrics": {}, "steps": 0, "sim_time": 0.0}
    table, labels = None, []
    t0 = _time.perf_counter()
    try:
        res = run_scenario(path, no_fmi=req["no_fmi"], stop=req["stop"], out_dir=None,
                           overrides=req["overrides"], progress=False)
        table, labels = res.table, _column_labels(res.columns, res.units)
        reply.update(steps=res.steps, sim_time=res.sim_time)
        if not res.ok:
            reply["error"] = str(res.error)
        else:
            try:
                reply["metrics"] = compute_metrics(res.columns, res.table, specs)
                reply["status"] = "ok"
            except ValueError as exc:
                reply["error"] = str(exc)
    except ScenarioError as exc:
        reply["error"] = str(exc)
    except Exception as exc:  # noqa: BLE001 - a bug in one run must not stop the sweep
        reply["error"] = f"{type(exc).__name__}: {exc}"
    reply["wall_s"] = _time.perf_counter() - t0
    return reply, table, labels


def _runner_main() -> int:
    """The runner's loop: JSON request lines on stdin; replies on the original stdout.

    Anything the FMUs or blocks print goes to stderr: fd 1 is redirected there, so the protocol
    cannot be corrupted. SIGINT is ignored: the process that started the runner decides.
    """
    from components import source_hash

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    proto = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    hello = {"ready": True, "pid": os.getpid(), "host": socket.gethostname(), "source_hash": source_hash(),
             "project": str(PROJECT)}
    proto.write((json.dumps(hello) + "\n").encode())
    proto.flush()
    while True:
        # One request is in flight at a time (the parent waits for each reply), so Python's stdin
        # buffer is empty whenever select() runs. An idle runner exits: if the driver died without closing it (kill -9, a lost network),
        # it must not hold its FMUs on a shared cluster's worker for ever. A later run starts a new one.
        ready, _, _ = select.select([sys.stdin], [], [], RUNNER_IDLE_S)
        if not ready:
            break
        line = sys.stdin.readline()
        if not line:
            break
        if not line.strip():
            continue
        req = json.loads(line)
        if req.get("quit"):
            break
        reply, table, labels = _run_one(req)
        buf = b""
        if table is not None:
            bio = io.BytesIO()
            np.savez(bio, columns=np.array(labels), data=table)
            buf = bio.getvalue()
        reply["nbytes"] = len(buf)
        proto.write((json.dumps(reply) + "\n").encode())
        proto.write(buf)
        proto.flush()
    return 0


class RunnerDied(RuntimeError):
    def __init__(self, status: str, message: str):
        self.status = status       # "crashed" | "timeout"
        super().__init__(message)


class _Runner:
    """The parent's handle on one runner subprocess (used by one thread at a time; ``kill`` may
    come from another thread, so every method works on a local reference to the process)."""

    def __init__(self) -> None:
        self.proc: subprocess.Popen | None = None
        self.count = 0
        self.hello: dict = {}
        self._err = None
        self._tmp: str | None = None

    def start(self) -> None:
        self._remove_tmp()         # a runner that exited idle left its (empty) folder
        if self._err is not None:
            self._err.close()
        self._err = tempfile.TemporaryFile()
        # The runner's temporary files (FMU extractions, several MB per FMU) go to a folder the
        # parent owns and removes once the runner is gone: a killed runner (timeout, crash,
        # interrupt) cannot clean up after itself.
        self._tmp = tempfile.mkdtemp(prefix="marine-sweep-runner-")
        env = dict(os.environ)
        env["TMPDIR"] = self._tmp
        env["PYTHONPATH"] = os.pathsep.join([str(PROJECT)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
        self.proc = subprocess.Popen([sys.executable, "-m", "orchestration.sweep", "--runner"], cwd=PROJECT,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._err, env=env)
        self.count = 0
        self.hello = json.loads(self._readline(self.proc, RUNNER_START_TIMEOUT, "starting"))

    def alive(self) -> bool:
        proc = self.proc
        return proc is not None and proc.poll() is None

    def _stderr_tail(self, n: int = 12) -> str:
        try:
            self._err.seek(0)
            lines = self._err.read().decode(errors="replace").strip().splitlines()
            return "\n".join(lines[-n:])
        except Exception:  # noqa: BLE001 - the tail only decorates the message
            return ""

    def _died(self, proc: subprocess.Popen, doing: str) -> RunnerDied:
        code = proc.wait()
        sig = f" ({signal.Signals(-code).name})" if code < 0 and -code in signal.Signals._value2member_map_ else ""
        tail = self._stderr_tail()
        self.proc = None
        self._remove_tmp()
        return RunnerDied("crashed", f"the runner process exited with code {code}{sig} while {doing}"
                                     + (f"; its last output:\n{tail}" if tail else ""))

    def _readline(self, proc: subprocess.Popen, timeout: float | None, doing: str) -> bytes:
        ready, _, _ = select.select([proc.stdout], [], [], timeout)
        if not ready:
            self.kill()
            raise RunnerDied("timeout", f"no answer from the runner process after {timeout:g} s ({doing}); "
                                        f"it was killed")
        line = proc.stdout.readline()
        if not line:
            raise self._died(proc, doing)
        return line

    def run(self, req: dict, timeout: float | None) -> tuple[dict, np.ndarray | None, list[str]]:
        for attempt in (1, 2):
            if not self.alive():
                self.start()
            proc = self.proc
            try:
                proc.stdin.write((json.dumps(req) + "\n").encode())
                proc.stdin.flush()
                line = self._readline(proc, timeout, "running")
                break
            except (BrokenPipeError, OSError):
                exc = self._died(proc, "receiving the run")
            except RunnerDied as died:
                exc = died
            # Exit code 0 before an answer: the runner had just exited idle (RUNNER_IDLE_S), it
            # never saw the run; a new runner takes it once.
            if attempt == 2 or proc.returncode != 0:
                raise exc
        self.count += 1
        reply = json.loads(line)
        n = reply.pop("nbytes")
        table, labels = None, []
        if n:
            buf = proc.stdout.read(n)
            if len(buf) < n:
                raise self._died(proc, "sending the results")
            with np.load(io.BytesIO(buf)) as z:
                table, labels = z["data"], [str(c) for c in z["columns"]]
        return reply, table, labels

    def kill(self) -> None:
        proc, self.proc = self.proc, None
        if proc is not None:
            proc.kill()
            proc.wait()
        self._remove_tmp()

    def _remove_tmp(self) -> None:
        tmp, self._tmp = self._tmp, None
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)

    def close(self, kill: bool = False) -> None:
        proc = self.proc
        if kill:
            self.kill()
        elif proc is not None and proc.poll() is None:
            try:
                proc.stdin.write(b'{"quit": true}\n')
                proc.stdin.close()
                proc.wait(timeout=10)
            except Exception:  # noqa: BLE001 - a runner that does not quit is killed
                proc.kill()
                proc.wait()
        self.proc = None
        self._remove_tmp()
        if self._err is not None:
            self._err.close()
            self._err = None


_RUNNERS: dict[int, _Runner] = {}
_RUNNERS_LOCK = threading.Lock()


def close_runners(kill: bool = False) -> int:
    """Stop every runner of this process (the driver calls it on every Dask worker at the end;
    ``kill`` when interrupted, so a long run does not delay the exit)."""
    with _RUNNERS_LOCK:
        runners = list(_RUNNERS.values())
        _RUNNERS.clear()
    for r in runners:
        r.close(kill)
    return len(runners)


def execute_run(payload: dict) -> dict:
    """One run, in whichever process calls it (a Dask worker or the serial driver), through this
    thread's runner. Returns the run's record plus ``table`` and ``columns``; never raises for a
    failure of the run."""
    tid = threading.get_ident()
    with _RUNNERS_LOCK:
        runner = _RUNNERS.setdefault(tid, _Runner())
    rec = {"run": payload["run"], "key": payload["key"], "status": "failed", "error": None, "metrics": {},
           "wall_s": 0.0, "steps": 0, "sim_time": 0.0, "worker": "", "table": None, "columns": []}
    try:
        if not runner.alive():
            runner.start()
        h = runner.hello
        rec["worker"] = f"{h.get('host')}:{h.get('pid')}"
        if h.get("source_hash") != payload["source_hash"]:
            rec["error"] = (f"the worker's checkout ({h.get('project')} on {h.get('host')}) has components source "
                            f"hash {h.get('source_hash')}, expected {payload['source_hash']} (the driver's): "
                            f"run the cluster from the same checkout")
            return rec
        reply, table, labels = runner.run(payload, payload.get("timeout"))
        rec.update(reply)
        rec["table"], rec["columns"] = table, labels
    except RunnerDied as exc:
        rec["status"], rec["error"] = exc.status, str(exc)
    except (OSError, ValueError) as exc:  # a garbled reply: the runner is not trusted with more runs
        runner.kill()
        rec["status"], rec["error"] = "crashed", f"the runner's reply could not be read: {type(exc).__name__}: {exc}"
    finally:
        if runner.count >= payload["runs_per_process"] or not runner.alive():
            runner.close()
    return rec


# ============================================================================================
# the driver
# ============================================================================================
def _payload(sw: Sweep, run: Run) -> dict:
    return {"run": run.index, "key": run.key, "scenario": _scenario_ref(sw.scenario), "no_fmi": sw.no_fmi,
            "stop": run.params.get("stop", sw.stop), "overrides": run.overrides,
            "metrics": [m.to_dict() for m in sw.metrics], "source_hash": sw.source_hash,
            "runs_per_process": sw.runs_per_process, "timeout": sw.timeout}


def _write_atomic(path: Path, write: Callable[[Path], None]) -> None:
    tmp = path.with_name(path.name + ".tmp")
    write(tmp)
    os.replace(tmp, path)


def _store(out: Path, sw: Sweep, run: Run, rec: dict) -> dict:
    """Write one run's table and record (the JSON last: its presence means the run is done)."""
    runs_dir = out / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    table = rec.pop("table", None)
    labels = rec.pop("columns", [])
    rec["result"] = None
    if table is not None:
        npz = runs_dir / f"{run.key}.npz"
        _write_atomic(npz, lambda p: _savez(p, labels, table))
        rec["result"] = npz.relative_to(out).as_posix()
    rec.update(params=run.params, metrics_key=sw.metrics_key)
    _write_atomic(runs_dir / f"{run.key}.json",
                  lambda p: p.write_text(json.dumps(rec, indent=1) + "\n", encoding="utf-8"))
    return rec


def _savez(path: Path, labels: list[str], table: np.ndarray) -> None:
    with open(path, "wb") as fh:  # a file object: savez would append ".npz" to the tmp name
        np.savez_compressed(fh, columns=np.array(labels), data=table)


def load_run_table(out_dir: str | Path, rec: dict) -> tuple[list[str], np.ndarray]:
    """A stored run's (column labels, table), as ``run`` writes NPZ files."""
    with np.load(Path(out_dir) / rec["result"]) as z:
        return [str(c) for c in z["columns"]], z["data"]


def _plain_columns(labels: list[str]) -> list[str]:
    return ["time"] + [re.sub(r" \[[^\]]*\]$", "", c) for c in labels[1:]]


def _reevaluate(out: Path, sw: Sweep, run: Run, rec: dict) -> dict:
    """Recompute a stored run's metrics after the sweep file's metrics changed (no simulation)."""
    labels, table = load_run_table(out, rec)
    rec = dict(rec)
    try:
        rec["metrics"] = compute_metrics(_plain_columns(labels), table, sw.metrics)
        rec["status"], rec["error"] = "ok", None
    except ValueError as exc:
        rec["metrics"], rec["status"], rec["error"] = {}, "failed", str(exc)
    rec["metrics_key"] = sw.metrics_key
    _write_atomic(out / "runs" / f"{run.key}.json",
                  lambda p: p.write_text(json.dumps(rec, indent=1) + "\n", encoding="utf-8"))
    return rec


def _read_done(out: Path, run: Run) -> dict | None:
    p = out / "runs" / f"{run.key}.json"
    if not p.is_file():
        return None
    try:
        rec = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return rec if rec.get("key") == run.key and rec.get("status") in STATUSES else None


def _value_text(v: Any) -> str:
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, tuple, bool)) or v is None:
        return json.dumps(v)
    return str(v)


def write_index(path: Path, sw: Sweep, records: list[dict]) -> None:
    """index.csv: one row per planned run (parameters, status, metrics, wall time, error, file)."""
    mnames = list(dict.fromkeys(k for r in records for k in (r.get("metrics") or {})))
    pnames = [a.name for a in sw.axes]
    head = ["run", "status"] + pnames + mnames + ["wall_s", "worker", "error", "result"]

    def write(p: Path) -> None:
        with open(p, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(head)
            for run, r in zip(sw.runs, records):
                m = r.get("metrics") or {}
                w.writerow([run.index, r["status"]] + [_value_text(run.params[n]) for n in pnames]
                           + [_value_text(m[n]) if n in m else "" for n in mnames]
                           + [f"{r.get('wall_s', 0.0):.3f}" if r["status"] != "pending" else "",
                              r.get("worker", ""), (r.get("error") or "").replace("\n", " | "),
                              r.get("result") or ""])
    _write_atomic(path, write)


def read_index(path: str | Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _stats(vals: list[float]) -> dict[str, float]:
    a = np.array([v for v in vals if math.isfinite(v)], dtype=float)
    if a.size == 0:
        return {"n": 0, "mean": math.nan, "std": math.nan, "min": math.nan, "max": math.nan}
    return {"n": int(a.size), "mean": float(a.mean()), "std": float(a.std(ddof=1)) if a.size > 1 else 0.0,
            "min": float(a.min()), "max": float(a.max())}


def summarize(sw: Sweep, records: list[dict]) -> list[dict]:
    """Statistics of each metric over the ok runs: over all of them ("all"), and per grid point
    when a grid point has several samples."""
    ok = [(run, r) for run, r in zip(sw.runs, records) if r["status"] == "ok"]
    mnames = list(dict.fromkeys(k for _, r in ok for k in r["metrics"]))
    grid_names = [a.name for a in sw.axes if not a.random]
    rows = []
    groups: dict[int, list] = {}
    for run, r in ok:
        groups.setdefault(run.group, []).append((run, r))
    for m in mnames:
        rows.append({"group": "all", "metric": m, **_stats([r["metrics"].get(m, math.nan) for _, r in ok])})
        if sw.samples > 1 and len(groups) > 1:
            for g, items in groups.items():
                label = ", ".join(f"{n}={_value_text(items[0][0].params[n])}" for n in grid_names)
                rows.append({"group": label, "metric": m, **_stats([r["metrics"].get(m, math.nan) for _, r in items])})
    return rows


def write_summary(path: Path, rows: list[dict]) -> None:
    def write(p: Path) -> None:
        with open(p, "w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, fieldnames=["group", "metric", "n", "mean", "std", "min", "max"])
            w.writeheader()
            for r in rows:
                w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})
    _write_atomic(path, write)


def format_summary(sw: Sweep, records: list[dict], rows: list[dict], max_rows: int = 25) -> str:
    """A text table: the runs (parameters, status, metrics), then the statistics."""
    mnames = list(dict.fromkeys(k for r in records for k in (r.get("metrics") or {})))
    pnames = [a.name for a in sw.axes]
    head = ["run"] + pnames + ["status"] + mnames
    body = []
    for run, r in list(zip(sw.runs, records))[:max_rows]:
        m = r.get("metrics") or {}
        body.append([str(run.index)] + [_short(run.params[n]) for n in pnames] + [r["status"]]
                    + [_short(m[n]) if n in m else "" for n in mnames])
    lines = _table(head, body)
    if len(records) > max_rows:
        lines.append(f"... {len(records) - max_rows} more runs in index.csv")
    if rows:
        lines.append("")
        lines += _table(["group", "metric", "n", "mean", "std", "min", "max"],
                        [[r["group"], r["metric"], str(r["n"])] + [_short(r[k]) for k in ("mean", "std", "min", "max")]
                         for r in rows[:max_rows * 2]])
    return "\n".join(lines)


def _short(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.5g}"
    if isinstance(v, list):
        return "[" + ",".join(_short(x) for x in v) + "]"
    return str(v)


def _table(head: list[str], body: list[list[str]]) -> list[str]:
    w = [max(len(h), *(len(r[i]) for r in body)) if body else len(h) for i, h in enumerate(head)]
    return ["  ".join(h.ljust(w[i]) for i, h in enumerate(head))] + [
        "  ".join(c.ljust(w[i]) for i, c in enumerate(r)) for r in body]


def _scalar_of(v: Any) -> float | None:
    """A parameter value as one number for a plot axis: a number, or a vector whose elements are
    all equal (a gain set alike on every axis, k2 = [2, 2, 2, 2, 2, 2]); otherwise None."""
    if isinstance(v, (int, float)):
        return float(v)
    if isinstance(v, list) and v and all(isinstance(x, (int, float)) and x == v[0] for x in v):
        return float(v[0])
    return None


def _file_stem(metric: str) -> str:
    """"teci[1]" -> "teci_1", "timing.t_sp" stays: a metric name as a file name."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", re.sub(r"\[([0-9]+)\]", r"_\1", metric))


def _nanmean(a: np.ndarray) -> float:
    a = a[np.isfinite(a)]
    return float(a.mean()) if a.size else math.nan


def plot_sweep(sw: Sweep, records: list[dict], plot_dir: Path) -> list[Path]:
    """One figure per metric: the metric against every varied scalar parameter (ok runs; the mean
    per parameter value joined by a line when a value was run several times)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [(run, r) for run, r in zip(sw.runs, records) if r["status"] == "ok"]
    mnames = list(dict.fromkeys(k for _, r in ok for k in r["metrics"]))
    axes_p = [a for a in sw.axes if all(_scalar_of(run.params[a.name]) is not None for run, _ in ok)]
    plot_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for m in mnames:
        n = max(1, len(axes_p))
        fig, axs = plt.subplots(1, n, figsize=(max(6.0, 4.2 * n), 3.4), squeeze=False)
        if not axes_p:  # nothing varies (one run, or vector parameters only): the metric per run
            ax = axs[0, 0]
            ax.plot([run.index for run, _ in ok], [r["metrics"].get(m, math.nan) for _, r in ok], "o")
            ax.set_xlabel("run")
        y = np.array([r["metrics"].get(m, math.nan) for _, r in ok], dtype=float)
        for ax, a in zip(axs[0], axes_p):
            x = np.array([_scalar_of(run.params[a.name]) for run, _ in ok])
            # One line per value of another grid axis with few values (mean over the rest), so a
            # 2-D grid reads as a family of curves; otherwise the points and their mean per x.
            other = next((b for b in axes_p if b is not a and not b.random and 1 < len(b.values) <= 8), None)
            if other is None:
                ax.plot(x, y, "o", ms=4, alpha=0.7)
                ux = np.unique(x)
                if len(ux) < len(x):
                    ax.plot(ux, [_nanmean(y[x == u]) for u in ux], "-", lw=1.2, label="mean")
                    ax.legend(fontsize=7)
                elif not a.random and len(ux) > 1:
                    order = np.argsort(x)
                    ax.plot(x[order], y[order], "-", lw=0.8, alpha=0.6)
            else:
                z = np.array([_scalar_of(run.params[other.name]) for run, _ in ok])
                for zv in np.unique(z):
                    sel = z == zv
                    ax.plot(x[sel], y[sel], "o", ms=3, alpha=0.5)
                    ux = np.unique(x[sel])
                    ax.plot(ux, [_nanmean(y[sel & (x == u)]) for u in ux], "-", lw=1.2,
                            color=ax.lines[-1].get_color(), label=f"{other.name} = {zv:g}")
                ax.legend(fontsize=7)
            ax.set_xlabel(a.name)
            ax.grid(True, alpha=0.3)
        axs[0, 0].set_ylabel(m)
        failed = len(records) - len(ok)
        fig.suptitle(f"{sw.title or sw.source.stem}: {m}" + (f"  ({failed} runs not ok)" if failed else ""),
                     fontsize=9)
        fig.tight_layout()
        p = plot_dir / (_file_stem(m) + ".png")
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths


def _lost(payload: dict, exc: BaseException) -> dict:
    return {"run": payload["run"], "key": payload["key"], "status": "crashed", "metrics": {}, "wall_s": 0.0,
            "steps": 0, "sim_time": 0.0, "worker": "", "table": None, "columns": [],
            "error": f"the Dask task failed: {type(exc).__name__}: {exc}"}


def _serial(payloads: list[dict], on_result: Callable[[dict], None]) -> None:
    done = False
    try:
        for p in payloads:
            on_result(execute_run(p))
        done = True
    finally:
        close_runners(kill=not done)


#: Dask settings of the LocalCluster a sweep starts. Every core runs a runner, so Dask's own
#: periodic work (event-loop tick monitor every 20 ms, system monitor every 0.5 s, memory monitor
#: every 0.1 s, the profiler sampling every 10 ms, work stealing every 0.1 s) takes CPU from the
#: runs: measured on an idle 2-worker cluster, about 0.33 CPU-s per 3.6 s with the defaults,
#: 0.07 with these. Runs last a fraction of a second or more, so nothing needs finer intervals.
QUIET_LOCAL_DASK = {"distributed.worker.profile.enabled": False, "distributed.admin.system-monitor.interval": "5s",
                    "distributed.admin.tick.interval": "1s", "distributed.worker.memory.monitor-interval": "2s",
                    "distributed.scheduler.work-stealing-interval": "1s"}


def local_cluster(workers: int):
    """The LocalCluster of a sweep: ``workers`` processes of one thread, quiet Dask settings."""
    import logging

    import dask
    from dask.distributed import LocalCluster

    # dashboard_address ":0": the scheduler's HTTP server (always started) on a free port, not on
    # 8787, which another cluster of this machine may hold. The worker processes are started
    # ignoring SIGINT (inherited): Ctrl-C in a terminal goes to the whole process group, and the
    # driver alone should handle it (stop, keep what is done). CRITICAL: a worker losing its
    # scheduler while the sweep is interrupted logs tracebacks that say nothing the sweep's report
    # does not.
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if _main_thread() else None
    try:
        with dask.config.set(QUIET_LOCAL_DASK):
            return LocalCluster(n_workers=workers, processes=True, threads_per_worker=1, dashboard_address=":0",
                                silence_logs=logging.CRITICAL)
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def _probe(address: str) -> None:
    """Fail at once on a scheduler that is not listening (Dask would retry until its timeout)."""
    from orchestration.errors import UsageError

    m = re.match(r"^(?:tcp://)?\[?([^\]]+?)\]?:(\d+)$", address)
    if m is None:
        if address.startswith("tcp://") or "://" not in address:
            raise UsageError(f"--scheduler: expected tcp://host:port, got {address!r}")
        return  # another transport (tls://, ucx://, inproc://): Dask checks it
    try:
        socket.create_connection((m.group(1), int(m.group(2))), timeout=10).close()
    except OSError as exc:
        raise UsageError(f"--scheduler {address}: cannot connect: {exc}") from None


def _distributed(payloads: list[dict], on_result: Callable[[dict], None], scheduler: str | None,
                 workers: int, on_start: Callable[[int], None]) -> None:
    try:
        from dask.distributed import Client, as_completed
    except ImportError as exc:  # pragma: no cover - the sweep extra is installed by `make`
        from orchestration.errors import UsageError
        raise UsageError(f"a distributed sweep needs dask[distributed] (pip install '.[sweep]'): {exc}") from None
    cluster = None
    if scheduler:
        _probe(scheduler)
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            from orchestration.errors import UsageError
            raise UsageError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
    else:
        cluster = local_cluster(workers)
        client = Client(cluster)
    done = False
    try:
        on_start(sum(client.nthreads().values()))
        ac = as_completed()
        by_key = {}
        for i, p in enumerate(payloads):
            f = client.submit(execute_run, p, key=f"marine-sweep-{p['run']}-{p['key']}", pure=False,
                              priority=-i)
            by_key[f.key] = p
            ac.add(f)
        for fut in ac:
            try:
                rec = fut.result()
            except Exception as exc:  # noqa: BLE001 - KilledWorker and the like: recorded, the sweep goes on
                rec = _lost(by_key[fut.key], exc)
            fut.release()
            on_result(rec)
        done = True
    finally:
        try:
            client.run(close_runners, not done)
        except Exception:  # noqa: BLE001 - workers gone already
            pass
        client.close()
        if cluster is not None:
            cluster.close()


def run_sweep(path: str | Path, workers: int | None = None, scheduler: str | None = None,
              out_dir: str | Path | None = None, progress: bool | None = None, limit: int | None = None,
              retry_failed: bool = False, plots: bool = True, fmu_dir: Path = FMU_DIR,
              sweep: Sweep | None = None) -> SweepResult:
    """Run (or resume) a sweep. Raises :class:`SweepError` for a bad sweep file before anything runs.

    Parameters
    ----------
    workers : processes on this machine; ``None`` = one per core; 1 = serially, without Dask.
    scheduler : address of an existing Dask scheduler (``tcp://host:port``); its workers run the sweep.
    limit : run at most this many of the pending runs (start again later to continue).
    retry_failed : run again the runs recorded as failed, crashed or timed out.
    """
    from orchestration.errors import UsageError

    sw = sweep if sweep is not None else load_sweep(path, fmu_dir)
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise UsageError(f"--workers: expected a positive integer, got {workers!r}")
    if scheduler and workers is not None:
        raise UsageError("--workers sizes the local cluster; with --scheduler the cluster's own workers run "
                         "the sweep: give one or the other")
    if limit is not None and limit < 0:
        raise UsageError(f"--limit: expected an integer >= 0, got {limit!r}")
    n_workers = workers if workers is not None else (os.cpu_count() or 1)
    out = Path(out_dir) if out_dir is not None else PROJECT / "results" / "sweeps" / sw.source.stem
    out.mkdir(parents=True, exist_ok=True)
    t0 = _time.perf_counter()

    records: list[dict] = []
    todo: list[Run] = []
    skipped, reevaluated = [], []
    for run in sw.runs:
        rec = _read_done(out, run)
        if rec is not None and (rec["status"] == "ok" or not retry_failed):
            if rec.get("metrics_key") != sw.metrics_key and rec.get("result"):
                rec = _reevaluate(out, sw, run, rec)
                reevaluated.append(run.index)
            else:
                skipped.append(run.index)
            records.append(rec)
        else:
            records.append({"run": run.index, "key": run.key, "status": "pending", "metrics": {}, "error": None})
            todo.append(run)
    if limit is not None:
        todo = todo[:limit]
    index_path = out / "index.csv"
    write_index(index_path, sw, records)

    executed: list[int] = []
    bar = None
    state = {"last_index": _time.perf_counter(), "failed": sum(r["status"] not in ("ok", "pending") for r in records)}

    def on_result(rec: dict) -> None:
        run = sw.runs[rec["run"]]
        rec = _store(out, sw, run, rec)
        records[run.index] = rec
        executed.append(run.index)
        if rec["status"] != "ok":
            state["failed"] += 1
        if bar is not None:
            bar.update(1)
            bar.set_postfix(failed=state["failed"], refresh=False)
        if _time.perf_counter() - state["last_index"] > 2.0:
            write_index(index_path, sw, records)
            state["last_index"] = _time.perf_counter()

    def on_start(n: int) -> None:
        nonlocal n_workers
        n_workers = n

    if progress is None:
        progress = sys.stderr.isatty()
    if progress and todo:
        try:
            from tqdm import tqdm
            bar = tqdm(total=len(sw.runs), initial=len(sw.runs) - sum(r["status"] == "pending" for r in records),
                       unit="run", desc=sw.source.stem, file=sys.stderr, dynamic_ncols=True)
            bar.set_postfix(failed=state["failed"])
        except ImportError:  # pragma: no cover
            bar = None
    payloads = [_payload(sw, r) for r in todo]
    interrupted = False
    try:
        if todo:
            if scheduler or n_workers > 1:
                _distributed(payloads, on_result, scheduler, n_workers, on_start)
            else:
                _serial(payloads, on_result)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if bar is not None:
            bar.close()
        write_index(index_path, sw, records)
    result = SweepResult(sw, out, records, executed, reevaluated, skipped, _time.perf_counter() - t0, index_path,
                         interrupted=interrupted, workers=1 if not (scheduler or n_workers > 1) else n_workers)
    if not interrupted and sw.metrics:
        try:
            rows = summarize(sw, records)
            result.summary_path = out / "summary.csv"
            write_summary(result.summary_path, rows)
            if plots and any(r["status"] == "ok" for r in records):
                result.plots = plot_sweep(sw, records, out / "plots")
        except KeyboardInterrupt:  # every run is stored; starting again writes the summary and plots
            result.interrupted = True
    return result


def is_sweep_file(path: str | Path) -> bool:
    """A TOML file with a top-level [sweep] table (``check`` then checks it as a sweep)."""
    p = Path(path)
    if p.suffix != ".toml" or not p.is_file():
        return False
    try:
        return isinstance(tomllib.loads(p.read_text(encoding="utf-8")).get("sweep"), dict)
    except (tomllib.TOMLDecodeError, UnicodeDecodeError, OSError):
        return False


def check_sweep_file(path: str | Path) -> int:
    """``check SWEEP.toml``: load and plan (nothing runs); a bad file raises SweepError (exit 2)."""
    sw = load_sweep(path)
    grid = [a.name for a in sw.axes if not a.random]
    drawn = [a.name for a in sw.axes if a.random]
    print(f"{path}: OK (sweep of {sw.scenario.name}: {len(sw.runs)} runs"
          + (f", grid over {', '.join(grid)}" if grid else "")
          + (f", {sw.samples} draws of {', '.join(drawn)}" if drawn else "")
          + f"; metrics: {', '.join(m.name for m in sw.metrics) or 'none'})")
    return 0


def cmd_sweep(args) -> int:
    """``python -m orchestration sweep``: exit 0 when every run is ok, 1 when a run failed or the sweep was
    interrupted (the runs done are kept: start again to resume), 2 for a bad sweep file or usage."""
    from orchestration.errors import EXIT_FAIL, EXIT_OK

    sw = load_sweep(args.sweep)
    res = run_sweep(sw.source, workers=args.workers, scheduler=args.scheduler, out_dir=args.out,
                    progress=False if args.quiet else None, limit=args.limit, retry_failed=args.retry_failed,
                    plots=not args.no_plot, sweep=sw)
    where = f"Dask at {args.scheduler}" if args.scheduler else (
        f"{res.workers} local processes (Dask)" if res.workers > 1 else "serially (no Dask)")
    n = len(sw.runs)
    pending = res.count("pending")
    print(f"{sw.source}: {n} runs of {sw.scenario.name} ({'no-FMI' if sw.no_fmi else 'FMU'}), {where}: "
          f"{len(res.executed)} run now, {len(res.skipped)} done before"
          + (f", {len(res.reevaluated)} re-evaluated" if res.reevaluated else "")
          + f", {pending} pending; {res.wall_s:.1f} s")
    print(format_summary(sw, res.records, summarize(sw, res.records) if sw.metrics else []))
    bad = [r for r in res.records if r["status"] not in ("ok", "pending")]
    print(f"  index:   {res.index_path}")
    if res.summary_path:
        print(f"  summary: {res.summary_path}")
    for p in res.plots:
        print(f"  plot:    {p}")
    for r in bad[:10]:
        print(f"error: run {r['run']} {r['status']}: {r['error']}", file=sys.stderr)
    if len(bad) > 10:
        print(f"  ... {len(bad) - 10} more runs not ok (see index.csv)", file=sys.stderr)
    if res.interrupted:
        print(f"interrupted: {pending} runs pending; start the same command again to resume", file=sys.stderr)
    if bad or res.interrupted:
        return EXIT_FAIL
    if pending:
        print(f"  {pending} runs pending (--limit): start the same command again to continue")
    return EXIT_OK
