"""Reading a sweep file: every problem collected, nothing run.

:func:`load_sweep` checks the file one table at a time (``[sweep]`` options, ``[parameters]``
axes, ``[metrics]``), then the scenario it names: loaded and resolved once, then once more with
each varied value, so that a value the scenario refuses is reported before any run starts. Last it
plans the runs and gives each its key. The format is described in docs/sweeps.md.
"""
from __future__ import annotations

import inspect
import itertools
import json
import math
import re
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from orchestration import toml_read
from orchestration.errors import closest, counted
from orchestration.master.fmupath import _inside
from orchestration.master.scenario import _check_keys, load_raw, read_toml, split_ref
from orchestration.master.toml_read import TomlTooDeep, loads_toml
from orchestration.paths import FMU_DIR, PROJECT
from orchestration.sweep.key import code_hash, digest, file_digest, run_key
from orchestration.sweep.metrics import METRICS, resolve_dotted, vector_names
from orchestration.sweep.spec import (AXIS_KINDS, RANDOM_KINDS, RUNS_PER_PROCESS, Axis, GridKind, MetricSpec, RandomKind,
                                      Run, Sweep, SweepError, SweepOptions)

TOP_KEYS = ("title", "description", "sweep", "parameters", "metrics")
SWEEP_KEYS = ("scenario", "stop", "no_fmi", "combine", "samples", "seed", "runs_per_process", "timeout")
BUILTIN_KEYS = ("fn", "signal", "reference", "window", "band")
DOTTED_KEYS = ("fn", "signals", "window", "args", "time")
#: Columns of index.csv besides the parameters and metrics: no metric may be named like one.
INDEX_COLUMNS = ("run", "status", "wall_s", "worker", "error", "result")
#: Problems shown per varied parameter when its values make the scenario fail to resolve.
SHOWN_PER_AXIS = 5


def _num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v))


def _int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def load_sweep(path: str | Path, fmu_dir: Path = FMU_DIR) -> Sweep:
    """Read and check a sweep file and plan its runs; raises :class:`SweepError` listing every
    problem (of the sweep file, of the scenario, and of each varied value against the scenario)."""
    path = Path(path)
    data = _read_toml(path)
    if "sweep" not in data and ("simulation" in data or "components" in data):
        # A scenario given where a sweep file belongs: one message, not one per scenario table.
        raise SweepError([f"expected a sweep file (a [sweep] table naming a scenario, [parameters], [metrics]), "
                          f"got a scenario file: run it with `run {path}`, or name it in a sweep file's "
                          f"[sweep].scenario (examples: scenarios/sweeps/)"], str(path))
    problems: list[str] = []
    _check_keys("top level", data, TOP_KEYS, problems)
    opts = _parse_options(data, path, problems)
    axes = _parse_parameters(data.get("parameters", {}), opts, problems)
    target = _load_scenario(opts.scenario, opts.no_fmi, fmu_dir, problems)
    _check_stops(axes, opts.stop, target, problems)
    _check_values(target, opts, axes, problems)
    metrics = _parse_metrics(data.get("metrics", {}), axes, target, _shortest_stop(axes, opts.stop, target),
                             problems)
    if problems or opts.scenario is None:
        raise SweepError(problems, str(path))
    runs, _ = _plan(opts, axes, problems)
    if problems:
        raise SweepError(problems, str(path))
    return Sweep(**{f.name: getattr(opts, f.name) for f in fields(SweepOptions)}, source=path,
                 title=str(data.get("title", "")), scenario_start=target.start, scenario_stop=target.stop, axes=axes,
                 metrics=metrics, runs=runs, metrics_key=digest([m.to_dict() for m in metrics]),
                 source_hash=code_hash())


def _read_toml(path: Path) -> dict:
    """The sweep file's data, read as a scenario file is (a byte order mark dropped, a key
    defined twice named)."""
    if not path.is_file():
        raise SweepError([f"no such sweep file: {path}"], str(path))
    problems: list[str] = []
    data = read_toml(path, problems)   # the one TOML reader: depth limit, BOM, duplicate keys, UTF-8
    if data is None:
        raise SweepError(problems, str(path))
    return data


