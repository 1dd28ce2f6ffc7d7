"""Execution: the only code that calls FMI (or, with ``--no-fmi``, the blocks' Python classes).

One loop for both modes. Per base tick k (t = t0 + k*h, never accumulated):

1. phase A: the SystemStructure's set/get operations in dependency order (batched per component);
2. a NaN/Inf check of every value got, and the recorded row (every ``interval`` ticks);
3. phase B: late (non-feedthrough) input sets and ``doStep`` of every component that is due
   (component with step multiple m: every m-th tick, step m*h; inputs held in between).

Every value lives in one float array (:class:`~orchestration.master.layout.ValueLayout`), so an
input set is one ``np.take`` into a preallocated buffer plus one FMI call on cached ctypes arrays
(:mod:`orchestration.fmi.calls`). The ticks run in chunks of a few milliseconds of wall time; the
observers (:mod:`orchestration.master.observers`: recorder, profiler, progress bar, Ctrl-C, time
budget) are called at their record interval and at chunk boundaries, never in between. Every
instance is released in ``finally``.

Where the operations allow it, the chunks run in C instead (:mod:`orchestration.master.cloop`):
the same ticks, bit for bit; the span functions here are then the fallback and the reference.
"""
from __future__ import annotations

import gc
import math
import sys
import time as _time
from math import gcd
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from orchestration.errors import EXIT_FAIL, ModelTerminated, RunInterrupted, SimulationError
from orchestration.fmi import logs
from orchestration.fmi.adapter import ComponentAdapter
from orchestration.fmi.instance import open_fmu
from orchestration.fmi.me_group import attach_groups
from orchestration.master import grouped, isolated, isolated_links, isolating
from orchestration.files import folder_lock
from orchestration.fmi.loader import FmuLoader, default_loader, exit_main, exit_process, fmu_libraries_loaded
from orchestration.master import cloop
from orchestration.master.initialisation import initialise
from orchestration.master.kinds import LoopKind
from orchestration.master.extrapolate import Extrapolation
from orchestration.master.layout import ValueLayout
from orchestration.master import couplingrun
from orchestration.master.loopexec import LoopStats
from orchestration.master.retry import Retrier, span_retry
from orchestration.master.varstep import VariableStep
from orchestration.master.observers import (InterruptGuard, Observer, Operations, Progress, RunEnd, RunInfo,
                                            TimeBudget, overrides)
from orchestration.master.profiling import Profiler
from orchestration.master.recorded import block_get
from orchestration.master.recorder import Recorder, write_json
from orchestration.master.result import RunResult
from orchestration.master.runinfo import run_info
from orchestration.master.resultfiles import DEFAULT_FORMATS, parse_formats, write_end_files
from orchestration.master.scenario import tick_count
from orchestration.master.spans import (Context, last_tick, record, span as span_single, span_multirate, unpacked,
                                        with_status)
from orchestration.master.strings import string_records, string_transfers
from orchestration.master.structure import CompStructure, SystemStructure
from orchestration.runstatus import MASTER, on_rescue, status as run_status

# Imported from here by the commands and scripts (``from orchestration.master.execution import exit_main``).
__all__ = ["Execution", "RunResult", "execute", "horizon", "exit_main", "exit_process", "fmu_libraries_loaded"]

# A chunk of ticks between two observer calls lasts about CHUNK_S of wall time, and never much more
# than CHUNK_MAX_S (it ends after the tick that passes it, in C as in Python).
CHUNK_S = 0.02
CHUNK_MAX_S = 0.1
MAX_CHUNK = 1 << 16


