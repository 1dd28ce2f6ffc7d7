"""The helper process of a run under ``--isolate`` (see :mod:`orchestration.master.grouped`).

``python -m orchestration.master.grouped_helper SOCKET_FD STATUS_FD ROWS_FD STREAM_FD PARENT_PID``:
started by the master, one per run. It installs the run's status record over the shared STATUS_FD
(the C loop's chunk rows over ROWS_FD), receives the checked structure and runs it as an ordinary
in-process :class:`~orchestration.master.execution.Execution` whose only observers are the two
below: every recorded row goes into the shared stream STREAM_FD, and at every chunk boundary the
master is told the tick reached and answers whether the run goes on. It never outlives the master.
"""
from __future__ import annotations

import mmap
import sys
import time as _time
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

from orchestration.errors import SimulationError
from orchestration.master.grouped import EXCHANGE_S, STREAM_HEAD, error_record
from orchestration.master.observers import Observer, RunInfo
from orchestration.runstatus import SIZE, RunStatus, install


class _Stream:
    """The shared stream of recorded rows: entries [observer, tick, t, values...]; the count is
    written after the entry, so the master never reads a half-written one."""

    def __init__(self, buf: mmap.mmap, width: int, conn: Connection):
        self.conn, self.width = conn, width
        self.count = np.frombuffer(buf, dtype=np.int64, count=1)
        cap = (len(buf) - STREAM_HEAD) // (8 * width)
        self.entries = np.frombuffer(buf, dtype=np.float64, count=cap * width, offset=STREAM_HEAD).reshape(cap, width)
        self.n = 0
        self.count[0] = 0

    def put(self, i: int, ticks, rows) -> None:
        done, total = 0, len(ticks)
        while done < total:
            if self.n == len(self.entries):
                self.exchange(("rows",))
            m = min(total - done, len(self.entries) - self.n)
            e = self.entries[self.n:self.n + m]
            e[:, 0] = i
            e[:, 1] = ticks[done:done + m]
            e[:, 2:] = rows[done:done + m]
            self.n += m
            self.count[0] = self.n
            done += m

    def exchange(self, msg: tuple) -> str:
        """A message to the master, which takes every row streamed, and its answer."""
        self.conn.send(msg)
        reply = self.conn.recv()
        self.n = 0
        self.count[0] = 0
        return reply


class _Rows(Observer):
    """One recording observer of the master's, as this process's Execution sees it."""

    def __init__(self, i: int, interval: int, stream: _Stream):
        self.i, self.interval, self.stream = i, int(interval), stream

    def on_record(self, tick: int, t: float, values) -> None:
        row = np.empty((1, self.stream.width - 2))
        row[0, 0] = t
        row[0, 1:] = values
        self.stream.put(self.i, [tick], row)

    def on_records(self, ticks, rows) -> None:
        self.stream.put(self.i, ticks, rows)


class _Chunks(Observer):
    """The master's observers at chunk boundaries: one exchange per chunk boundary at least
    EXCHANGE_S after the last (a chunk of a fast loop lasts microseconds at first, and under
    load each exchange waits for a core)."""

    def __init__(self, stream: _Stream):
        self.stream = stream
        self.run: Any = None
        self.last = 0.0

    def on_start(self, info: RunInfo) -> None:
        self.last = _time.perf_counter()

    def on_step_done(self, tick: int, t: float) -> SimulationError | None:
        now = _time.perf_counter()
        if now - self.last < EXCHANGE_S:
            return None
        self.last = now
        if self.stream.exchange(("chunk", tick, t)) == "stop":
            return SimulationError("(master)", t, "ended by the master")   # the master reports its own reason
        return None

    def on_loop_end(self) -> None:
        r = self.run
        self.stream.exchange(("loop_end", r.at[0], r.loop, r.loop_note, r.loop_callbacks, r.loop_started))


def main(argv: list[str]) -> int:
    from orchestration.master.execution import Execution
    from orchestration.master.grouped import ignore_sigint
    from orchestration.master.isolated_helper import _die_with_parent

    sock_fd, status_fd, rows_fd, stream_fd, parent = (int(x) for x in argv[:5])
    ignore_sigint()
    _die_with_parent(parent)
    conn = Connection(sock_fd)
    from orchestration.master.grouped import ROWS_SIZE, STREAM_SIZE
    record = RunStatus(mmap.mmap(status_fd, SIZE), rows=mmap.mmap(rows_fd, ROWS_SIZE))
    install(record)
    try:
        req = conn.recv()
    except EOFError:
        return 0
    st = req["structure"]
    st.isolate = "none"                  # in here every FMU runs in-process
    for cs in st.components:
        cs.isolation = "none"
    # the C loop's chunk rows as the master finds them after a crash: their ticks' times
    record.recording(1, st.scenario.start, st.scenario.step)
    stream = _Stream(mmap.mmap(stream_fd, STREAM_SIZE), req["width"], conn)
    chunks = _Chunks(stream)
    observers: list[Observer] = [_Rows(i, iv, stream) for i, iv in enumerate(req["intervals"])] + [chunks]
    run = Execution(st, req["ticks"], req["stop"], observers, log_level=req["log"])
    chunks.run = run
    end = run.run()
    from orchestration.master import couplingrun

    conn.send(("end", end.ticks, error_record(end.error), error_record(end.terminated), run.log_summary,
               run.string_log, couplingrun.summary(run)))
    return 0


if __name__ == "__main__":
    code = main(sys.argv[1:])
    sys.stdout.flush()
    sys.stderr.flush()
    import os

    os._exit(code)    # as every command of the project ends once FMU libraries are loaded
