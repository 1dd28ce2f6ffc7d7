"""The status record of a run: what the process is doing, kept current cheaply, readable by another
process after this one died (issue 24).

A run writes two numbers before every FMI call it makes (C loop, Python loop, set-up and release
alike): *where* (an index into a table of ``(component, FMI function)`` pairs, registered once per
run) and the simulation time ``t`` of the tick being run. In a supervised run
(:mod:`orchestration.supervise`) the record lives in memory shared with the parent process, which
reads it when the child ended without its verdict (a crash, an ``exit()`` or ``abort()`` inside an
FMU) or does not answer (a hang), and names the culprit. Elsewhere it is private memory: the same
two stores, read by nobody but the time budget's watchdog.

Layout of the shared block (``SIZE`` bytes), native byte order:

=========  ==================================================================================
cell 0     where: index into the names table (-1: the master itself)
cell 1     t: the simulation time of the tick being run (the start time during set-up)
cell 2     verdict: the process's exit code + 1, written just before a clean exit (0: none yet)
cell 3     deadline of ``--timeout`` on ``time.monotonic()`` (0: none), for the parent's backstop
cell 4     length of the names table's JSON text at byte NAMES_AT
cell 5     the process's id
cell 6-12  the C loop's rows of the chunk under way (``rows``, a second shared block): its first
           tick, every how many ticks a row is taken, the recorder's interval, the row width, whether
           the C loop writes its rows there, t0 and h of the run
bytes 128  int64 [rows written in this chunk, tick being run]: the C loop's progress counters
=========  ==================================================================================

The names table (JSON at byte NAMES_AT): ``{"where": [[component, call], ...], "csv": path}``.

With ``rows`` (a writable buffer shared with the supervisor too), the C loop writes each chunk's
rows there instead of private memory, so that a supervisor can append the rows of the chunk in
which the process died to the CSV (:func:`chunk_rows`): every row up to the last completed step.
"""
from __future__ import annotations

import json
import os
import struct
import threading
from typing import Callable

SIZE = 1 << 18            # 256 KiB: cells, then the names table
NAMES_AT = 256
WHERE, TIME, VERDICT, DEADLINE, NAMES_LEN, PID, K0, EVERY, INTERVAL, WIDTH, SHARED, T0, H = range(13)
PROGRESS_AT = 128
MASTER = "(master)"


