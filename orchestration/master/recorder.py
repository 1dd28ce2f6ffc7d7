"""Streams recorded rows to CSV while the run goes (so a failed run leaves every row up to its last
step on disk) and keeps them in memory for the :class:`RunResult`.

CSV header: ``time [s]`` then ``component.variable [unit]`` (unit omitted when unspecified);
values with 17 significant digits, so they read back bit-identical. At the end (also after a
failure) the same table is written as NumPy ``.npz`` (binary, about 5x smaller and 50x faster to
read than the CSV) and ``run.json`` describes the run.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np


class Recorder:
    def __init__(self, columns: list[str], n_rows_hint: int, csv_path: Path | None = None, chunk: int = 2000):
        self.columns = ["time [s]"] + list(columns)
        self.width = len(self.columns)
        self._rows = np.empty((max(1, n_rows_hint), self.width))
        self.n = 0
        self._flushed = 0
        self.csv_path = csv_path
        self._chunk = chunk
        self._fh = None
        if csv_path is not None:
            csv_path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = open(csv_path, "w", encoding="utf-8", newline="\n")
            self._fh.write(",".join(_quote(c) for c in self.columns) + "\n")
            self._fh.flush()

    def append(self, t: float, values: np.ndarray) -> None:
        if self.n == self._rows.shape[0]:
            self._rows = np.concatenate([self._rows, np.empty_like(self._rows)])
        row = self._rows[self.n]
        row[0] = t
        row[1:] = values
        self.n += 1
        if self._fh is not None and self.n - self._flushed >= self._chunk:
            self.flush()

    def flush(self) -> None:
        if self._fh is None or self.n == self._flushed:
            return
        np.savetxt(self._fh, self._rows[self._flushed:self.n], delimiter=",", fmt="%.17g")
        self._fh.flush()
        self._flushed = self.n

    def close(self) -> None:
        self.flush()
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    @property
    def table(self) -> np.ndarray:
        return self._rows[: self.n]

    def write_npz(self, path: Path) -> None:
        np.savez_compressed(path, columns=np.array(self.columns), data=self.table)


def _quote(s: str) -> str:
    return f'"{s}"' if ("," in s or '"' in s) else s


def write_json(path: Path, info: dict) -> None:
    path.write_text(json.dumps(info, indent=2, default=str) + "\n", encoding="utf-8")


def read_csv(path: str | Path) -> tuple[list[str], np.ndarray]:
    """Read a result CSV back: (column names, 2-D array)."""
    path = Path(path)
    with open(path, encoding="utf-8") as fh:
        header = fh.readline().rstrip("\n")
    cols = [c.strip('"') for c in _split_header(header)]
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return cols, data


def _split_header(line: str) -> list[str]:
    out, cur, q = [], "", False
    for ch in line:
        if ch == '"':
            q = not q
        elif ch == "," and not q:
            out.append(cur)
            cur = ""
            continue
        cur += ch
    out.append(cur)
    return out
