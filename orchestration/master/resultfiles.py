"""The formats a run's table is written in besides the CSV the recorder streams (``run --format``),
and one reader for all of them.

One set of column names everywhere: ``time``, ``comp.var``, ``comp.x[1]`` (as
:attr:`RunResult.columns <orchestration.master.result.RunResult.columns>`), the units in a separate
mapping (``RunResult.units``, the NPZ's ``units`` array, run.json's ``units``, the MAT file's
``units``, an HDF5 dataset's ``unit`` attribute). Only the CSV header carries the units in the
names, ``time [s]``, ``comp.var [unit]``, as it always has: a CSV has no other place for them, and
what reads our CSV by its header (a spreadsheet, ``pandas.read_csv``, a user's script) relies on
it. The reports and sweeps read no CSV. NPZ files written before the names lost their units are
still read (:func:`read_result`, a resumed sweep), the units split off.

========  =====================================================================================
format    what is written (``<stem>.<ext>``; ``.partial`` after a failed run, like the CSV)
========  =====================================================================================
csv       streamed while the run goes (orchestration/master/recorder.py); 17 significant digits
npz       ``columns`` (names), ``units`` (one per column, ``""`` for none), ``data`` (rows x columns)
mat       MATLAB 5 (scipy.io.savemat): one column vector per column under a name MATLAB accepts
          (:func:`matlab_names`), and the name table ``names`` (those names), ``columns`` (ours)
          and ``units``, three cell arrays of one row per column
h5        HDF5 (h5py, the ``hdf5`` extra): one dataset per column, named as the column, in the
          column order, its unit in the dataset's ``unit`` attribute; the file's attributes
          ``columns`` and ``units`` repeat the order and the units
========  =====================================================================================

Every file is written whole (orchestration/files.py: a temporary file renamed into place).
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import Sequence

import numpy as np

from orchestration.errors import UsageError
from orchestration.files import opened, partial_name, replacing

FORMATS = ("csv", "npz", "mat", "h5")
DEFAULT_FORMATS = ("csv", "npz")
#: Formats and the extras they need (``pip install .[extra]``): module, extra.
NEEDS = {"h5": ("h5py", "hdf5")}
#: MATLAB's limit on a variable name (namelengthmax).
MATLAB_NAME_MAX = 63
#: MATLAB's keywords (``iskeyword``): valid identifiers that are no variable names.
MATLAB_KEYWORDS = frozenset(
    "break case catch classdef continue else elseif end for function global if otherwise parfor persistent "
    "return spmd switch try while".split())
#: The MAT file's name table: these names are never a column's (a column's MATLAB name is ``time``
#: or holds an underscore, the dot of ``comp.var``).
MAT_TABLE = ("names", "columns", "units")


def parse_formats(text: str | Sequence[str] | None) -> tuple[str, ...]:
    """``"csv,npz,mat"`` (or a list of such) -> ("csv", "npz", "mat"), in FORMATS' order; None
    gives DEFAULT_FORMATS. Raises :class:`UsageError` for an unknown name or an empty list, and
    for ``h5`` when h5py is not installed (naming the extra)."""
    if text is None:
        return DEFAULT_FORMATS
    items = [text] if isinstance(text, str) else list(text)
    names = [n.strip().lower() for item in items for n in str(item).split(",") if n.strip()]
    unknown = [n for n in names if n not in FORMATS]
    if unknown:
        raise UsageError(f"--format: expected a comma-separated list of {', '.join(FORMATS)}, got "
                         f"{', '.join(repr(n) for n in unknown)}")
    if not names:
        raise UsageError(f"--format: expected at least one of {', '.join(FORMATS)}")
    for name in names:
        require(name)
    return tuple(f for f in FORMATS if f in names)


def require(fmt: str) -> None:
    """Raise :class:`UsageError` naming the extra when format ``fmt`` needs a package that is missing."""
    if fmt not in NEEDS:
        return
    module, extra = NEEDS[fmt]
    try:
        __import__(module)
    except ImportError:
        raise UsageError(f"--format {fmt}: needs the Python package {module}, which is not installed: "
                         f"pip install 'marine-fmu[{extra}]' (or pip install {module})") from None


def matlab_names(columns: Sequence[str]) -> list[str]:
    """A MATLAB variable name for each column: a valid identifier (letters, digits, underscores,
    starting with a letter), at most MATLAB_NAME_MAX characters, no keyword, none of MAT_TABLE,
    all different. ``plant.y`` -> ``plant_y``, ``obs.x[3]`` -> ``obs_x_3``; a name that would
    repeat an earlier one (``a.b_c`` and ``a.b.c``; two long names cut alike) gets ``_2``, ``_3``..."""
    out: list[str] = []
    taken: set[str] = set(MAT_TABLE)
    for col in columns:
        base = re.sub(r"_+$", "", re.sub(r"[^A-Za-z0-9_]+", "_", col)) or "x"
        if not base[0].isalpha():
            base = "x_" + base
        if base in MATLAB_KEYWORDS:
            base += "_"
        base = base[:MATLAB_NAME_MAX]
        name, k = base, 1
        while name in taken:
            k += 1
            suffix = f"_{k}"
            name = base[:MATLAB_NAME_MAX - len(suffix)] + suffix
        taken.add(name)
        out.append(name)
    return out


def unit_list(columns: Sequence[str], units: dict[str, str]) -> list[str]:
    return [units.get(c, "") or "" for c in columns]


def write_npz(path: Path, columns: Sequence[str], units: dict[str, str], table: np.ndarray) -> None:
    with opened(path, "wb") as fh:   # a file object: savez would append ".npz" to another name
        np.savez_compressed(fh, columns=np.array(list(columns)), units=np.array(unit_list(columns, units)),
                            data=table)


def write_mat(path: Path, columns: Sequence[str], units: dict[str, str], table: np.ndarray) -> None:
    import scipy.io

    names = matlab_names(columns)
    cells = {key: np.array([[v] for v in values], dtype=object).reshape(len(values), 1)
             for key, values in zip(MAT_TABLE, (names, list(columns), unit_list(columns, units)))}
    variables = {n: np.ascontiguousarray(table[:, i]).reshape(-1, 1) for i, n in enumerate(names)}
    with opened(path, "wb") as fh:
        scipy.io.savemat(fh, {**variables, **cells}, format="5", long_field_names=True, do_compression=True,
                         oned_as="column")


def write_h5(path: Path, columns: Sequence[str], units: dict[str, str], table: np.ndarray) -> None:
    require("h5")
    import h5py

    with replacing(path) as tmp:
        with h5py.File(tmp, "w", track_order=True) as f:
            for i, col in enumerate(columns):
                packed = {"compression": "gzip", "shuffle": True} if len(table) else {}   # no chunks of 0 rows
                ds = f.create_dataset(col.replace("/", "_"), data=np.ascontiguousarray(table[:, i]), **packed)
                ds.attrs["unit"] = units.get(col, "") or ""
            f.attrs["columns"] = list(columns)
            f.attrs["units"] = unit_list(columns, units)


WRITERS = {"npz": write_npz, "mat": write_mat, "h5": write_h5}


def write_end_files(out_dir: Path, stem: str, formats: Sequence[str], columns: Sequence[str], units: dict[str, str],
                    table: np.ndarray, ok: bool) -> dict[str, Path]:
    """The files written at a run's end (every format but the streamed CSV): ``<stem>.<fmt>``, or
    ``<stem>.<fmt>.partial`` after a failure. A complete run first removes an earlier failed
    run's partial files of every format (they say nothing about this one). Returns format -> path."""
    out: dict[str, Path] = {}
    for fmt in FORMATS:
        path = out_dir / f"{stem}.{fmt}"
        if ok:
            partial_name(path).unlink(missing_ok=True)
        if fmt in formats and fmt in WRITERS:
            target = path if ok else partial_name(path)
            WRITERS[fmt](target, columns, units, table)
            out[fmt] = target
    return out


