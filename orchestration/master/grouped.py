"""``--isolate``: the whole run - every FMU and the tick loop - in ONE helper process (issue 24).

A per-component helper process (``isolation = "process"``, :mod:`orchestration.master.isolated`)
costs a process round trip per tick: microseconds at best, where a native FMU's step costs tens of
nanoseconds. ``--isolate`` keeps what isolation is for - the master process (a notebook, a sweep,
the command line) survives whatever an FMU does, and the failure names the component, the FMI
call and the time, with every row kept - at the cost of a round trip per *chunk* of ticks:

* the master starts one helper process (:mod:`orchestration.master.grouped_helper`), hands it the
  checked structure, and the helper runs the ordinary in-process :class:`Execution` (the C tick
  loop where it applies): values and rows are an in-process run's, bit for bit;
* the helper writes every recorded row into shared memory (a stream the master reads) and, at
  the first chunk boundary ``EXCHANGE_S`` after its last report (chunks are a few ms to
  ``CHUNK_MAX_S`` of wall time long), tells the master which tick it reached and waits for its
  answer: the master hands the rows to its recorders, runs its observers (Ctrl-C, ``--timeout``,
  the progress bar) at that tick and answers "go on" or "stop";
* the helper keeps the run's status record (:mod:`orchestration.runstatus`: which component,
  which FMI function, which tick) in memory shared with the master, and the C loop writes the rows
  of the chunk under way into a second shared block. When the helper dies (a segfault, ``exit()``
  or ``abort()`` in an FMU) the master reads both: the error names the component, the FMI call
  and the time, the rows up to the last completed step are kept, and the master goes on;
* when the helper does not answer (a hang), ``--timeout`` and a second Ctrl-C kill it and say so.

Observers that time or wrap each FMU call (the profiler, ``--profile``) need the calls in the
master: with them ``--isolate`` falls back to a helper process per component.
"""
from __future__ import annotations

import math
import mmap
import os
import signal
import socket
import subprocess
import sys
import time as _time
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import numpy as np

from orchestration.errors import ModelTerminated, RunInterrupted, RunTimeout, SimulationError, StuckCall
from orchestration.master.isolated import describe_exit, kill_helper
from orchestration.master.observers import RunEnd, RunInfo, TimeBudget, overrides
from orchestration.runstatus import MASTER, SIZE, RunStatus, status as run_status

#: Bytes of the rows block the helper's C loop writes a chunk's rows into (sparse: only the pages
#: a chunk's rows touch are ever allocated), as a supervised run's (orchestration/supervise.py).
ROWS_SIZE = 64 << 20
#: Bytes of the stream of recorded rows (the helper hands them over when it is full).
STREAM_SIZE = 4 << 20
STREAM_HEAD = 64
POLL_S = 0.01
#: Seconds of wall time between two chunk boundaries at which the helper reports to the master
#: (and waits for its answer): the observers (Ctrl-C, --timeout, the progress bar) answer within
#: it, and its exchanges cost nothing per tick.
EXCHANGE_S = 0.05
#: Seconds past the ``--timeout`` deadline before a helper that reached no chunk boundary is
#: killed (a running one reaches one within CHUNK_MAX_S); the time budget's own watchdog, which
#: ends the process, is moved past it.
KILL_MARGIN_S = 0.15
WATCHDOG_GRACE_S = 1.0
WHAT = "--isolate: every FMU of the run in one helper process"


def wanted(run: Any) -> bool:
    """Whether ``run`` goes to a helper process of its own (``--isolate``): not with an observer
    that wraps or times the FMU calls (those need them in the master)."""
    if getattr(run.st, "isolate", "none") != "group":
        return False
    return not needs_calls_here(run.observers)


def needs_calls_here(observers) -> bool:
    """Whether an observer wraps or times every FMU call (the profiler): it needs them in the master."""
    return any(overrides(o, "instrument") or overrides(o, "on_plan_times") for o in observers)


def error_record(exc: BaseException | None) -> tuple | None:
    """A run's error as the helper sends it (an exception of ours does not pickle)."""
    if exc is None:
        return None
    kind = "terminated" if isinstance(exc, ModelTerminated) else "error"
    return (kind, getattr(exc, "component", MASTER), float(getattr(exc, "time", math.nan)),
            getattr(exc, "message", str(exc)), getattr(exc, "variable", None))


def rebuilt(rec: tuple | None) -> SimulationError | None:
    if rec is None:
        return None
    kind, component, t, message, variable = rec
    return (ModelTerminated if kind == "terminated" else SimulationError)(component, t, message, variable)


class _Died(Exception):
    """The helper ended (or was killed) without its answer: ``error`` is the run's."""

    def __init__(self, error: SimulationError):
        super().__init__(str(error))
        self.error = error