# -- [sweep] ----------------------------------------------------------------------------------------
def _parse_options(data: dict, path: Path, problems: list[str]) -> SweepOptions:
    """The ``[sweep]`` table checked; a wrong value is replaced by its default (the problem is
    recorded), so the later checks still run."""
    sw = data.get("sweep")
    if not isinstance(sw, dict):
        problems.append("missing [sweep] table (scenario = 'path/to/scenario.toml', ...)")
        sw = {}
    _check_keys("[sweep]", sw, SWEEP_KEYS, problems)
    scenario = _scenario_path(sw, path, problems) if isinstance(data.get("sweep"), dict) else None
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
    return SweepOptions(scenario=scenario, stop=stop, no_fmi=no_fmi, combine=combine, samples=samples, seed=seed,
                        runs_per_process=rpp, timeout=float(timeout) if timeout is not None else None)


def _scenario_path(sw: dict, path: Path, problems: list[str]) -> Path | None:
    """``[sweep].scenario``, relative to the sweep file, inside the project or the file's folder."""
    if "scenario" not in sw:
        problems.append("[sweep]: missing 'scenario' (a scenario file, relative to the sweep file)")
        return None
    if not isinstance(sw["scenario"], str) or not sw["scenario"]:
        problems.append(f"[sweep].scenario: expected a path to a scenario file, got {sw['scenario']!r}")
        return None
    p = Path(sw["scenario"])
    p = p if p.is_absolute() else path.parent / p
    if not _inside(p, [PROJECT.resolve(), path.parent.resolve()]):
        problems.append(f"[sweep].scenario: {sw['scenario']!r} resolves to {p.resolve()}, outside the project "
                        f"and the sweep file's folder")
        return None
    if not p.is_file():
        problems.append(f"[sweep].scenario: no such scenario file: {p}")
        return None
    return p.resolve()


# -- [parameters] -----------------------------------------------------------------------------------
def _parse_parameters(raw: Any, opts: SweepOptions, problems: list[str]) -> list[Axis]:
    """The axes in file order; checks that zipped axes have one length, that samples > 1 has
    something to draw, and that no grid value is listed twice."""
    flat: list[tuple[str, Any]] = []
    if not isinstance(raw, dict):
        problems.append(f"[parameters]: expected a table of 'comp.param = {{ values = [...] }}', got {raw!r}")
    else:
        _flatten_parameters(raw, "", flat)
    axes = [a for a in (_parse_axis(n, s, problems) for n, s in flat) if a is not None]
    grid_axes = [a for a in axes if not a.random]
    if opts.combine == "zip" and len({len(a.values) for a in grid_axes}) > 1:
        problems.append("[sweep].combine = 'zip': expected axes of one length, got "
                        + ", ".join(f"{a.name} ({len(a.values)})" for a in grid_axes))
    if opts.samples > 1 and not any(a.random for a in axes):
        problems.append(f"[sweep].samples = {opts.samples}: no parameter is drawn at random "
                        f"({', '.join(RANDOM_KINDS)}), so the samples would be identical runs")
    for a in grid_axes:
        seen = set()
        for v in a.values:
            k = json.dumps(v)
            if k in seen:
                problems.append(f"[parameters] {a.name}: value {v!r} is listed twice (the runs would be identical)")
            seen.add(k)
    return axes


def _flatten_parameters(table: dict, prefix: str, out: list[tuple[str, Any]]) -> None:
    """``ctrl.k = {...}`` (TOML dotted keys make nested tables) -> [("ctrl.k", {...})]."""
    for k, v in table.items():
        name = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict) and not any(kind in v for kind in AXIS_KINDS) and v:
            _flatten_parameters(v, name, out)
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
    if kind in RANDOM_KINDS:
        return _random_axis(where, name, kind, spec[kind], problems)
    return _grid_axis(where, name, kind, spec[kind], problems)


def _grid_axis(where: str, name: str, kind: GridKind, v: Any, problems: list[str]) -> Axis | None:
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
    if not (isinstance(v, list) and len(v) in (2, 3) and all(_int(x) for x in v) and (len(v) == 2 or v[2] != 0)):
        problems.append(f"{where}: range expected [start, stop] or [start, stop, step] of integers "
                        f"(stop excluded, as Python's range), got {v!r}")
        return None
    ints = tuple(range(*v))
    if not ints:
        problems.append(f"{where}: range {v!r} is empty (stop is excluded, as in Python's range)")
        return None
    return Axis(name, kind, v, ints)


