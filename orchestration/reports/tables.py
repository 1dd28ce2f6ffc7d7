"""Table helpers shared by the seed reports: one CSV writer, one aligned console table."""
from __future__ import annotations

import csv
from pathlib import Path

from orchestration.files import opened


def write_csv(path: Path, header, rows) -> None:
    with opened(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


def print_table(title, header, rows) -> None:
    rows = [[str(c) for c in r] for r in rows]
    widths = [max(len(str(h)), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    print(f"\n{title}")
    print("  ".join(str(h).ljust(w) for h, w in zip(header, widths)))
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths)))
