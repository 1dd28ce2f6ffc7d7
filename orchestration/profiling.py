"""Per-component cost table for ``run --profile``: seconds per base step in set, get, doStep."""
from __future__ import annotations

import csv
from pathlib import Path


def format_profile(profile: dict[str, dict[str, float]]) -> str:
    rows = [(name, d.get("set", 0.0), d.get("get", 0.0), d.get("step", 0.0)) for name, d in profile.items()
            if name != "(master)"]
    master = profile.get("(master)", {}).get("total", 0.0)
    total = sum(r[1] + r[2] + r[3] for r in rows) + master
    lines = [f"{'component':<18} {'set us':>9} {'get us':>9} {'doStep us':>10} {'total us':>9} {'share':>6}"]
    for name, s, g, d in rows:
        tot = s + g + d
        lines.append(f"{name:<18} {s*1e6:9.2f} {g*1e6:9.2f} {d*1e6:10.2f} {tot*1e6:9.2f} {100*tot/total if total else 0:5.1f}%")
    lines.append(f"{'(master loop)':<18} {'':>9} {'':>9} {'':>10} {master*1e6:9.2f} {100*master/total if total else 0:5.1f}%")
    lines.append(f"{'total per step':<18} {'':>9} {'':>9} {'':>10} {total*1e6:9.2f}")
    return "\n".join(lines)


def write_profile(profile: dict[str, dict[str, float]], path: Path) -> Path:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["component", "set_s_per_step", "get_s_per_step", "dostep_s_per_step"])
        for name, d in profile.items():
            if name == "(master)":
                w.writerow([name, "", "", d.get("total", 0.0)])
            else:
                w.writerow([name, d.get("set", 0.0), d.get("get", 0.0), d.get("step", 0.0)])
    return path