def _random_axis(where: str, name: str, kind: RandomKind, v: Any, problems: list[str]) -> Axis | None:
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


# -- the scenario, and the varied values against it -------------------------------------------------
@dataclass
class _Target:
    """The scenario as the sweep's checks see it; ``scenario`` is None when it has problems."""

    scenario: Any = None
    interfaces: Any = None
    start: float = 0.0
    stop: float = math.inf
    recorded: list[str] = field(default_factory=list)   # "comp.var" of every recorded column


def _load_scenario(path: Path | None, no_fmi: bool, fmu_dir: Path, problems: list[str]) -> _Target:
    from orchestration.master.structure import load_interfaces, resolve

    target = _Target()
    if path is None:
        return target
    sp: list[str] = []
    scen = load_raw(path, sp, fmu_dir)
    if scen is not None:
        itfs = load_interfaces(scen, no_fmi, sp)
        st = resolve(scen, itfs, no_fmi, sp, None)
        if st is not None:
            target.recorded = [f"{st.components[ci].name}.{v}" for ci, v in st.recorded]
        if scen.timed:   # else its missing stop or step is reported: no stop time to compare with
            target.start, target.stop = scen.start, scen.stop
        if not sp:
            target.scenario, target.interfaces = scen, itfs
    problems += [f"scenario {path.name}: {p}" for p in sp]
    return target


def _check_stops(axes: list[Axis], stop: float | None, target: _Target, problems: list[str]) -> None:
    """Axis names ("comp.param" or "stop"), and every stop time inside the scenario's run."""
    stops = []
    for a in [a for a in axes if not a.random] + [a for a in axes if a.random]:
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
        if not _num(s) or not (target.start < s <= target.stop):
            problems.append(f"stop = {s!r}: expected a stop time after the scenario's start ({target.start:g} s) "
                            f"and not after its stop ({target.stop:g} s)")


def _check_values(target: _Target, opts: SweepOptions, axes: list[Axis], problems: list[str]) -> None:
    """Resolve the scenario with each distinct value of each varied parameter (random ones as
    drawn); report the problems the base scenario does not have, a few per parameter."""
    from orchestration.master.structure import resolve

    if target.scenario is None:
        return
    base: list[str] = []
    resolve(target.scenario, target.interfaces, opts.no_fmi, base, None)
    seen_problems = set(base)
    for a in axes:
        if a.name == "stop" or split_ref(a.name) is None:
            continue
        vals = list(a.values) if not a.random else [a.draw(opts.seed, s) for s in range(opts.samples)]
        shown = 0
        for v in dict.fromkeys(json.dumps(x) for x in vals):
            pp: list[str] = []
            resolve(target.scenario, target.interfaces, opts.no_fmi, pp, {a.name: json.loads(v)})
            new = [p for p in pp if p not in seen_problems]
            for p in new:
                seen_problems.add(p)
                if shown < SHOWN_PER_AXIS:
                    problems.append(f"[parameters] {a.name} = {v}: {p.replace(f'--set {a.name}: ', '')}")
                shown += 1
        if shown > SHOWN_PER_AXIS:
            problems.append(f"[parameters] {a.name}: ... and {shown - SHOWN_PER_AXIS} more problems of this kind")


def _shortest_stop(axes: list[Axis], stop: float | None, target: _Target) -> float:
    """The stop time of the shortest run (a metric window must fit in every run)."""
    axis_stops = [s for a in axes if not a.random and a.name == "stop" for s in a.values
                  if _num(s) and target.start < s <= target.stop]
    return min(axis_stops) if axis_stops else (stop if stop is not None else target.stop)


