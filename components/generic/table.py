"""Table source: the named columns of a CSV or NPZ time table, interpolated at the block's time.

The file holds a time column and value columns. A CSV has one header line of names, each
optionally followed by its unit in brackets, ``time [s],speed [m/s],heading [rad]``, as the
master's own result files write it, then one row of numbers per time. An NPZ holds either the
master's own layout (``columns``: the header's names, ``data``: the rows) or one 1-D array per
column, by name.

The outputs ``y[1]`` .. ``y[8]`` are the columns named in ``columns`` (comma-separated, in that
order; the outputs after the last one are 0; with the defaults, no file and no column, all are 0). Between the times t_0 < t_1 < ... < t_n (strictly
increasing) a column is interpolated:

* ``hold``: the value of the last row at or before t (zero-order hold);
* ``linear``: y_i + (y_{i+1} - y_i) (t - t_i) / (t_{i+1} - t_i);
* ``cubic``: scipy's not-a-knot cubic spline through every row (it reproduces a cubic exactly).

Outside [t_0, t_n] a column is held at its first or last value (``extrapolation = "hold"``) or
the block fails naming the time and the range (``"error"``). A clock within a rounding error of
a row's time (``time_slack``) counts as that time.

===========  ======  ======================================================
port         unit    meaning
===========  ======  ======================================================
y[1]..y[8]   (file)  the named columns at t (the master takes their units from the header)
===========  ======  ======================================================
"""
from __future__ import annotations

import re
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from components.core.block import Block, ParameterError, Port, param, time_slack

N_COLUMNS = 8
INTERPOLATIONS = ("hold", "linear", "cubic")
EXTRAPOLATIONS = ("hold", "error")
_HEADER_ITEM = re.compile(r"^(.*?)\s*(?:\[([^\]]*)\])?$")


@dataclass(frozen=True)
class TableData:
    """A table as read from its file: ``names`` and ``units`` of every column (time first),
    ``values`` of shape (rows, columns)."""

    path: str
    names: list[str]
    units: list[str]
    values: np.ndarray

    def column(self, name: str) -> int:
        if name not in self.names:
            raise ParameterError(f"table {self.path}: no column {name!r}; its columns: {', '.join(self.names)}")
        return self.names.index(name)


def split_header(cell: str) -> tuple[str, str]:
    """``"speed [m/s]"`` -> ("speed", "m/s"); ``"speed"`` -> ("speed", "")."""
    m = _HEADER_ITEM.match(cell.strip().strip('"'))
    return (m.group(1).strip(), (m.group(2) or "").strip()) if m else (cell.strip(), "")


def read_table(path: str | Path) -> TableData:
    """The table in ``path`` (.csv or .npz), or a ParameterError saying what is wrong with it."""
    p = Path(path)
    if not p.is_file():
        raise ParameterError(f"table {p}: no such file" if not p.exists() else f"table {p}: not a regular file")
    try:
        if p.suffix.lower() == ".csv":
            names, units, values = _read_csv(p)
        elif p.suffix.lower() == ".npz":
            names, units, values = _read_npz(p)
        else:
            raise ParameterError(f"table {p}: expected a .csv or .npz file, got {p.suffix or 'no extension'!r}")
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as exc:
        if isinstance(exc, ParameterError):
            raise
        raise ParameterError(f"table {p}: cannot be read: {exc}") from None
    if values.ndim != 2 or values.shape[0] < 1 or values.shape[1] != len(names) or len(names) < 2:
        raise ParameterError(f"table {p}: expected a time column and at least one value column with at least one "
                             f"row, got {len(names)} columns and shape {values.shape}")
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise ParameterError(f"table {p}: column names repeated: {', '.join(dup)}")
    if not np.all(np.isfinite(values)):
        r, c = np.argwhere(~np.isfinite(values))[0]
        raise ParameterError(f"table {p}: row {r + 1}, column {names[c]!r} is {values[r, c]} (expected a finite number)")
    return TableData(str(p), names, units, values)


def _read_csv(p: Path) -> tuple[list[str], list[str], np.ndarray]:
    with p.open(encoding="utf-8") as fh:
        header = fh.readline()
        if not header.strip():
            raise ParameterError(f"table {p}: empty file (expected a header line of column names)")
        cells = [split_header(c) for c in header.rstrip("\r\n").split(",")]
        rows = [line for line in fh if line.strip()]
    bad = next((i for i, line in enumerate(rows) if len(line.split(",")) != len(cells)), None)
    if bad is not None:
        raise ParameterError(f"table {p}: row {bad + 1} has {len(rows[bad].split(','))} values, the header "
                             f"{len(cells)} names")
    values = np.array([[float(x) for x in line.strip().split(",")] for line in rows]) if rows else np.zeros((0, len(cells)))
    return [n for n, _ in cells], [u for _, u in cells], values


