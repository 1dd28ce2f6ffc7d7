"""What a sweep's runs add up to: ``summary.csv`` and the text table the command prints.

The statistics of every metric (n, mean, std, min, max) are taken over the ok runs where the
metric is finite: over all of them, and per grid point when a grid point has several samples.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from orchestration.sweep.spec import Sweep
from orchestration.sweep.store import value_text, write_atomic


def _stats(vals: list[float]) -> dict[str, float]:
    a = np.array([v for v in vals if math.isfinite(v)], dtype=float)
    if a.size == 0:
        return {"n": 0, "mean": math.nan, "std": math.nan, "min": math.nan, "max": math.nan}
    return {"n": int(a.size), "mean": float(a.mean()), "std": float(a.std(ddof=1)) if a.size > 1 else 0.0,
            "min": float(a.min()), "max": float(a.max())}


def summarize(sw: Sweep, records: list[dict]) -> list[dict]:
    """Statistics of each metric over the ok runs: over all of them ("all"), and per grid point
    when a grid point has several samples."""
    ok = [(run, r) for run, r in zip(sw.runs, records) if r["status"] == "ok"]
    mnames = list(dict.fromkeys(k for _, r in ok for k in r["metrics"]))
    grid_names = [a.name for a in sw.axes if not a.random]
    rows = []
    groups: dict[int, list] = {}
    for run, r in ok:
        groups.setdefault(run.group, []).append((run, r))
    for m in mnames:
        rows.append({"group": "all", "metric": m, **_stats([r["metrics"].get(m, math.nan) for _, r in ok])})
        if sw.samples > 1 and len(groups) > 1:
            for g, items in groups.items():
                label = ", ".join(f"{n}={value_text(items[0][0].params[n])}" for n in grid_names)
                rows.append({"group": label, "metric": m, **_stats([r["metrics"].get(m, math.nan) for _, r in items])})
    return rows


def write_summary(path: Path, rows: list[dict]) -> None:
    def write(p: Path) -> None:
        with open(p, "w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, fieldnames=["group", "metric", "n", "mean", "std", "min", "max"])
            w.writeheader()
            for r in rows:
                w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})
    write_atomic(path, write)


def format_summary(sw: Sweep, records: list[dict], rows: list[dict], max_rows: int = 25) -> str:
    """A text table: the runs (parameters, status, metrics), then the statistics."""
    mnames = list(dict.fromkeys(k for r in records for k in (r.get("metrics") or {})))
    pnames = [a.name for a in sw.axes]
    head = ["run"] + pnames + ["status"] + mnames
    body = []
    for run, r in list(zip(sw.runs, records))[:max_rows]:
        m = r.get("metrics") or {}
        body.append([str(run.index)] + [_short(run.params[n]) for n in pnames] + [r["status"]]
                    + [_short(m[n]) if n in m else "" for n in mnames])
    lines = _table(head, body)
    if len(records) > max_rows:
        lines.append(f"... {len(records) - max_rows} more runs in index.csv")
    if rows:
        lines.append("")
        lines += _table(["group", "metric", "n", "mean", "std", "min", "max"],
                        [[r["group"], r["metric"], str(r["n"])] + [_short(r[k]) for k in ("mean", "std", "min", "max")]
                         for r in rows[:max_rows * 2]])
    return "\n".join(lines)


def _short(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.5g}"
    if isinstance(v, list):
        return "[" + ",".join(_short(x) for x in v) + "]"
    return str(v)


def _table(head: list[str], body: list[list[str]]) -> list[str]:
    w = [max(len(h), *(len(r[i]) for r in body)) if body else len(h) for i, h in enumerate(head)]
    return ["  ".join(h.ljust(w[i]) for i, h in enumerate(head))] + [
        "  ".join(c.ljust(w[i]) for i, c in enumerate(r)) for r in body]