class RunStatus:
    """The status record over a writable buffer of ``SIZE`` bytes (an ``mmap`` shared with a
    supervisor), or private memory when ``buf`` is None."""

    def __init__(self, buf=None, rows=None):
        self.buf = buf if buf is not None else bytearray(SIZE)
        self.rows = rows
        self.cells = memoryview(self.buf)[:NAMES_AT].cast("d")
        self._index: dict[tuple[str, str], int] = {}
        self._names: list[list[str]] = []
        self._extra: dict[str, str] = {}
        self._lock = threading.Lock()
        self.supervised = False    # a parent process reads the record and decides on a second signal
        self.cells[WHERE] = -1.0
        self.cells[PID] = float(os.getpid())

    # -- the writer (the run) ---------------------------------------------------------------------
    def begin_run(self) -> None:
        """A new run in this process: forget the previous run's names (a sweep's runner makes
        hundreds of runs)."""
        with self._lock:
            self._index.clear()
            self._names.clear()
            self._publish()
        self.cells[WHERE] = -1.0

    def index(self, component: str, call: str) -> int:
        """The index of ``(component, call)`` in the names table (registered on first use)."""
        key = (component, call)
        i = self._index.get(key)
        if i is None:
            with self._lock:
                i = self._index.setdefault(key, len(self._names))
                if i == len(self._names):
                    self._names.append([component, call])
                    self._publish()
        return i

    def extend(self, pairs: list[tuple[str, str]]) -> int:
        """Append ``(component, call)`` pairs as a block (the C loop's primitives, which it numbers
        from 0) and return the index of the first."""
        with self._lock:
            base = len(self._names)
            self._names.extend([list(p) for p in pairs])
            self._publish()
        return base

    def at(self, component: str, call: str, t: float | None = None) -> None:
        """The run is about to call ``call`` of ``component`` at simulation time ``t`` (None: the
        time stays, as when the instances are released after the last tick)."""
        cells = self.cells
        cells[WHERE] = float(self.index(component, call))
        if t is not None:
            cells[TIME] = float(t)

    def note(self, **items: str) -> None:
        """Facts the supervisor reports with the end (``csv``: where the rows are written)."""
        with self._lock:
            self._extra.update({k: str(v) for k, v in items.items()})
            self._publish()

    def set_deadline(self, monotonic: float) -> None:
        self.cells[DEADLINE] = float(monotonic)

    def set_verdict(self, code: int) -> None:
        self.cells[VERDICT] = float(code + 1)

    def progress(self):
        """The C loop's progress counters (int64 [rows of this chunk, tick]) inside the record."""
        import numpy as np

        return np.frombuffer(self.buf, dtype=np.int64, count=2, offset=PROGRESS_AT)

    def rows_array(self, n_rows: int, width: int):
        """A float64 (n_rows, width) array over the shared rows block, or None where there is none
        or it is too small (the caller then allocates its own)."""
        import numpy as np

        self.cells[SHARED] = 0.0
        if self.rows is None or n_rows * width * 8 > len(self.rows):
            return None
        self.cells[WIDTH] = float(width)
        return np.frombuffer(self.rows, dtype=np.float64, count=n_rows * width).reshape(n_rows, width)

    def chunk(self, k0: int, every: int, shared: bool) -> None:
        """A chunk of the C loop from tick ``k0`` starts, a row every ``every`` ticks, written to
        the shared rows block if ``shared``."""
        cells = self.cells
        cells[K0], cells[EVERY], cells[SHARED] = float(k0), float(every), float(shared)

    def recording(self, interval: int, t0: float, h: float) -> None:
        """The CSV's recorder takes every ``interval``-th tick of a run starting at t0, step h."""
        cells = self.cells
        cells[INTERVAL], cells[T0], cells[H], cells[SHARED] = float(interval), float(t0), float(h), 0.0

    def address(self) -> int:
        """The address of cell 0 (for the C loop, which writes cells 0 and 1)."""
        import ctypes

        if getattr(self, "_c", None) is None:
            self._c = (ctypes.c_double * 2).from_buffer(self.buf)   # kept: the buffer stays exported
        return ctypes.addressof(self._c)

    def _publish(self) -> None:
        text = json.dumps({"where": self._names, **self._extra}).encode()
        if NAMES_AT + len(text) > SIZE:   # never in practice (thousands of calls): keep the old table
            return
        memoryview(self.buf)[NAMES_AT:NAMES_AT + len(text)] = text
        self.cells[NAMES_LEN] = float(len(text))

    # -- the reader (the supervisor, the watchdog) ------------------------------------------------
    def deadline(self) -> float:
        """The time budget's deadline on ``time.monotonic()`` (0: none)."""
        return self.cells[DEADLINE]

    def chunk_rows(self) -> tuple[list[int], list[tuple[float, ...]], float, float, int]:
        """(ticks, rows, t0, h, interval) of the chunk the C loop was running, as far as it wrote
        them (empty where it wrote none to the shared block)."""
        cells = struct.unpack_from(f"{H + 1}d", self.buf, 0)
        n = struct.unpack_from("q", self.buf, PROGRESS_AT)[0]
        width, every, k0 = int(cells[WIDTH]), int(cells[EVERY]), int(cells[K0])
        if not cells[SHARED] or self.rows is None or n <= 0 or width < 1 or every < 1 \
                or n * width * 8 > len(self.rows):
            return [], [], cells[T0], cells[H], int(cells[INTERVAL]) or 1
        first = -(-k0 // every) * every
        ticks = [first + i * every for i in range(n)]
        rows = [struct.unpack_from(f"{width}d", self.rows, 8 * width * i) for i in range(n)]
        return ticks, rows, cells[T0], cells[H], int(cells[INTERVAL]) or 1

    def read(self) -> "StatusView":
        """A copy of the record as it is now."""
        cells = struct.unpack_from(f"{PID + 1}d", self.buf, 0)
        n = int(cells[NAMES_LEN])
        try:
            table = json.loads(bytes(self.buf[NAMES_AT:NAMES_AT + n]).decode()) if n else {}
        except ValueError:        # a table half-written when the process died
            table = {}
        where = int(cells[WHERE])
        names = table.get("where", [])
        comp, call = (names[where] if 0 <= where < len(names) else (MASTER, ""))
        verdict = int(cells[VERDICT]) - 1 if cells[VERDICT] > 0 else None
        return StatusView(comp, call, cells[TIME], verdict, cells[DEADLINE] or None, table.get("csv"))


class StatusView:
    """What the record said: ``component`` and ``call`` being made at simulation time ``time``;
    ``verdict`` (the exit code the process chose, None if it died before choosing one)."""

    def __init__(self, component: str, call: str, time: float, verdict: int | None, deadline: float | None,
                 csv: str | None):
        self.component, self.call, self.time = component, call, time
        self.verdict, self.deadline, self.csv = verdict, deadline, csv

    def doing(self) -> str:
        """``"plant in fmi2DoStep"``, ``"the master"`` where no FMU call is under way."""
        if self.component == MASTER or not self.call:
            return "the master"
        return f"{self.component} in {self.call}"


_STATUS = RunStatus()
_RESCUE: list[Callable[[int], None]] = []


def status() -> RunStatus:
    """The process's status record (shared with a supervisor once :func:`install` ran)."""
    return _STATUS


def install(record: RunStatus) -> None:
    """Make ``record`` the process's status record (a supervised child, a sweep's runner)."""
    global _STATUS
    record.supervised = True
    _STATUS = record


def on_rescue(fn: Callable[[int], None] | None) -> None:
    """Register what to do when the supervisor asks a stuck run to end (``fn(exit_code)``: keep
    the rows, say why, end the process); None removes it."""
    _RESCUE.clear()
    if fn is not None:
        _RESCUE.append(fn)


def rescue(code: int) -> bool:
    """Run the registered rescue (from the supervisor's request thread); False if there is none."""
    if not _RESCUE:
        return False
    _RESCUE[0](code)
    return True