# ============================================================================================
# the no-FMI adapter: a block's Python class
# ============================================================================================
class _PyComponent(ComponentAdapter):
    """A block's Python class driven directly (the no-FMI mode): the FMU's twin without FMI."""

    def __init__(self, cs: CompStructure, t0: float, stop: float):
        from components.core.block import ParamValues
        from components.registry import block_class

        self.name = cs.name
        self.cs = cs
        cls = block_class(cs.registry_name)
        values = ParamValues(cls.Params)   # the same assembly as the FMU face's
        for var, v in cs.params:
            values.set(var.name, v)
        self.t = t0
        try:
            self.block = cls(values.params())
        except Exception as exc:
            raise SimulationError(cs.name, t0, f"invalid parameters: {type(exc).__name__}: {exc}") from exc
        in_pos = {n: i for i, n in enumerate(v.name for v in cs.itf.of("input"))}
        out_pos = {n: i for i, n in enumerate(v.name for v in cs.itf.of("output"))}
        self.u = cls.default_inputs()
        self._in_pos, self._out_pos = in_pos, out_pos
        self._y = None

    def make_set(self, names: list[str], ext: np.ndarray, src: np.ndarray) -> Callable[[float], None]:
        pos = np.array([self._in_pos[n] for n in names], dtype=np.intp)
        u = self.u

        def op(t: float) -> None:
            u[pos] = ext[src]
            self._y = None
        return op

    def make_get(self, names: list[str], ext: np.ndarray, lo: int, hi: int) -> Callable[[float], None]:
        if any(n not in self._out_pos for n in names):   # a recorded input or parameter (master/recorded.py)
            return block_get(self.cs, self.u, self._in_pos, names, ext, lo)
        pos = np.array([self._out_pos[n] for n in names], dtype=np.intp)
        contiguous = bool(len(pos) and np.all(np.diff(pos) == 1))
        a, b = (int(pos[0]), int(pos[-1]) + 1) if contiguous else (0, 0)
        name = self.name

        def op(t: float) -> None:
            y = self._y
            if y is None:
                try:
                    # The block's own clock, as an FMU keeps it (previous point + step size): it
                    # can differ from t0 + k*h by an ulp, and FMU and no-FMI runs must agree.
                    y = self.block.outputs(self.t, self.u)
                except Exception as exc:
                    raise SimulationError(name, t, f"{type(exc).__name__}: {exc}") from exc
                self._y = y
            ext[lo:hi] = y[a:b] if contiguous else y[pos]
        return op

    def make_step(self) -> Callable[[float, float], None]:
        name, block, u = self.name, self.block, self.u

        def op(t: float, dt: float) -> None:
            try:
                block.advance(t, dt, u)
            except Exception as exc:
                raise SimulationError(name, t, f"{type(exc).__name__}: {exc}") from exc
            self.t = t + dt
            self._y = None
        return op

    def exit_initialization(self, t0: float) -> None:
        pass   # the block was built from its parameters; its inputs were set like an FMU's

    def close(self, failed: bool) -> None:
        pass


