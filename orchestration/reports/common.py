"""What the seed reports share: their command line, matplotlib without a display, saving a figure."""
from __future__ import annotations

import argparse
from pathlib import Path

PROJECT = Path(__file__).resolve().parents[2]


def report_parser(seed: str, doc: str) -> argparse.ArgumentParser:
    """The options of every seed report: ``--out`` (default ``results/<seed>/``) and ``--no-fmi``;
    a report adds its own."""
    ap = argparse.ArgumentParser(prog=f"python -m orchestration.reports.{seed}", description=doc.splitlines()[0])
    ap.add_argument("--out", type=Path, default=PROJECT / "results" / seed, help="output folder")
    ap.add_argument("--no-fmi", action="store_true", help="run the Python blocks instead of the FMUs")
    return ap


def pyplot():
    """matplotlib.pyplot on the Agg backend (files only: reports run without a display)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save(fig, path: Path, dpi: int = 110) -> Path:
    """Lay out, write and close a figure; returns ``path``."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