# -- [metrics] --------------------------------------------------------------------------------------
def _parse_metrics(raw: Any, axes: list[Axis], target: _Target, stop_min: float,
                   problems: list[str]) -> list[MetricSpec]:
    metrics: list[MetricSpec] = []
    if not isinstance(raw, dict):
        problems.append(f"[metrics]: expected a table of 'name = {{ fn = ..., signal = ... }}', got {raw!r}")
    elif target.scenario is not None:
        for name, spec in raw.items():
            m = _parse_metric(name, spec, target.recorded, target.start, stop_min, problems)
            if m is not None:
                metrics.append(m)
        taken = {a.name for a in axes} | set(INDEX_COLUMNS)
        for c in sorted({m.name for m in metrics} & taken):
            problems.append(f"[metrics] {c}: the name is taken by a parameter or an index column")
    return metrics


class _Parsed(NamedTuple):
    """What the built-in or the package form of a metric table gave."""

    signals: list
    reference: str | float | None
    band: float | None
    args: dict
    time: bool
    ok: bool


class _Signals:
    """Checks a signal name of one metric against what the scenario records."""

    def __init__(self, where: str, available: list[str], problems: list[str]) -> None:
        self.where, self.available, self.problems = where, available, problems
        self.vectors = vector_names(available)

    def check(self, s: Any, what: str, vector_ok: bool = False) -> bool:
        where, available, vectors = self.where, self.available, self.vectors
        if isinstance(s, str) and s in vectors and not vector_ok:
            self.problems.append(f"{where}: {what} {s!r} is a vector port; built-in metrics take one element, "
                                 f"e.g. '{s}[1]'")
            return False
        if not isinstance(s, str) or not (s in available or (vector_ok and s in vectors)):
            close = closest(s, available + (vectors if vector_ok else [])) if isinstance(s, str) else []
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            self.problems.append(f"{where}: {what} {s!r} is not recorded by the scenario{hint}; recorded: "
                                 f"{', '.join(available)}" + (f"; vector ports: {', '.join(vectors)}"
                                                             if vector_ok and vectors else ""))
            return False
        return True


def _parse_metric(name: str, spec: Any, available: list[str], start: float, stop_min: float,
                  problems: list[str]) -> MetricSpec | None:
    where = f"[metrics] {name}"
    fn = _metric_fn(where, name, spec, problems)
    if fn is None:
        return None
    dotted = fn not in METRICS
    _check_keys(where, spec, DOTTED_KEYS if dotted else BUILTIN_KEYS, problems)
    signals = _Signals(where, available, problems)
    parsed = (_parse_dotted if dotted else _parse_builtin)(where, fn, spec, signals, problems)
    if parsed is None:
        return None
    window, window_ok = _parse_window(where, spec.get("window"), start, stop_min, problems)
    if not (parsed.ok and window_ok):
        return None
    return MetricSpec(name, fn, tuple(parsed.signals), parsed.reference, window, parsed.band, dict(parsed.args),
                      parsed.time)


def _metric_fn(where: str, name: str, spec: Any, problems: list[str]) -> str | None:
    """The metric's ``fn``: a built-in name or "components.<module>:<function>" (None if wrong)."""
    if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", name):
        problems.append(f"{where}: a metric name must be an identifier (letters, digits, _)")
    if not isinstance(spec, dict):
        problems.append(f"{where}: expected a table {{ fn = ..., signal = ... }}, got {spec!r}")
        return None
    fn = spec.get("fn")
    if not isinstance(fn, str) or not fn:
        problems.append(f"{where}: missing 'fn': one of {', '.join(METRICS)} or 'components.<module>:<function>'")
        return None
    if fn not in METRICS and ":" not in fn:
        close = closest(fn, METRICS)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        problems.append(f"{where}: unknown metric function {fn!r}{hint}; built-in: {', '.join(METRICS)}; "
                        f"or 'components.<module>:<function>'")
        return None
    return fn


def _parse_dotted(where: str, fn: str, spec: dict, sig: _Signals, problems: list[str]) -> _Parsed | None:
    """A package metric: its signals (vector ports allowed), ``time``, ``args``, and whether the
    function can be called so. None when the function cannot be found at all."""
    ok = True
    signals = spec.get("signals")
    if not isinstance(signals, list) or not signals:
        problems.append(f"{where}: signals expected a non-empty list of recorded signals, got {signals!r}")
        signals, ok = [], False
    for s in signals:
        ok &= sig.check(s, "signal", vector_ok=True)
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
        f = resolve_dotted(fn)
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
    return _Parsed(signals, None, None, args, use_time, ok)


