"""The overview plot ``run`` writes next to the results: one panel per recorded port."""
from __future__ import annotations

import re
from pathlib import Path

from orchestration.files import replacing



def plot_title(res) -> str:
    """The run plot's title: the scenario's ``title`` (docs/scenario-format.md), else its file name."""
    st = getattr(res, "structure", None)
    title = st.scenario.title.strip() if st is not None else ""
    return title or Path(res.scenario).name


def plot_result(res, path: Path, max_panels: int = 12, ports: list[str] | None = None) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups: dict[str, list[int]] = {}
    for i, c in enumerate(res.columns[1:], start=1):
        base = re.sub(r"\[[0-9]+\]$", "", c)
        groups.setdefault(base, []).append(i)
    if ports:
        missing = [p for p in ports if p not in groups]
        if missing:
            raise ValueError(f"[output].plot names {missing}, which are not recorded; recorded: {', '.join(groups)}")
        names = list(ports)[:max_panels]
    else:
        names = list(groups)[:max_panels]
    n = len(names)
    cols = 2 if n > 3 else 1
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(7 * cols, 2.2 * rows + 0.8), sharex=True, squeeze=False)
    t = res.time
    for ax, name in zip(axes.flat, names):
        idx = groups[name]
        for j, i in enumerate(idx):
            label = res.columns[i].split(".", 1)[1] if len(idx) > 1 else None
            # A run that failed after a row or two: points, which a line of one point would not show.
            ax.plot(t, res.table[:, i], lw=1.0, label=label, marker="o" if len(t) < 3 else None)
        units = sorted({res.units.get(res.columns[i], "") for i in idx} - {""})
        unit = ", ".join(units)
        ax.set_ylabel(f"{name}" + (f" [{unit}]" if unit else ""), fontsize=8)
        ax.grid(True, alpha=0.3)
        if len(idx) > 1 and len(idx) <= 9:
            ax.legend(fontsize=6, ncol=min(len(idx), 3), loc="best")
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    status = "OK" if res.ok else f"FAILED: {res.error}"
    fig.suptitle(f"{plot_title(res)} - {status}", fontsize=9)
    fig.tight_layout()
    try:
        with replacing(path) as tmp:   # the format from the suffix, which the temporary name keeps
            fig.savefig(tmp, dpi=110)
    finally:
        plt.close(fig)
    return path