# ============================================================================================
# the loop
# ============================================================================================
class Execution:
    """One run of a SystemStructure over ``n_ticks`` base steps, watched by ``observers``.

    ``run()`` loads and instantiates every component (FMUs through ``loader``), builds the
    operations of a tick, runs the ticks and releases every instance; it never raises for a
    simulation failure (see :class:`~orchestration.master.observers.RunEnd`)."""

    def __init__(self, st: SystemStructure, n_ticks: int, t_stop: float, observers: Sequence[Observer] = (),
                 loader: FmuLoader | None = None, log_level: str = logs.DEFAULT_LEVEL):
        self.st, self.n_ticks, self.t_stop = st, int(n_ticks), float(t_stop)
        self.log_level = logs.check_level(log_level)   # --log: what the FMUs' messages print (fmi/logs.py)
        self.log_summary: dict | None = None           # after run(): their counts and last messages
        self.t0, self.h = st.scenario.start, st.scenario.step
        self.observers = list(observers)
        isolating.refuse(st, loader, grouped.needs_calls_here(self.observers))   # what cannot follow FMUs into helpers
        self.loader = loader if loader is not None else default_loader()
        self.layout = ValueLayout(st)
        self.extrapolation = Extrapolation(st, self.layout)   # Jacobi's extrapolated inputs (master/extrapolate.py)
        self.adapters: list[ComponentAdapter] = []
        self.at = [0]                     # the tick being run (set at chunk ends and on an exception)
        # recorded String outputs: "comp.var" -> [(t, text)] at t0 and at every change
        self.string_log: dict[str, list[tuple[float, str]]] = {f"{st.components[ci].name}.{v}": [] for ci, v in st.strings}
        self.loop: LoopKind = ""                # "c" or "python" once the ticks start (master/cloop.py)
        self.loop_note: str | None = None       # why not C
        self.loop_callbacks: str | None = None  # on the C loop: what it calls back in Python, and why
        self.runner: cloop.CTicks | None = None
        self._helpers: list = []          # the helper processes of isolated components, once started
        self.group: isolated.Group | None = None   # their steps' group (master/isolated.py)
        self.grouped: grouped.GroupedRun | None = None   # --isolate: the whole run in a helper (master/grouped.py)
        self.loop_started: float | None = None    # perf_counter() when the ticks started
        self.loop_stats = LoopStats()     # the algebraic loops' solves (master/loopexec.py)
        self.retrier: Retrier | None = None   # step_retry: the rollbacks (master/retry.py)
        self.varstep: VariableStep | None = None   # variable_step: the step control (master/varstep.py)
        # (context, first, rest, recorders) once the ticks start: what an early end needs
        self._loop: tuple[Context, Operations, Operations, list] | None = None

    def run(self) -> RunEnd:
        if grouped.wanted(self):        # --isolate: every FMU and this loop in one helper process
            self.grouped = grouped.GroupedRun(self)
            return self.grouped.execute()
        error: SimulationError | None = None
        terminated: ModelTerminated | None = None
        wall0 = _time.perf_counter()
        loop0 = None
        gc_was_enabled = gc.isenabled()
        try:
            info = RunInfo(self.st, self.n_ticks, self.t0, self.h, self.t_stop, self.layout.columns)
            run_status().begin_run()
            run_status().at("(master)", "", self.t0)
            for o in self.observers:
                o.on_start(info)
            self._open()
            first, rest = self._operations()
            # The loop makes no reference cycles; the FMI calls make many short-lived lists, which
            # trigger collections that cost more than the blocks themselves on light models.
            gc.disable()
            loop0 = self.loop_started = _time.perf_counter()   # the profile's master share is the loop's
            # The non-finite check sums the outputs; huge finite values may overflow that sum
            # (the values are then checked one by one), which must not print numpy warnings.
            with np.errstate(over="ignore", invalid="ignore"):
                self._ticks(first, rest)
        except ModelTerminated as exc:
            error = isolated.posted_failure(self.group)     # an isolated step before it in phase B failed
            if error is None:
                terminated = exc
                try:
                    self._end_early(exc)
                except SimulationError as exc2:   # the early end's own tick failed: that is the run's error
                    error = exc2
        except SimulationError as exc:
            error = isolated.posted_failure(self.group) or exc
        except KeyboardInterrupt:   # a second Ctrl-C, or one where no InterruptGuard could be installed
            error = RunInterrupted(self.t0 + self.at[0] * self.h)
        finally:
            # Also when something other than a simulation failure propagates (a bug, a bad
            # MARINE_FMU_CALLS): instances are released and observers close their files.
            if gc_was_enabled:
                gc.enable()
            t_end = _time.perf_counter()
            for o in self.observers:
                if overrides(o, "on_loop_end"):
                    o.on_loop_end()
            self._close(error is not None)
            if error is None:
                error = isolated.release_error(self.adapters)
            sinks = [getattr(a, "log", None) for a in self.adapters]
            self.log_summary = logs.summary([s for s in sinks if s is not None], self.log_level)
            end = RunEnd(self.at[0], error, t_end - wall0, (loop0 if loop0 is not None else t_end) - wall0,
                         t_end - loop0 if loop0 is not None else 0.0, terminated if error is None else None)
            self._finish(end)
        return end

    def open(self) -> tuple[Operations, Operations]:
        """Instantiate every component and return the operations of tick 0 and of the later ticks,
        for a caller that runs the ticks itself (the inner master of a subsystem FMU,
        orchestration/exchange/fmu_export/subsystem_slave.py); release them with ``close``."""
        self._open()
        return self._operations()

    def close(self, failed: bool) -> None:
        self._close(failed)

    def _open(self) -> None:
        t0, stop = self.t0, self.t_stop
        # --isolate with an observer that needs every FMU call in this process (the profiler):
        # a helper process per component instead of one for the run (master/grouped.py)
        helpers = isolated.start_helpers(self.st.components, t0, stop, self._helpers,
                                         isolated.run_deadline(self.observers), every=self.st.isolate == "group")
        for cs in self.st.components:
            if self.st.no_fmi and cs.itf.fmi_version == "python":   # FMUs too: a subsystem FMU's inner master
                self.adapters.append(_PyComponent(cs, t0, stop))
            elif cs.name in helpers:    # its FMU in a helper process (master/isolated.py)
                self.adapters.append(helpers[cs.name])
                helpers[cs.name].open(t0, stop)
            else:
                open_fmu(cs, self.loader, t0, stop, self.adapters, self.log_level)
        attach_groups(self.st.me_groups, self.adapters, self.st.components)   # one CVode for each (fmi/me_group.py)
        initialise(self.st, self.layout, self.adapters, t0, self.loop_stats)

    def _close(self, failed: bool) -> None:
        for r in (self.retrier, self.varstep):
            if r is not None:
                r.release()
        for a in self.adapters + [h for h in self._helpers if h not in self.adapters]:
            try:
                a.close(failed)
            except Exception:  # noqa: BLE001 - releasing must not hide the run's own error
                pass

    def _finish(self, end: RunEnd) -> None:
        if end.error is not None:
            for o in self.observers:
                if overrides(o, "on_failure"):
                    o.on_failure(end.error)
        for o in self.observers:
            o.on_finish(end)

    def _operations(self) -> tuple[Operations, Operations]:
        """The operations of tick 0 and of every later tick (they differ only where a delayed
        edge reads its initial value at tick 0), as the call paths built them."""
        first = self._build(True)
        rest = self._build(False) if self.layout.has_delayed else first
        self.group = isolated_links.link_operations(self, first, rest)   # master/isolated_links.py
        return first, rest

    def _instrumented(self, first: Operations, rest: Operations) -> tuple[Operations, Operations]:
        """The operations as the observers that wrap them (the profiler) make them: the Python loop's."""
        for o in self.observers:
            if overrides(o, "instrument"):
                same = rest is first
                first = o.instrument(first)
                rest = first if same else o.instrument(rest)
        return first, rest

    def _build(self, first_tick: bool) -> Operations:
        lay, ad, ops = self.layout, self.adapters, Operations()
        gets = iter(lay.get_ranges)
        for ci, kind, names in self.st.phase_a:
            if kind == "set":
                setter = ad[ci].make_set(names, lay.ext, lay.sources(ci, names, first_tick))
                ops.a.append((ci, kind, lay.with_transforms(ci, names, first_tick, setter)))
            else:
                lo, hi = next(gets)
                ops.a.append((ci, kind, ad[ci].make_get(names, lay.ext, lo, hi)))
        ops.a = couplingrun.solve_loops(self, ops.a, first_tick)   # the algebraic loops' solve, if any
        ops.a += string_transfers(self.st.components, ad) + string_records(self.st, ad, self.string_log)
        ops.a += self.extrapolation.operations(lay, first_tick)   # Jacobi's extrapolated inputs, before the row
        ops.a += lay.extras.operations(lay, ad, first_tick, self.extrapolation.inputs)   # recorded locals, inputs, parameters (none by default)
        for ci, names in self.st.phase_b:
            src = self.extrapolation.redirect(ci, names, lay.sources(ci, names, first_tick))
            setter = ad[ci].make_set(names, lay.ext, src) if names else None
            if setter is not None:
                setter = lay.with_transforms(ci, names, first_tick, setter)
            ops.b.append((ci, setter, ad[ci].make_step()))
        return ops

    def _recording(self) -> tuple[Callable, int, list[Observer]]:
        """(the call of a recorded tick, every how many ticks, the recording observers)."""
        recs = [o for o in self.observers if o.interval > 0 and overrides(o, "on_record")]
        if not recs:
            return (lambda k, t, v: None), self.n_ticks + 1, recs
        if len(recs) == 1:
            return recs[0].on_record, recs[0].interval, recs
        every = 0
        for o in recs:
            every = gcd(every, o.interval)

        def fan_out(k, t, values):
            for o in recs:
                if k % o.interval == 0:
                    o.on_record(k, t, values)
        return fan_out, every, recs

    def _ticks(self, first: Operations, rest: Operations) -> None:
        """Tick 0, then chunks of ticks with the observers called between them, then the last tick
        (phase A and its row only: nothing steps beyond the stop time). In C where the operations
        allow it (master/cloop.py), else in Python."""
        n, t0, h, lay, at = self.n_ticks, self.t0, self.h, self.layout, self.at
        rec, every, recs = self._recording()
        hooks = [o.on_step_done for o in self.observers if overrides(o, "on_step_done")]
        comps = self.st.components
        ctx = Context(t0, h, n, lay.ext, lay.ext[:lay.n_out], lay.nonfinite_error, rec, every, lay.rec_pos,
                       lay.prev_dst if lay.has_delayed else None, lay.prev_src, at)
        python_why = couplingrun.start(self)    # loops, retries, extrapolation: Python (master/couplingrun.py)
        self.loop_note = cloop.unsupported(self.observers, self.st.no_fmi) or python_why
        if self.loop_note is None:
            self.loop = "c"
            self._loop = (ctx, first, rest, recs)     # what an early end (an FMU's terminate request) needs
            timers = [o for o in self.observers if overrides(o, "on_plan_times")]
            runner = self.runner = cloop.CTicks(first, rest, comps, ctx, recs, timers)
            self.loop_callbacks = runner.callback_note()
            span0 = span = runner.span
        else:
            self.loop = "python"
            first, rest = self._instrumented(first, rest)
            if not self.st.no_fmi:   # the C loop writes the status record itself; --no-fmi runs no native code
                same = rest is first
                first = with_status(first, comps, run_status())
                rest = first if same else with_status(rest, comps, run_status())
            self._loop = (ctx, first, rest, recs)
            multirate = any(c.step_multiple > 1 for c in comps)
            spans = span_multirate if multirate else span_single
            if self.retrier is not None:
                spans = span_retry(self.retrier)
            first_ops, rest_ops = unpacked(first, comps, multirate), unpacked(rest, comps, multirate)
            if self.varstep is not None:    # its own communication points, rows on the grid (master/varstep.py)
                self._loop = None           # an FMU's terminate request ends such a run as a failure
                return self.varstep.run(first_ops[0], *rest_ops, ctx, hooks, recs)

            def span0(k, k_end, max_wall=math.inf):
                return spans(k, k_end, *first_ops, ctx, _time.perf_counter() + max_wall)

            def span(k, k_end, max_wall=math.inf):
                return spans(k, k_end, *rest_ops, ctx, _time.perf_counter() + max_wall)
        if n > 0:
            span0(0, 1)
            k, chunk = 1, 16
            pc = _time.perf_counter
            while k < n:
                k_end = min(n, k + chunk)
                c0 = pc()
                # A chunk also ends after CHUNK_MAX_S of wall time, at a tick boundary: an FMU
                # that turns slow mid-run cannot hold the observers off for a chunk sized for
                # fast steps.
                k = at[0] = span(k, k_end, CHUNK_MAX_S)
                # Chunks of about CHUNK_S: observers are called often enough for a bar and a Ctrl-C
                # to answer at once, and rarely enough to cost nothing per tick.
                dt = pc() - c0
                if k < k_end:
                    chunk = max(1, chunk // 4)
                elif dt < CHUNK_S and chunk < MAX_CHUNK:
                    chunk *= 2
                elif dt > 4 * CHUNK_S and chunk > 1:
                    chunk //= 2
                t = t0 + k * h
                for hook in hooks:
                    stop = hook(k, t)
                    if stop is not None:
                        raise stop
        at[0] = n
        if self.loop == "c":
            self.runner.last(n)
            record(n, t0 + n * h, ctx, recs)
        else:
            last_tick(t0 + n * h, (first_ops if n == 0 else rest_ops)[0], ctx, recs, multirate)

    def deliver_pending(self) -> None:
        """Hand the rows the C loop recorded in the current chunk to the recorders (the time
        budget's watchdog calls it while the loop is stuck inside an FMU call)."""
        if self.grouped is not None:
            self.grouped.deliver()
        elif self.runner is not None:
            self.runner.deliver()

    def _end_early(self, exc: ModelTerminated) -> None:
        """An FMU asked to end the simulation in phase B of tick k (the step from t to t + h):
        the components after it in phase B still take that step, then phase A of tick k + 1
        gets every output and its row is recorded (as FMPy records the state after the step
        that asked), and the run ends there. Re-raises ``exc`` when it came before the loop."""
        loop = self._loop
        names = [c.name for c in self.st.components]
        if loop is None or exc.component not in names:
            raise exc
        ctx, first, rest = loop[:3]
        recs = loop[3]
        isolated_links.end_ahead(self.adapters)     # phase A of the last tick only
        k, comps, h = self.at[0], self.st.components, self.h
        if self.loop == "c":
            self.runner.finish(k, names.index(exc.component))
            self.at[0] = k + 1
            record(k + 1, self.t0 + (k + 1) * h, ctx, recs)
            return
        ops, t = (first if k == 0 else rest), self.t0 + k * h
        stopper = names.index(exc.component)
        order = [ci for ci, _setter, _step in ops.b]
        # an isolated component's request is learnt where the posted steps are waited for
        stopped_in = names.index(getattr(exc, "stopped_in", exc.component))
        for ci, setter, step in ops.b[order.index(stopped_in) + 1:]:
            m = comps[ci].step_multiple
            if k % m == 0:
                if setter is not None:
                    setter(t)
                step(t, min(m, ctx.n - k) * h)
        if ctx.prev_dst is not None:
            ctx.ext[ctx.prev_dst] = ctx.ext[ctx.prev_src]
        k += 1
        self.at[0] = k
        t = self.t0 + k * h
        for ci, kind, op in rest.a:
            # The component that asked to stop takes no more inputs; its outputs are still read.
            if k % comps[ci].step_multiple == 0 and not (ci == stopper and kind == "set"):
                op(t)
        if not math.isfinite(ctx.outs.sum()):
            err = ctx.nonfinite(t)
            if err is not None:
                raise err
        record(k, t, ctx, recs)


# ============================================================================================
# a run with its usual observers
# ============================================================================================
def horizon(st: SystemStructure, stop: float | None = None) -> tuple[float, int]:
    """(stop time, number of base ticks) of a run of ``st`` to ``stop`` (default and upper bound:
    the scenario's stop): where a run's tick count comes from, computed once and passed on."""
    scen = st.scenario
    if stop is None or float(stop) >= scen.stop:
        return scen.stop, scen.n_steps
    return float(stop), tick_count(scen.start, float(stop), scen.step)


def execute(st: SystemStructure, out_dir: Path | None = None, progress: bool | None = None,
            stop: float | None = None, profile: bool = False, *, ticks: int | None = None,
            timeout: float | None = None, observers: Sequence[Observer] = (),
            loader: FmuLoader | None = None, timeout_from: float | None = None,
            log: str = logs.DEFAULT_LEVEL, formats: Sequence[str] = DEFAULT_FORMATS) -> RunResult:
    """Run the structure with a recorder and a Ctrl-C guard (and, as asked, a profiler, a progress
    bar, a time budget and more ``observers``); never raises for a simulation failure (see
    ``RunResult.ok``; Ctrl-C gives a RunInterrupted error, the budget a RunTimeout).

    ``ticks``: the number of base ticks when the caller has derived it already (from ``stop`` with
    :func:`horizon`); ``loader``: where FMUs are extracted and wrapped (default: the process's).
    ``timeout``: wall-clock budget in seconds; a run stuck inside an FMU call past it (and a grace
    period) ends the process with exit code 1 after flushing the recorded rows (see TimeBudget);
    ``timeout_from``: the ``time.monotonic()`` it counts from (default: the start of the run).
    ``log``: ``--log``, what the FMUs' log messages print on stderr and which categories they
    are given (``error``, ``warning``, ``info``, ``debug``; orchestration/fmi/logs.py).
    ``formats``: the files written into ``out_dir`` (master/resultfiles.py: csv, npz, mat, h5).
    """
    logs.check_level(log)
    formats = parse_formats(formats)
    isolating.refuse(st, loader, profile or grouped.needs_calls_here(observers))   # before any file is written
    t_stop, n_ticks = horizon(st, stop)
    n_ticks = n_ticks if ticks is None else int(ticks)
    if out_dir is None:
        return _execute(st, None, progress, t_stop, n_ticks, profile, timeout, observers, loader, timeout_from, log,
                        formats)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with folder_lock(out_dir):   # one run per output folder at a time (re-entrant: run_structure holds it too)
        return _execute(st, out_dir, progress, t_stop, n_ticks, profile, timeout, observers, loader, timeout_from,
                        log, formats)


def _execute(st: SystemStructure, out_dir: Path | None, progress: bool | None, t_stop: float, n_ticks: int,
             profile: bool, timeout: float | None, observers: Sequence[Observer],
             loader: FmuLoader | None, timeout_from: float | None, log: str, formats: Sequence[str]) -> RunResult:
    scen = st.scenario
    csv_path = None
    if out_dir is not None:
        csv_path = out_dir / f"{scen.source.stem}.csv"
    rec = Recorder(st.column_names(), csv_path, scen.output_interval)
    prof = Profiler() if profile else None
    watch: list[Observer] = [rec, InterruptGuard()]
    if prof is not None:
        watch.append(prof)
    if (sys.stderr.isatty() if progress is None else bool(progress)):
        watch.append(Progress())
    runs: list[Execution] = []
    if timeout is not None:
        watch.append(TimeBudget(timeout, lambda error: _abort(error, rec, runs), start=timeout_from))
    run = Execution(st, n_ticks, t_stop, watch + list(observers), loader, log)
    runs.append(run)
    record = run_status()
    # The supervisor appends rescued rows to, and names, the file the rows are in now: the partial one.
    record.note(csv=str(rec.csv_path or ""))
    record.recording(rec.interval, scen.start, scen.step)
    # A supervisor's request to end a run stuck in an FMU (a second Ctrl-C or SIGTERM): the rows
    # so far to disk, the reason, the exit code of the signal (orchestration/supervise.py).
    on_rescue(lambda signum: _abort(_stuck_interruption(signum, rec), rec, runs, 128 + signum))
    try:
        end = run.run()
    finally:
        on_rescue(None)
    if end.error is None:
        rec.complete(keep="csv" in formats)   # the rows become <stem>.csv only now: a file of that name is a whole run
        record.note(csv=str(rec.csv_path or ""))
    res = RunResult(columns=run.layout.columns, table=rec.table.copy(), units={"time": "s", **run.layout.units},
                    ok=end.error is None, error=end.error, scenario=str(scen.source), csv_path=rec.csv_path,
                    wall_time=end.wall, steps=end.ticks, sim_time=end.ticks * scen.step,
                    profile=prof.profile if prof else None, setup_time=end.setup, structure=st,
                    terminated=end.terminated, strings=run.string_log, loop=run.loop, loop_note=run.loop_note,
                    loop_callbacks=run.loop_callbacks, log=run.log_summary, coupling=couplingrun.summary(run))
    if out_dir is not None:
        res.files = ({"csv": rec.csv_path} if rec.csv_path is not None else {}) | write_end_files(
            out_dir, scen.source.stem, formats, res.columns, res.units, res.table, end.error is None)
        res.npz_path = res.files.get("npz")
        write_json(out_dir / "run.json", run_info(res, st, t_stop))
    return res


def _stuck_interruption(signum: int, rec: Recorder) -> RunInterrupted:
    now = run_status().read()
    if now.component == MASTER:   # in the master's own code (--no-fmi writes no record): its last row
        return RunInterrupted(rec.last_time if rec.last_time is not None else now.time, signum, "the master")
    return RunInterrupted(now.time, signum, now.doing())


def _abort(error: SimulationError, rec: Recorder, runs: list[Execution], code: int = EXIT_FAIL) -> None:
    """The end of a run stuck inside an FMU call (the timeout watchdog; a supervisor's request
    after a second signal): keep the rows, say why, end the process with ``code``."""
    # The loop's thread may be busy in Python (a PythonFMU do_step that never returns): take the
    # GIL back from it after 0.1 ms instead of 5 ms at each of the many calls that release it.
    sys.setswitchinterval(1e-4)
    for run in runs:
        run.deliver_pending()     # the rows the C loop recorded in the chunk it is stuck in
    if getattr(error, "doing", None) == "the master" and rec.last_time is not None:
        error.time = rec.last_time   # the Python loop records every tick itself: its last row
    rec.on_failure(error)
    print(f"error: {error}", file=sys.stderr)
    if rec.csv_path is not None and rec.last_time is not None:
        print(f"  results up to t = {rec.last_time:g} s are on disk: {rec.csv_path}", file=sys.stderr)
    run_status().set_verdict(code)
    exit_process(code, force=True)