def _parse_builtin(where: str, fn: str, spec: dict, sig: _Signals, problems: list[str]) -> _Parsed:
    """A built-in metric: one scalar signal, a reference (signal or number), ``band`` for
    settling_time only."""
    ok = True
    signal_ = spec.get("signal")
    if signal_ is None:
        problems.append(f"{where}: missing 'signal' (a recorded 'comp.var')")
        ok = False
    else:
        ok &= sig.check(signal_, "signal")
    reference = spec.get("reference")
    if isinstance(reference, str):
        ok &= sig.check(reference, "reference")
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
    return _Parsed([signal_], reference, float(band) if band is not None and ok else None, {}, True, ok)


def _parse_window(where: str, window: Any, start: float, stop_min: float,
                  problems: list[str]) -> tuple[tuple[float, float] | None, bool]:
    """``window = [t0, t1]`` inside every run: (the window or None, whether it is right)."""
    if window is None:
        return None, True
    if not (isinstance(window, list) and len(window) == 2 and all(_num(x) for x in window)
            and window[0] < window[1]):
        problems.append(f"{where}: window expected [t0, t1] with t0 < t1 [s], got {window!r}")
        return None, False
    if window[0] < start - 1e-12 or window[1] > stop_min + 1e-9 * max(1.0, abs(stop_min)):
        problems.append(f"{where}: window {window} expected inside [{start:g}, {stop_min:g}] s "
                        f"(the start and the shortest run's stop time)")
        return None, False
    return (float(window[0]), float(window[1])), True


# -- the plan ---------------------------------------------------------------------------------------
def _plan(opts: SweepOptions, axes: list[Axis], problems: list[str]) -> tuple[list[Run], str]:
    """Every run in plan order (grid points, then the samples of each), and the code hash in
    their keys. Two runs with one key (the same parameters) are a problem."""
    code = code_hash(opts.scenario)
    scen_sha = file_digest(opts.scenario)
    grid_axes = [a for a in axes if not a.random]
    rand_axes = [a for a in axes if a.random]
    if grid_axes:
        points = (list(itertools.product(*[a.values for a in grid_axes])) if opts.combine == "grid"
                  else list(zip(*[a.values for a in grid_axes])))
    else:
        points = [()]
    runs: list[Run] = []
    keys: dict[str, int] = {}
    for g, point in enumerate(points):
        for s in range(opts.samples):
            drawn = {a.name: a.draw(opts.seed, s) for a in rand_axes}
            values = dict(zip([a.name for a in grid_axes], point)) | drawn
            params = {a.name: values[a.name] for a in axes}  # file order
            key = run_key(opts.scenario, scen_sha, params, params.get("stop", opts.stop), opts.no_fmi, code)
            if key in keys:
                problems.append(f"runs {keys[key]} and {len(runs)} have the same parameters {params}")
            keys[key] = len(runs)
            runs.append(Run(len(runs), params, g, key))
    return runs, code


# -- the entry points of `check` --------------------------------------------------------------------
def is_sweep_file(path: str | Path) -> bool:
    """A TOML file with a top-level [sweep] table (``check`` then checks it as a sweep)."""
    p = Path(path)
    if p.suffix != ".toml" or not p.is_file():
        return False
    try:
        return isinstance(loads_toml(p.read_text(encoding="utf-8-sig")).get("sweep"), dict)
    except (toml_read.TOMLDecodeError, TomlTooDeep, UnicodeDecodeError, OSError):
        return False


def check_sweep_file(path: str | Path) -> int:
    """``check SWEEP.toml``: load and plan (nothing runs); a bad file raises SweepError (exit 2)."""
    sw = load_sweep(path)
    grid = [a.name for a in sw.axes if not a.random]
    drawn = [a.name for a in sw.axes if a.random]
    print(f"{path}: OK (sweep of {sw.scenario.name}: {counted(len(sw.runs), 'run')}"
          + (f", grid over {', '.join(grid)}" if grid else "")
          + (f", {sw.samples} draws of {', '.join(drawn)}" if drawn else "")
          + f"; metrics: {', '.join(m.name for m in sw.metrics) or 'none'})")
    return 0
