"""Observers: what watches a run without being part of the loop (libcosim's ``observer`` is the model).

The loop (:class:`~orchestration.master.execution.Execution`) knows nothing of CSV files, progress
bars, profilers, signals or clocks; each of those is an :class:`Observer` it calls at fixed points:

==================================  ===========================================================
``on_start(info)``                  once, before any FMU is loaded (:class:`RunInfo`)
``instrument(ops)``                 once, after instantiation: may wrap the tick's operations
``on_record(tick, t, values)``      every ``interval`` ticks and at the last one (recorded values)
``on_records(ticks, rows)``         the C loop's rows of one chunk at once (rows[:, 0] is t);
                                    by default one ``on_record`` per row
``on_step_done(tick, t)``           at chunk boundaries (every few ms of wall time, never per
                                    tick); may return a SimulationError to end the run there
``on_loop_end()``                   after the last tick (also after a failure), before any instance
                                    is released: the recorder writes its rows, so that a crash in
                                    ``fmi2FreeInstance`` loses none
``on_failure(error)``               when the run fails, is interrupted or times out
``on_finish(end)``                  always, after every instance is released (:class:`RunEnd`)
``on_plan_times(times)``            an observer that wraps the operations (``instrument``) and
                                    can take the C loop's timings instead: at each chunk end,
                                    {(component index, "set"|"get"|"step"): seconds}
==================================  ===========================================================

The loop calls only what an observer overrides, so an observer costs nothing where it does
nothing; an observer with ``interval = 0`` is never called per tick.

Here: :class:`Progress` (the bar), :class:`InterruptGuard` (Ctrl-C stops at the next chunk
boundary) and :class:`TimeBudget` (``--timeout``). The recorder is
:class:`orchestration.master.recorder.Recorder`, the profiler
:class:`orchestration.master.profiling.Profiler`.
"""
from __future__ import annotations

import math
import signal
import sys
import threading
import time as _time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable

from orchestration.errors import RunInterrupted, RunTimeout, SimulationError
from orchestration.master.kinds import OpKind
from orchestration.runstatus import status as run_status

if TYPE_CHECKING:  # pragma: no cover
    from orchestration.master.structure import SystemStructure


@dataclass
class RunInfo:
    """What an observer learns at the start of a run."""

    structure: SystemStructure
    n_ticks: int                     # base ticks to run (t = t0 + k*h, k = 0 .. n_ticks)
    t0: float
    h: float
    t_stop: float
    columns: list[str]               # "time", then "comp.var" of each recorded value


@dataclass
class RunEnd:
    """How a run ended: ``ticks`` base steps completed, the error (None if it reached its stop)."""

    ticks: int
    error: SimulationError | None
    wall: float                      # s, from the start of the run to the end of the loop
    setup: float                     # s of ``wall`` before the first tick (loading, instantiation)
    loop_wall: float                 # s in the tick loop
    terminated: SimulationError | None = None   # an FMU's request to end the run early (a clean end)


@dataclass
class Operations:
    """One tick's calls, in order. Phase A: (component index, "set"|"get", op(t)) in dependency
    order; phase B: (component index, late set op(t) or None, doStep op(t, dt)) per component."""

    a: list[tuple[int, OpKind, Callable[[float], None]]] = field(default_factory=list)
    b: list[tuple[int, Callable[[float], None] | None, Callable[[float, float], None]]] = field(default_factory=list)


class Observer:
    """Base class: every hook does nothing (see the module docstring for when each is called)."""

    interval = 0          # call on_record every `interval` ticks (and at the last tick); 0: never

    def on_start(self, info: RunInfo) -> None:
        pass

    def instrument(self, ops: Operations) -> Operations:
        return ops

    def on_record(self, tick: int, t: float, values) -> None:
        pass

    def on_records(self, ticks, rows) -> None:
        for k, row in zip(ticks, rows):
            self.on_record(int(k), float(row[0]), row[1:])

    def on_step_done(self, tick: int, t: float) -> SimulationError | None:
        return None

    def on_failure(self, error: SimulationError) -> None:
        pass

    def on_loop_end(self) -> None:
        pass

    def on_plan_times(self, times: dict) -> None:
        pass

    def on_finish(self, end: RunEnd) -> None:
        pass


def overrides(obs: Observer, hook: str) -> bool:
    """True if ``obs`` does something in ``hook`` (the loop skips the others)."""
    return getattr(type(obs), hook) is not getattr(Observer, hook)


PROGRESS_AFTER_S = 2.0


