"""The results folder of a sweep: one table and one record per run, and the index of all runs.

``runs/<key>.npz`` holds a run's table (the format ``run`` writes) and ``runs/<key>.json`` its
record (parameters, status, error, metrics); the JSON is written last, so its presence means the
run is done, and a sweep started again skips it. ``index.csv`` has one row per planned run. Every
file is written to a temporary name and renamed, so an interrupted sweep leaves no half file.
"""
from __future__ import annotations

import csv
import json
import os
import re
from pathlib import Path
from typing import Any, Callable

import numpy as np

from orchestration.sweep.metrics import compute_metrics
from orchestration.sweep.spec import STATUSES, Run, Sweep


def write_atomic(path: Path, write: Callable[[Path], object]) -> None:
    tmp = path.with_name(path.name + ".tmp")
    write(tmp)
    os.replace(tmp, path)


def store_run(out: Path, sw: Sweep, run: Run, rec: dict) -> dict:
    """Write one run's table and record (the JSON last: its presence means the run is done)."""
    runs_dir = out / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    table = rec.pop("table", None)
    labels = rec.pop("columns", [])
    rec["result"] = None
    if table is not None:
        npz = runs_dir / f"{run.key}.npz"
        write_atomic(npz, lambda p: _savez(p, labels, table))
        rec["result"] = npz.relative_to(out).as_posix()
    rec.update(params=run.params, metrics_key=sw.metrics_key)
    _write_record(out, run, rec)
    return rec


def _write_record(out: Path, run: Run, rec: dict) -> None:
    write_atomic(out / "runs" / f"{run.key}.json",
                 lambda p: p.write_text(json.dumps(rec, indent=1) + "\n", encoding="utf-8"))


def _savez(path: Path, labels: list[str], table: np.ndarray) -> None:
    with open(path, "wb") as fh:  # a file object: savez would append ".npz" to the tmp name
        np.savez_compressed(fh, columns=np.array(labels), data=table)


def load_run_table(out_dir: str | Path, rec: dict) -> tuple[list[str], np.ndarray]:
    """A stored run's (column labels, table), as ``run`` writes NPZ files."""
    with np.load(Path(out_dir) / rec["result"]) as z:
        return [str(c) for c in z["columns"]], z["data"]


def _plain_columns(labels: list[str]) -> list[str]:
    return ["time"] + [re.sub(r" \[[^\]]*\]$", "", c) for c in labels[1:]]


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
    """The stored record of a run already done, or None (none, unreadable, or another run's)."""
    p = out / "runs" / f"{run.key}.json"
    if not p.is_file():
        return None
    try:
        rec = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return rec if rec.get("key") == run.key and rec.get("status") in STATUSES else None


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
