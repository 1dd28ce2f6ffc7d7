"""The results folder of a sweep: one table and one record per run, and the index of all runs.

``runs/<key>.npz`` holds a run's table (the format ``run`` writes) and ``runs/<key>.json`` its
record (parameters, status, error, metrics); the JSON is written last, so its presence means the
run is done, and a sweep started again skips it. ``index.csv`` has one row per planned run. Every
file is written to a temporary name and renamed, so an interrupted sweep leaves no half file.
"""
from __future__ import annotations

import csv
import json
import re
import zipfile
import zlib
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from orchestration.files import replacing
from orchestration.master.resultfiles import WRITERS, header_labels, quote, split_labels, unit_list
from orchestration.sweep.metrics import compute_metrics
from orchestration.sweep.spec import STATUSES, Run, Sweep


def write_atomic(path: Path, write: Callable[[Path], object]) -> None:
    """``write(tmp)``, then ``tmp`` renamed to ``path`` (orchestration/files.py: on a failure
    nothing is left, and the error names ``path``). Not flushed to disk file by file (two fsyncs
    per run cost 20-40 ms on a loaded machine, a tenth of a short run): a killed sweep leaves no
    half file; a power cut may leave a run's files empty, which ``read_done`` sees, and the run is
    done again."""
    with replacing(path, sync=False) as tmp:
        write(tmp)


def store_run(out: Path, sw: Sweep, run: Run, rec: dict, formats: Sequence[str] = ("npz",)) -> dict:
    """Write one run's table and record (the JSON last: its presence means the run is done).
    ``formats``: the table is always ``runs/<key>.npz`` (what a resumed sweep reads back), and
    also ``runs/<key>.csv``, ``.mat``, ``.h5`` for the others named (``sweep --format``)."""
    runs_dir = out / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    table = rec.pop("table", None)
    labels = rec.pop("columns", [])
    units = dict(zip(labels, rec.pop("units", None) or [""] * len(labels)))
    rec["result"] = None
    if table is not None:
        npz = runs_dir / f"{run.key}.npz"
        for fmt in formats:   # each written whole (a temporary file renamed), as the NPZ
            path = runs_dir / f"{run.key}.{fmt}"
            if fmt == "csv":
                write_atomic(path, lambda p: _write_csv(p, labels, units, table))
            elif fmt != "npz":
                WRITERS[fmt](path, labels, units, table)
        write_atomic(npz, lambda p: _savez(p, labels, units, table))
        rec["result"] = npz.relative_to(out).as_posix()
    rec.update(params=run.params, metrics_key=sw.metrics_key)
    _write_record(out, run, rec)
    return rec


def _write_record(out: Path, run: Run, rec: dict) -> None:
    write_atomic(out / "runs" / f"{run.key}.json",
                 lambda p: p.write_text(json.dumps(rec, indent=1) + "\n", encoding="utf-8"))


def _savez(path: Path, labels: list[str], units: dict[str, str], table: np.ndarray) -> None:
    with open(path, "wb") as fh:  # a file object: savez would append ".npz" to the tmp name
        np.savez_compressed(fh, columns=np.array(labels), units=np.array(unit_list(labels, units)), data=table)


def _write_csv(path: Path, labels: list[str], units: dict[str, str], table: np.ndarray) -> None:
    """A run's table as ``run`` writes its CSV (the header with the units, 17 significant digits)."""
    with open(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(",".join(quote(c) for c in header_labels(labels, units)) + "\n")
        np.savetxt(fh, table, delimiter=",", fmt="%.17g")



class StoredRunError(ValueError):
    """A stored run's table cannot be read (truncated, not an NPZ, not the arrays ``run`` writes)."""


def load_run_table(out_dir: str | Path, rec: dict) -> tuple[list[str], np.ndarray]:
    """A stored run's (column labels, table), as ``run`` writes NPZ files. Raises
    :class:`StoredRunError` naming the file when it cannot be read."""
    path = Path(out_dir) / rec["result"]
    try:
        with np.load(path, allow_pickle=False) as z:
            labels, data = [str(c) for c in z["columns"]], z["data"]
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        raise StoredRunError(f"{path}: the stored table cannot be read ({type(exc).__name__}: {exc})") from None
    if data.ndim != 2 or data.shape[1] != len(labels):
        raise StoredRunError(f"{path}: the stored table has the shape {data.shape}, not (rows, {len(labels)} "
                             f"columns)")
    return labels, data


def _plain_columns(labels: list[str]) -> list[str]:
    """The column names of a stored run: as they are, or, in a sweep stored before the NPZ's names
    lost their units (``plant.y [m]``), without them."""
    return split_labels(labels)[0]


def reevaluate(out: Path, sw: Sweep, run: Run, rec: dict) -> dict:
    """Recompute a stored run's metrics after the sweep file's metrics changed (no simulation)."""
    labels, table = load_run_table(out, rec)
    rec = dict(rec)
    try:
        rec["metrics"] = compute_metrics(_plain_columns(labels), table, sw.metrics)
        rec["status"], rec["error"] = "ok", None
    except ValueError as exc:
        rec["metrics"], rec["status"], rec["error"] = {}, "failed", str(exc)
    rec["metrics_key"] = sw.metrics_key
    _write_record(out, run, rec)
    return rec


def read_done(out: Path, run: Run) -> dict | None:
    """The stored record of a run already done, or None (none, unreadable, not a record of the
    shape ``store_run`` writes, or another run's): such a run is simply run again."""
    p = out / "runs" / f"{run.key}.json"
    if not p.is_file():
        return None
    try:
        rec = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return None
    if not _a_record(rec, run):
        return None
    table = out / rec["result"] if rec.get("result") else None
    return rec if table is None or (table.is_file() and table.stat().st_size > 0) else None


def _a_record(rec: Any, run: Run) -> bool:
    """``rec`` has the shape of a stored record of ``run`` (a hand-edited or foreign file may not)."""
    if not isinstance(rec, dict) or rec.get("key") != run.key or rec.get("status") not in STATUSES:
        return False
    result = rec.get("result")
    if result is not None and not (isinstance(result, str) and re.fullmatch(r"runs/[A-Za-z0-9_.-]+\.npz", result)):
        return False
    wall = rec.get("wall_s", 0.0)
    return (isinstance(rec.get("metrics", {}), dict) and isinstance(rec.get("error"), (str, type(None)))
            and isinstance(wall, (int, float)) and not isinstance(wall, bool))


def value_text(v: Any) -> str:
    """A parameter or metric value as a CSV cell (floats in full, by repr)."""
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, tuple, bool)) or v is None:
        return json.dumps(v)
    return str(v)


def write_index(path: Path, sw: Sweep, records: list[dict]) -> None:
    """index.csv: one row per planned run (parameters, status, metrics, wall time, error, file)."""
    mnames = list(dict.fromkeys(k for r in records for k in (r.get("metrics") or {})))
    pnames = [a.name for a in sw.axes]
    head = ["run", "status"] + pnames + mnames + ["wall_s", "worker", "error", "result"]

    def write(p: Path) -> None:
        with open(p, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(head)
            for run, r in zip(sw.runs, records):
                m = r.get("metrics") or {}
                w.writerow([run.index, r["status"]] + [value_text(run.params[n]) for n in pnames]
                           + [value_text(m[n]) if n in m else "" for n in mnames]
                           + [f"{r.get('wall_s', 0.0):.3f}" if r["status"] != "pending" else "",
                              r.get("worker", ""), (r.get("error") or "").replace("\n", " | "),
                              r.get("result") or ""])
    write_atomic(path, write)


def read_index(path: str | Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))