def read_result(path: str | Path) -> tuple[list[str], dict[str, str], np.ndarray]:
    """(columns, units, table) of a result file in any of FORMATS (by its suffix, ``.partial``
    allowed), the names and units as ``RunResult.columns`` and ``RunResult.units`` (``""``: none). A CSV's ``name [unit]`` header is split; so are
    the column names of an NPZ written before the names lost their units (no ``units`` array)."""
    path = Path(path)
    suffix = Path(path.name.removesuffix(".partial")).suffix.lower()
    if suffix == ".csv":
        labels, table = read_csv(path)
        columns, units = split_labels(labels)
    elif suffix == ".npz":
        with np.load(path, allow_pickle=False) as z:
            columns, table = [str(c) for c in z["columns"]], z["data"]
            if "units" in z.files:
                units = dict(zip(columns, (str(u) for u in z["units"])))
            else:
                columns, units = split_labels(columns)
    elif suffix == ".mat":
        import scipy.io
        m = scipy.io.loadmat(path)
        names, columns = [_cell(m, "names"), _cell(m, "columns")]
        units = dict(zip(columns, _cell(m, "units")))
        table = np.column_stack([m[n].ravel() for n in names]) if names else np.empty((0, 0))
    elif suffix in (".h5", ".hdf5"):
        require("h5")
        import h5py
        with h5py.File(path, "r") as f:
            columns = [str(c) for c in f.attrs["columns"]]
            units = {c: str(f[c.replace("/", "_")].attrs["unit"]) for c in columns}
            table = np.column_stack([f[c.replace("/", "_")][()] for c in columns])
    else:
        raise ValueError(f"{path}: expected a result file ending in .csv, .npz, .mat or .h5")
    return columns, {c: units.get(c, "") for c in columns}, table


def _cell(m: dict, key: str) -> list[str]:
    """A MAT file's cell array of one string per row, as a list."""
    return [str(c.ravel()[0]) if c.size else "" for c in m[key].ravel()]


def quote(s: str) -> str:
    """A CSV header cell: quoted when it holds a comma or a quote."""
    return f'"{s}"' if ("," in s or '"' in s) else s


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


def split_labels(labels: Sequence[str]) -> tuple[list[str], dict[str, str]]:
    """``["time [s]", "plant.y [m]", "sat.delta"]`` -> (["time", "plant.y", "sat.delta"],
    {"time": "s", "plant.y": "m", "sat.delta": ""})."""
    columns, units = [], {}
    for label in labels:
        m = re.fullmatch(r"(.*) \[([^\]]*)\]", label)
        name = m.group(1) if m else label
        columns.append(name)
        units[name] = m.group(2) if m else ""
    return columns, units


def header_labels(columns: Sequence[str], units: dict[str, str]) -> list[str]:
    """The CSV header: ``name [unit]`` (the name alone when it has no unit)."""
    return [f"{c} [{units[c]}]" if units.get(c) else c for c in columns]


__all__ = ["DEFAULT_FORMATS", "FORMATS", "WRITERS", "header_labels", "matlab_names", "parse_formats", "quote",
           "read_csv", "read_result", "require", "split_labels", "write_end_files", "write_h5", "write_mat",
           "write_npz"]