class GroupedRun:
    """The master's side of a run in one helper process (see the module docstring)."""

    # Set when the helper starts (_start): the helper's status record over shared memory, the
    # stream of rows, its count and its entries.
    record: RunStatus
    stream: mmap.mmap
    count: np.ndarray
    entries: np.ndarray

    def __init__(self, run: Any):   # an Execution (master/execution.py, which imports this module)
        self.run = run
        self.proc: subprocess.Popen | None = None
        self.conn: Connection | None = None
        self.fds: list[int] = []
        self.stop: SimulationError | None = None     # what an observer asked the run to end with
        self.budget: TimeBudget | None = next((o for o in run.observers if isinstance(o, TimeBudget)), None)
        self.recs = [o for o in run.observers if o.interval > 0 and overrides(o, "on_record")]
        self.hooks = [o.on_step_done for o in run.observers if overrides(o, "on_step_done")]
        self.last_k = [-1] * len(self.recs)
        self.width = 2 + len(run.layout.columns)       # [observer, tick, t, values...]
        self.round_trips = 0                          # exchanges answered (chunks, full streams, the loop's end)
        self.loop0: float | None = None
        self.coupling: dict | None = None             # the helper's algebraic loops and step retries
        self.t_end: float | None = None

    # -- the run ----------------------------------------------------------------------------------
    def execute(self) -> RunEnd:
        run = self.run
        wall0 = _time.perf_counter()
        error: SimulationError | None = None
        terminated: SimulationError | None = None
        ticks_done = 0
        info = RunInfo(run.st, run.n_ticks, run.t0, run.h, run.t_stop, run.layout.columns)
        run_status().begin_run()
        run_status().at(MASTER, "", run.t0)
        if self.budget is not None:   # this process never hangs in an FMU: the helper is killed first
            self.budget.grace = max(self.budget.grace, WATCHDOG_GRACE_S)
        ended = False
        try:
            for o in run.observers:
                o.on_start(info)
            self._start()
            end = self._serve()
            ended = True
            ticks_done, error, terminated = end
        except _Died as exc:
            error = exc.error
        except KeyboardInterrupt:   # a second Ctrl-C, or one where no InterruptGuard was installed
            self._kill()
            self.deliver()
            error = RunInterrupted(self._status().time)
        finally:
            if self.t_end is None:
                self.t_end = _time.perf_counter()
                for o in run.observers:
                    if overrides(o, "on_loop_end"):
                        o.on_loop_end()
            if not ended:
                ticks_done = run.at[0]
            self._close()
        if self.stop is not None and error is not None and terminated is None:
            error = self.stop       # the helper ended where this process's observer asked
        run.at[0] = ticks_done
        loop0 = self.loop0 if self.loop0 is not None else self.t_end
        end_ = RunEnd(ticks_done, error, self.t_end - wall0, loop0 - wall0, self.t_end - loop0,
                      terminated if error is None else None)
        run._finish(end_)
        return end_

    def _start(self) -> None:
        run = self.run
        status_fd = os.memfd_create("marine-fmu-run-status", 0)
        rows_fd = os.memfd_create("marine-fmu-chunk-rows", 0)
        stream_fd = os.memfd_create("marine-fmu-rows", 0)
        self.fds = [status_fd, rows_fd, stream_fd]
        for fd, size in zip(self.fds, (SIZE, ROWS_SIZE, STREAM_SIZE)):
            os.ftruncate(fd, size)
        self.record = RunStatus(mmap.mmap(status_fd, SIZE), rows=mmap.mmap(rows_fd, ROWS_SIZE))
        self.stream = mmap.mmap(stream_fd, STREAM_SIZE)
        self.count = np.frombuffer(self.stream, dtype=np.int64, count=1)
        cap = (STREAM_SIZE - STREAM_HEAD) // (8 * self.width)
        self.entries = np.frombuffer(self.stream, dtype=np.float64, count=cap * self.width,
                                     offset=STREAM_HEAD).reshape(cap, self.width)
        ours, theirs = socket.socketpair()
        root = str(Path(__file__).resolve().parents[2])
        env = dict(os.environ)
        env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        cmd = [sys.executable, "-m", "orchestration.master.grouped_helper", str(theirs.fileno()),
               *map(str, self.fds), str(os.getpid())]
        self.proc = subprocess.Popen(cmd, pass_fds=(theirs.fileno(), *self.fds), env=env, stdin=subprocess.DEVNULL)
        theirs.close()
        self.conn = Connection(ours.detach())
        self.conn.send({"structure": run.st, "ticks": run.n_ticks, "stop": run.t_stop, "log": run.log_level,
                        "intervals": [o.interval for o in self.recs], "width": self.width})

    def _serve(self) -> tuple[int, SimulationError | None, SimulationError | None]:
        """Answer the helper until the run's end: (ticks done, error, FMU's request to end)."""
        run, conn = self.run, self.conn
        while True:
            msg = self._next()
            kind = msg[0]
            self._consume()
            self.round_trips += kind != "end"
            if kind == "chunk":
                k, t = msg[1], msg[2]
                run.at[0] = k
                stop = None
                for hook in self.hooks:
                    stop = hook(k, t)
                    if stop is not None:
                        break
                self.stop = self.stop or stop
                conn.send("stop" if stop is not None else "go")
            elif kind == "rows":
                conn.send("go")
            elif kind == "loop_end":    # the rows are complete: written before any FMU is released
                run.at[0], run.loop, run.loop_note, run.loop_callbacks, self.loop0 = msg[1:]
                self.t_end = _time.perf_counter()
                for o in run.observers:
                    if overrides(o, "on_loop_end"):
                        o.on_loop_end()
                conn.send("go")
            elif kind == "end":
                ticks, err, term, logs, strings, self.coupling = msg[1:]
                run.log_summary = logs
                run.string_log.update(strings)
                return ticks, rebuilt(err), rebuilt(term)
            else:
                raise RuntimeError(f"unknown message {kind!r} of the run's helper process")

    def _next(self) -> Any:
        """The helper's next message; raises _Died when it ended, hangs past the budget."""
        while True:
            try:
                if self.conn.poll(POLL_S):
                    return self.conn.recv()
            except (EOFError, OSError):
                raise _Died(self._dead()) from None
            self._mirror()
            deadline = self.budget.deadline if self.budget is not None else math.inf
            if _time.monotonic() > deadline + KILL_MARGIN_S:
                raise _Died(self._stuck())

    # -- failures ---------------------------------------------------------------------------------
    def _status(self):
        """The helper's status record as it is now (this process's before the helper started)."""
        record = getattr(self, "record", None)
        return (record if record is not None else run_status()).read()

    def _mirror(self) -> None:
        """This process's status record says what the helper is doing (read by a supervisor, a
        second Ctrl-C's rescue and the time budget's watchdog, if this process must end itself)."""
        now = self._status()
        if now.component != MASTER and now.call:
            run_status().at(now.component, now.call, now.time)

    def _dead(self) -> SimulationError:
        code = self.proc.wait() if self.proc is not None else None
        self.deliver()
        now = self._status()
        pid = self.proc.pid if self.proc is not None else "?"
        if now.component == MASTER or not now.call:
            return SimulationError(MASTER, now.time, f"the run's helper process {describe_exit(code)} in the "
                                                     f"master's code ({WHAT}; pid {pid})")
        return SimulationError(now.component, now.time, f"its helper process {describe_exit(code)} in {now.call} "
                                                        f"({WHAT}; pid {pid})")

    def _stuck(self) -> SimulationError:
        self._kill()
        self.deliver()
        now = self._status()
        budget = self.budget.seconds if self.budget is not None else 0.0
        if now.component == MASTER or not now.call:
            return RunTimeout(now.time, budget, stuck=True, doing="the master")
        return StuckCall(now.component, now.call, now.time, budget)

    def _kill(self) -> None:
        kill_helper(self.proc)

    # -- rows -------------------------------------------------------------------------------------
    def _consume(self) -> None:
        """Hand the rows streamed since the last answer to the recorders (each row once)."""
        n = int(self.count[0])
        if n <= 0:
            return
        e = self.entries[:n]
        for i, o in enumerate(self.recs):
            mine = e[(e[:, 0] == i) & (e[:, 1] > self.last_k[i])]
            if len(mine):
                self.last_k[i] = int(mine[-1, 1])
                o.on_records(mine[:, 1].astype(np.int64), mine[:, 2:])

    def deliver(self) -> None:
        """Every row the helper recorded, also of the chunk its C loop was in when it stopped
        answering (the time budget's watchdog and a second Ctrl-C call this too)."""
        if getattr(self, "entries", None) is None:
            return
        self._consume()
        ticks, rows, t0, h, _interval = self.record.chunk_rows()
        for i, o in enumerate(self.recs):
            keep = [(k, r) for k, r in zip(ticks, rows) if k > self.last_k[i] and k % o.interval == 0
                    and abs(r[0] - (t0 + k * h)) <= 1e-9 * max(1.0, abs(r[0]))]
            if keep and keep[0][0] == self.last_k[i] + o.interval:    # no gap: rows that follow
                self.last_k[i] = keep[-1][0]
                o.on_records(np.array([k for k, _r in keep], dtype=np.int64), np.array([r for _k, r in keep]))

    def _close(self) -> None:
        if self.proc is not None:
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self._kill()
        if self.conn is not None:
            self.conn.close()
        for fd in self.fds:
            try:
                os.close(fd)
            except OSError:
                pass


def ignore_sigint() -> None:
    """The helper's Ctrl-C is the master's: the master stops the run at a chunk boundary."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
