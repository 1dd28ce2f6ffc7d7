"""Streams recorded rows to CSV while the run goes (so a failed run leaves every row up to its last
step on disk) and keeps them in memory for the :class:`RunResult`.

While the run goes the rows go to ``<stem>.csv.partial``; a run that reaches its stop (or is ended
by an FMU's request) renames it to ``<stem>.csv`` (:meth:`Recorder.complete`), so a file of that
name is always a whole run. After a failure the partial file keeps its name and the NPZ is
written as ``<stem>.npz.partial`` beside it.

CSV header: ``time [s]`` then ``component.variable [unit]`` (unit omitted when unspecified);
values with 17 significant digits, so they read back bit-identical. At the end (also after a
failure) the same table is written in the other formats asked for (master/resultfiles.py: NumPy
``.npz`` by default, binary, about 5x smaller and 50x faster to read than the CSV; MATLAB ``.mat``,
HDF5 ``.h5``), their column names without the units, and ``run.json`` describes the run.
"""
from __future__ import annotations

import json
import os
import threading
from pathlib import Path

import numpy as np

from orchestration.files import OutputError, opened, partial_name
from orchestration.master.resultfiles import quote as _quote, read_csv  # noqa: F401 - read_csv: its old home, imported from here
from orchestration.master.observers import Observer, RunEnd

FIRST_ROWS = 1024   # rows allocated at first; the table doubles when full (never sized for the whole run)


class Recorder(Observer):
    """The observer that records every ``interval``-th tick (and the last) to memory and the CSV.

    The in-memory table starts at FIRST_ROWS rows and doubles when full, so a run's length never
    decides an allocation up front (``stop = 1e12`` costs nothing until rows are recorded). The
    CSV gets the rows in chunks of ``chunk`` rows and at every chunk boundary of the loop; a failure
    flushes the rest at once. ``flush`` may be called from the timeout watchdog while the loop
    thread is stuck in an FMU call, hence the lock.

    ``csv_path`` is the final name; the rows are written to ``partial_name(csv_path)`` until
    :meth:`complete` renames it (``self.csv_path`` is where the rows are now). A write that fails
    (disk full) raises :class:`~orchestration.files.OutputError` once; the file keeps what was
    written.
    """

    def __init__(self, columns: list[str], csv_path: Path | None = None, interval: int = 1, chunk: int = 2000):
        self.columns = ["time [s]"] + list(columns)
        self.width = len(self.columns)
        self.interval = int(interval)
        self._rows = np.empty((FIRST_ROWS, self.width))
        self.n = 0
        self._flushed = 0
        self.final_csv = csv_path
        self.csv_path = partial_name(csv_path) if csv_path is not None else None
        self._chunk = chunk
        self._fh = None
        self._broken = False
        self._lock = threading.Lock()
        if self.csv_path is not None:
            csv_path.parent.mkdir(parents=True, exist_ok=True)
            try:
                self._fh = open(self.csv_path, "w", encoding="utf-8", newline="\n")
                self._fh.write(",".join(_quote(c) for c in self.columns) + "\n")
                self._fh.flush()
            except OSError as exc:
                self._fail(exc)

    def on_record(self, tick: int, t: float, values: np.ndarray) -> None:
        if self.n == self._rows.shape[0]:
            self._rows = np.concatenate([self._rows, np.empty_like(self._rows)])
        row = self._rows[self.n]
        row[0] = t
        row[1:] = values
        self.n += 1
        if self._fh is not None and self.n - self._flushed >= self._chunk:
            self.flush()

    def on_records(self, ticks: np.ndarray, rows: np.ndarray) -> None:
        """A block of rows (time first), as the C loop hands them over at a chunk's end."""
        m = rows.shape[0]
        while self.n + m > self._rows.shape[0]:
            self._rows = np.concatenate([self._rows, np.empty_like(self._rows)])
        self._rows[self.n:self.n + m] = rows
        self.n += m
        if self._fh is not None and self.n - self._flushed >= self._chunk:
            self.flush()

    def append(self, t: float, values: np.ndarray) -> None:
        """One row outside a run (the loop calls ``on_record``)."""
        self.on_record(-1, t, values)

    def flush(self) -> None:
        with self._lock:
            n = self.n   # rows below n are complete: on_record counts a row after writing it
            if self._fh is None or n == self._flushed or self._broken:
                return
            try:
                np.savetxt(self._fh, self._rows[self._flushed:n], delimiter=",", fmt="%.17g")
                self._fh.flush()
            except OSError as exc:
                self._fail(exc)
            self._flushed = n

    def _fail(self, exc: OSError) -> None:
        """A write of the CSV failed (disk full, file too large): stop writing, say where the rows are."""
        self._broken = True
        fh, self._fh = self._fh, None
        if fh is not None:
            try:
                fh.close()
            except OSError:
                pass
        raise OutputError(self.csv_path, exc, partial=self.csv_path) from exc

    def on_step_done(self, tick: int, t: float) -> None:
        """At every chunk boundary (a few times a second at most, CHUNK_S apart): every row so far
        goes to the file, so a process that dies inside an FMU leaves them all up to the last
        chunk on disk (issue 24)."""
        if self._fh is not None and self.n > self._flushed:
            self.flush()

    def on_loop_end(self) -> None:
        self.flush()

    def on_failure(self, error) -> None:
        self.flush()

    def on_finish(self, end: RunEnd) -> None:
        self.close()

    def close(self) -> None:
        self.flush()
        with self._lock:
            if self._fh is not None:
                fh, self._fh = self._fh, None
                try:
                    fh.flush()
                    os.fsync(fh.fileno())
                    fh.close()
                except OSError as exc:
                    self._broken = True
                    raise OutputError(self.csv_path, exc, partial=self.csv_path) from exc

    def complete(self, keep: bool = True) -> None:
        """The run reached its end: the partial CSV becomes ``<stem>.csv`` (closed first); without
        ``keep`` (``--format`` without csv: the rows were streamed only for a crash's sake) it is
        removed instead, and ``csv_path`` is None."""
        self.close()
        if not keep and self.csv_path is not None and not self._broken:
            self.csv_path.unlink()
            self.csv_path = None
            return
        if self.final_csv is None or self._broken or self.csv_path == self.final_csv:
            return
        try:
            os.replace(self.csv_path, self.final_csv)
        except OSError as exc:
            raise OutputError(self.final_csv, exc, partial=self.csv_path) from exc
        self.csv_path = self.final_csv

    @property
    def table(self) -> np.ndarray:
        return self._rows[: self.n]

    @property
    def last_time(self) -> float | None:
        return float(self._rows[self.n - 1, 0]) if self.n else None


def write_json(path: Path, info: dict) -> None:
    with opened(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(json.dumps(info, indent=2, default=str) + "\n")
