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

import signal
import sys
import threading
import time as _time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable

from orchestration.errors import RunInterrupted, RunTimeout, SimulationError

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

    a: list[tuple[int, str, Callable[[float], None]]] = field(default_factory=list)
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
    """Ctrl-C ends the run at the next chunk boundary, as "interrupted by the user at t = ...".

    Python raises KeyboardInterrupt wherever the main thread is when SIGINT arrives, and in FMU
    mode that is mostly inside a PythonFMU FMU's embedded Python: the FMU then reports it as its
    own failure. While the run goes, SIGINT only sets a flag that the loop reads between chunks,
    so the interrupt never lands inside an FMU. A second Ctrl-C raises KeyboardInterrupt at once
    (for a run that no longer reaches a chunk boundary). Only installed in the main thread, and
    only over Python's default handler (a process that ignores SIGINT keeps ignoring it).
    """

    def __init__(self) -> None:
        self.requested = False
        self._previous: Any = None     # the SIGINT handler replaced (signal.signal's return value)

    def on_start(self, info: RunInfo) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
            return
        self._previous = signal.signal(signal.SIGINT, self._handler)

    def _handler(self, signum, frame) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def on_step_done(self, tick: int, t: float) -> SimulationError | None:
        return RunInterrupted(t) if self.requested else None

    def on_finish(self, end: RunEnd) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None


class TimeBudget(Observer):
    """``--timeout S``: a run that exceeds S seconds of wall time stops with a clear message.

    At a chunk boundary past the deadline the run ends like a failure (RunTimeout: every row so far
    is kept, every instance released). A run stuck inside one FMU call (a doStep that never
    returns) reaches no boundary, and no thread can interrupt a native call: a watchdog thread
    waits ``grace`` seconds more, then calls ``abort`` (which flushes the recorder and ends the
    process with exit code 1). The watchdog needs the GIL to run, which a stuck FMU called through
    ``ctypes.CDLL`` releases (any non-PythonFMU FMU); a PythonFMU FMU stuck in Python code lets it
    run too (the interpreter switches threads every few ms).
    """

    def __init__(self, seconds: float, abort: Callable[[RunTimeout], None], grace: float = 2.0):
        self.seconds, self.abort, self.grace = float(seconds), abort, float(grace)
        self._done = threading.Event()
        self.last_t: float | None = None

    def on_start(self, info: RunInfo) -> None:
        self.last_t = info.t0
        self.deadline = _time.perf_counter() + self.seconds
        threading.Thread(target=self._watch, name="marine-fmu timeout", daemon=True).start()

    def on_step_done(self, tick: int, t: float) -> SimulationError | None:
        self.last_t = t
        return RunTimeout(t, self.seconds) if _time.perf_counter() > self.deadline else None

    def _watch(self) -> None:
        if self._done.wait(self.seconds + self.grace):
            return
        self.abort(RunTimeout(self.last_t, self.seconds, stuck=True))

    def on_finish(self, end: RunEnd) -> None:
        self._done.set()