def _read_npz(p: Path) -> tuple[list[str], list[str], np.ndarray]:
    with np.load(p, allow_pickle=False) as z:
        if "columns" in z.files and "data" in z.files:     # the master's own result file
            cells = [split_header(str(c)) for c in z["columns"]]
            return [n for n, _ in cells], [u for _, u in cells], np.asarray(z["data"], dtype=float)
        arrays = {k: np.asarray(z[k], dtype=float) for k in z.files}
    if any(a.ndim != 1 for a in arrays.values()) or len({len(a) for a in arrays.values()}) > 1:
        raise ParameterError(f"table {p}: expected 1-D arrays of one length (one per column) or columns/data, got "
                             + ", ".join(f"{k} {a.shape}" for k, a in arrays.items()))
    names = list(arrays)
    values = np.column_stack([arrays[n] for n in names]) if names else np.zeros((0, 0))
    return names, [""] * len(names), values


def column_names(text: str) -> list[str]:
    """``"speed, heading"`` -> ["speed", "heading"]."""
    return [c.strip() for c in text.split(",") if c.strip()]


def selected(data: TableData, time_column: str, columns: str) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """(times, the selected columns' values (rows, k), their indices in the file), checked."""
    names = column_names(columns)
    if not names:
        raise ParameterError("columns: expected the names of 1 to 8 columns separated by commas, got none")
    if len(names) > N_COLUMNS:
        raise ParameterError(f"columns: expected at most {N_COLUMNS} columns, got {len(names)}")
    it = data.column(time_column)
    idx = [data.column(n) for n in names]
    t = data.values[:, it]
    steps = np.diff(t)
    if np.any(steps <= 0):
        r = int(np.flatnonzero(steps <= 0)[0])
        raise ParameterError(f"table {data.path}: the time column {time_column!r} must increase strictly; row {r + 2} "
                             f"has t = {t[r + 1]:g} after {t[r]:g}")
    return t, data.values[:, idx], idx


@dataclass(frozen=True)
class TableParams:
    file: str = param("", "", "CSV or NPZ file of the table (a path relative to the scenario's folder)", path=True)
    columns: str = param("", "", "the columns output as y[1], y[2], ..., by name, separated by commas")
    time_column: str = param("time", "", "the name of the time column")
    interpolation: str = param("linear", "", "hold, linear or cubic")
    extrapolation: str = param("hold", "", "outside the table's times: hold (first/last value) or error")

    def __post_init__(self):
        if self.interpolation not in INTERPOLATIONS:
            raise ParameterError(f"interpolation: expected one of {', '.join(INTERPOLATIONS)}, got {self.interpolation!r}")
        if self.extrapolation not in EXTRAPOLATIONS:
            raise ParameterError(f"extrapolation: expected one of {', '.join(EXTRAPOLATIONS)}, got {self.extrapolation!r}")
        if not self.file and column_names(self.columns):
            raise ParameterError("file: expected the path of a .csv or .npz table for the columns, got none")


class Table(Block):
    """Table source. State: ``_t`` (row times), ``_v`` (the selected columns, rows x k) and, for
    cubic interpolation, ``_spline`` (built from them at reset; none is changed by a step)."""

    DESCRIPTION = "Table source: named columns of a CSV or NPZ file, interpolated (hold, linear, cubic)"
    Params = TableParams
    INPUTS = ()
    OUTPUTS = (Port("y", "output", "", "the named columns at the communication point (0 after the last)", 0.0,
                    N_COLUMNS, ()),)
    STATE = ()

    def reset(self):
        p = self.p
        if not p.file:      # the defaults (no file, no column): every output 0, so the FMU runs as built
            self._t, self._v, self._spline = np.zeros(1), np.zeros((1, 0)), None
            return
        self._t, self._v, _ = selected(read_table(p.file), p.time_column, p.columns)
        self._spline = None
        if p.interpolation == "cubic" and len(self._t) > 1:
            from scipy.interpolate import CubicSpline
            self._spline = CubicSpline(self._t, self._v, axis=0)

    def advance(self, t, dt, u):
        pass

    @staticmethod
    def output_units(p: TableParams) -> dict[str, str]:
        """The units of the outputs, from the file's header (what the master's ``check`` reads,
        which so also checks the file, the columns and the times before the run)."""
        if not p.file:
            return {}
        data = read_table(p.file)
        _t, _v, idx = selected(data, p.time_column, p.columns)
        t_unit = data.units[data.column(p.time_column)]
        if t_unit not in ("", "s"):
            raise ParameterError(f"table {data.path}: the time column {p.time_column!r} is in {t_unit!r}, expected s")
        return {f"y[{j + 1}]": data.units[i] for j, i in enumerate(idx) if data.units[i]}

    def outputs(self, t, u):
        p, times, v = self.p, self._t, self._v
        slack = time_slack(t)
        if t < times[0] - slack or t > times[-1] + slack:
            if p.extrapolation == "error":
                raise ValueError(f"t = {t:g} s is outside the table's times [{times[0]:g}, {times[-1]:g}] s "
                                 f"(extrapolation = \"error\")")
            row = v[0] if t < times[0] else v[-1]
        elif p.interpolation == "hold":
            row = v[max(0, int(np.searchsorted(times, t + slack, side="right")) - 1)]
        elif self._spline is not None:
            row = self._spline(min(max(t, times[0]), times[-1]))
        else:
            row = np.array([np.interp(t, times, v[:, j]) for j in range(v.shape[1])])
        y = np.zeros(N_COLUMNS)
        y[:v.shape[1]] = row
        return y