class Progress(Observer):
    """A tqdm bar on stderr, shown once a run has taken PROGRESS_AFTER_S of wall time."""

    def __init__(self, after_s: float = PROGRESS_AFTER_S):
        self.after_s = after_s
        self.bar = None
        # of the run, set at its start: its ticks, its span (s), its start (wall clock), ticks shown
        self.n, self.horizon, self.start, self.done = 0, 0.0, 0.0, 0

    def on_start(self, info: RunInfo) -> None:
        self.n, self.horizon, self.start, self.done = info.n_ticks, info.t_stop - info.t0, _time.perf_counter(), 0

    def on_step_done(self, tick: int, t: float) -> None:
        if self.bar is None:
            if _time.perf_counter() - self.start > self.after_s:
                self.bar = _bar(self.n, self.horizon, tick)
                self.done = tick
        else:
            self.bar.update(tick - self.done)
            self.done = tick
        return None

    def on_finish(self, end: RunEnd) -> None:
        if self.bar is not None:
            self.bar.close()


def _bar(n_ticks: int, horizon: float, done: int):
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return None
    return tqdm(total=n_ticks, initial=done, unit="step", unit_scale=True, desc=f"simulating {horizon:g} s",
                leave=False, file=sys.stderr)


class InterruptGuard(Observer):
    """Ctrl-C (SIGINT) and SIGTERM end the run at the next chunk boundary, as "interrupted by the
    user at t = ..." (exit 130) or "terminated by SIGTERM at t = ..." (exit 143), every row kept.

    Python raises KeyboardInterrupt wherever the main thread is when SIGINT arrives, and in FMU
    mode that is mostly inside a PythonFMU FMU's embedded Python: the FMU then reports it as its
    own failure. While the run goes, a signal only sets a flag that the loop reads between chunks
    (at most CHUNK_MAX_S apart), so the interrupt never lands inside an FMU. A second signal raises
    KeyboardInterrupt at once (for a run that no longer reaches a chunk boundary) - unless a
    supervisor watches the process (orchestration/supervise.py), which then ends a run stuck in an
    FMU itself, keeping its rows. Only installed in the main thread, and only over the default
    handlers (a process that ignores a signal keeps ignoring it).
    """

    def __init__(self) -> None:
        self.requested = 0            # the signal asked for (0: none)
        self._previous: dict[int, Any] = {}    # signal.signal's return values (handlers, or ints)

    def on_start(self, info: RunInfo) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        for signum, default in ((signal.SIGINT, signal.default_int_handler), (signal.SIGTERM, signal.SIG_DFL)):
            if signal.getsignal(signum) is default:
                self._previous[signum] = signal.signal(signum, self._handler)

    def _handler(self, signum, frame) -> None:
        if self.requested and not run_status().supervised:
            raise KeyboardInterrupt
        self.requested = self.requested or signum

    def on_step_done(self, tick: int, t: float) -> SimulationError | None:
        return RunInterrupted(t, self.requested) if self.requested else None

    def on_finish(self, end: RunEnd) -> None:
        for signum, previous in self._previous.items():
            signal.signal(signum, previous)
        self._previous = {}


class TimeBudget(Observer):
    """``--timeout S``: a run that exceeds S seconds of wall time stops with a clear message.

    At a chunk boundary past the deadline (boundaries are at most CHUNK_MAX_S apart) the run ends
    like a failure (RunTimeout: every row so far is kept, every instance released). A run stuck
    inside one FMU call (a doStep that never returns) reaches no boundary, and no thread can
    interrupt a native call: a watchdog thread waits ``grace`` seconds more, then calls ``abort``
    (which flushes the recorder and ends the process with exit code 1), naming the call from the
    run's status record (orchestration/runstatus.py) and the time of the tick it is in, which is
    the last row's when it hangs in a doStep. The watchdog needs the GIL to run, which a stuck FMU
    called through ``ctypes.CDLL`` or the C loop releases (any non-PythonFMU FMU); a PythonFMU FMU
    stuck in Python code lets it run too (the interpreter switches threads every few ms). A
    supervisor (orchestration/supervise.py) kills a process that did not end shortly after.
    ``start``: the ``time.monotonic()`` the budget counts from (the command line's start; default:
    the start of the run).
    """

    def __init__(self, seconds: float, abort: Callable[[RunTimeout], None], grace: float = 0.25,
                 start: float | None = None):
        self.seconds, self.abort, self.grace, self.start = float(seconds), abort, float(grace), start
        self._done = threading.Event()
        self.last_t: float | None = None
        self.deadline = math.inf        # time.monotonic() past which the run stops: set at its start

    def on_start(self, info: RunInfo) -> None:
        self.last_t = info.t0
        self.deadline = (self.start if self.start is not None else _time.monotonic()) + self.seconds
        run_status().set_deadline(self.deadline + self.grace)
        threading.Thread(target=self._watch, name="marine-fmu timeout", daemon=True).start()

    def on_step_done(self, tick: int, t: float) -> SimulationError | None:
        self.last_t = t
        return RunTimeout(t, self.seconds) if _time.monotonic() > self.deadline else None

    def _watch(self) -> None:
        if self._done.wait(max(0.0, self.deadline + self.grace - _time.monotonic())):
            return
        now = run_status().read()
        self.abort(RunTimeout(now.time, self.seconds, stuck=True, doing=now.doing()))

    def on_finish(self, end: RunEnd) -> None:
        self._done.set()
        run_status().set_deadline(0.0)
