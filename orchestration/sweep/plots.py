"""``plots/<metric>.png``: each metric of a sweep against each varied parameter."""
from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from orchestration.files import replacing
from orchestration.sweep.spec import Sweep


def _scalar_of(v: Any) -> float | None:
    """A parameter value as one number for a plot axis: a number, or a vector whose elements are
    all equal (a gain set alike on every axis, k2 = [2, 2, 2, 2, 2, 2]); otherwise None."""
    if isinstance(v, (int, float)):
        return float(v)
    if isinstance(v, list) and v and all(isinstance(x, (int, float)) and x == v[0] for x in v):
        return float(v[0])
    return None


def _file_stem(metric: str) -> str:
    """"teci[1]" -> "teci_1", "timing.t_sp" stays: a metric name as a file name."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", re.sub(r"\[([0-9]+)\]", r"_\1", metric))


def _nanmean(a: np.ndarray) -> float:
    a = a[np.isfinite(a)]
    return float(a.mean()) if a.size else math.nan


def plot_sweep(sw: Sweep, records: list[dict], plot_dir: Path) -> list[Path]:
    """One figure per metric: the metric against every varied scalar parameter (ok runs; the mean
    per parameter value joined by a line when a value was run several times)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [(run, r) for run, r in zip(sw.runs, records) if r["status"] == "ok"]
    mnames = list(dict.fromkeys(k for _, r in ok for k in r["metrics"]))
    axes_p = [a for a in sw.axes if all(_scalar_of(run.params[a.name]) is not None for run, _ in ok)]
    plot_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for m in mnames:
        n = max(1, len(axes_p))
        fig, axs = plt.subplots(1, n, figsize=(max(6.0, 4.2 * n), 3.4), squeeze=False)
        if not axes_p:  # nothing varies (one run, or vector parameters only): the metric per run
            ax = axs[0, 0]
            ax.plot([run.index for run, _ in ok], [r["metrics"].get(m, math.nan) for _, r in ok], "o")
            ax.set_xlabel("run")
        y = np.array([r["metrics"].get(m, math.nan) for _, r in ok], dtype=float)
        for ax, a in zip(axs[0], axes_p):
            x = np.array([_scalar_of(run.params[a.name]) for run, _ in ok])
            # One line per value of another grid axis with few values (mean over the rest), so a
            # 2-D grid reads as a family of curves; otherwise the points and their mean per x.
            other = next((b for b in axes_p if b is not a and not b.random and 1 < len(b.values) <= 8), None)
            if other is None:
                ax.plot(x, y, "o", ms=4, alpha=0.7)
                ux = np.unique(x)
                if len(ux) < len(x):
                    ax.plot(ux, [_nanmean(y[x == u]) for u in ux], "-", lw=1.2, label="mean")
                    ax.legend(fontsize=7)
                elif not a.random and len(ux) > 1:
                    order = np.argsort(x)
                    ax.plot(x[order], y[order], "-", lw=0.8, alpha=0.6)
            else:
                z = np.array([_scalar_of(run.params[other.name]) for run, _ in ok])
                for zv in np.unique(z):
                    sel = z == zv
                    ax.plot(x[sel], y[sel], "o", ms=3, alpha=0.5)
                    ux = np.unique(x[sel])
                    ax.plot(ux, [_nanmean(y[sel & (x == u)]) for u in ux], "-", lw=1.2,
                            color=ax.lines[-1].get_color(), label=f"{other.name} = {zv:g}")
                ax.legend(fontsize=7)
            ax.set_xlabel(a.name)
            ax.grid(True, alpha=0.3)
        axs[0, 0].set_ylabel(m)
        failed = len(records) - len(ok)
        fig.suptitle(f"{sw.title or sw.source.stem}: {m}" + (f"  ({failed} runs not ok)" if failed else ""),
                     fontsize=9)
        fig.tight_layout()
        p = plot_dir / (_file_stem(m) + ".png")
        try:
            with replacing(p, sync=False) as tmp:   # the format from the suffix, which the temporary name keeps
                fig.savefig(tmp, dpi=110)
        finally:
            plt.close(fig)
        paths.append(p)
    return paths
