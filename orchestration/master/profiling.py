"""Per-component cost table for ``run --profile``: wall time per base step in set, get, doStep.

:class:`Profiler` is an observer: attached to a run (``execute(..., profile=True)``), it wraps
every set/get/doStep operation of the loop in a timer and leaves
``{component: {"set", "get", "step"}, "(master)": {"total"}}`` in seconds per base step in
``profile``; the master's share is the loop's wall time minus every component's (scheduling, the
NaN check, recording, delayed-edge copies, and the timers' own call overhead). A run without it
runs the unwrapped operations: nothing of the profiler is in the loop.

``run --profile --no-fmi`` runs the scenario both ways (the no-FMI run writes the results, the FMU
run is only timed) and :func:`format_comparison` shows, per block, the FMU cost, the no-FMI cost
and their difference: what the FMI boundary (PythonFMU + ctypes + the FMU's own bookkeeping) costs
that block per step.
"""
from __future__ import annotations

import csv
import time as _time
from pathlib import Path
from typing import get_args

from orchestration.files import opened
from orchestration.master.kinds import TimedKind
from orchestration.master.observers import Observer, Operations, RunEnd, RunInfo

Profile = dict[str, dict[str, float]]
MASTER = "(master)"
_OPS: tuple[TimedKind, ...] = get_args(TimedKind)   # the columns: "set", "get", "step"


class Profiler(Observer):
    """Times every operation of the loop per component; ``profile`` is set at the end of the run."""

    def __init__(self) -> None:
        self.profile: Profile | None = None
        self.names: list[str] = []                      # the run's components, set at its start
        self._acc: dict[str, dict[str, float]] = {}     # seconds per component and operation

    def on_start(self, info: RunInfo) -> None:
        self.names = [c.name for c in info.structure.components]
        self._acc = {name: {"set": 0.0, "get": 0.0, "step": 0.0} for name in self.names}

    def instrument(self, ops: Operations) -> Operations:
        pc = _time.perf_counter
        out = Operations()
        for ci, kind, op in ops.a:
            d = self._acc[self.names[ci]]

            def wrapped(t, op=op, d=d, key=kind):
                a = pc()
                op(t)
                d[key] += pc() - a
            out.a.append((ci, kind, wrapped))
        for ci, setter, step in ops.b:
            d = self._acc[self.names[ci]]

            def wset(t, setter=setter, d=d):
                a = pc()
                setter(t)
                d["set"] += pc() - a

            def wstep(t, dt, step=step, d=d):
                a = pc()
                step(t, dt)
                d["step"] += pc() - a
            out.b.append((ci, wset if setter is not None else None, wstep))
        return out

    def on_plan_times(self, times: dict) -> None:
        """The C loop's timings of a chunk (the operations then run unwrapped, timed in C)."""
        for (ci, kind), s in times.items():
            self._acc[self.names[ci]][kind] += s

    def on_finish(self, end: RunEnd) -> None:
        # Per base step: each component's set/get/doStep time, and the master's own share (the
        # loop's wall time minus all of those: scheduling, NaN check, recording, delayed copies).
        prof: Profile = dict(self._acc)
        total = sum(v for d in self._acc.values() for v in d.values())
        prof[MASTER] = {"total": max(0.0, end.loop_wall - total)}
        self.profile = {name: {k: v / max(1, end.ticks) for k, v in d.items()} for name, d in prof.items()}


def _total(d: dict[str, float]) -> float:
    return sum(d.get(k, 0.0) for k in _OPS) if "total" not in d else d["total"]


def format_profile(profile: Profile, title: str = "") -> str:
    """The table printed at the end of ``run --profile`` (microseconds per base step)."""
    rows = [(name, d.get("set", 0.0), d.get("get", 0.0), d.get("step", 0.0)) for name, d in profile.items()
            if name != MASTER]
    master = profile.get(MASTER, {}).get("total", 0.0)
    total = sum(r[1] + r[2] + r[3] for r in rows) + master
    lines = [title] if title else []
    lines.append(f"{'component':<18} {'set us':>9} {'get us':>9} {'doStep us':>10} {'total us':>9} {'share':>6}")
    for name, s, g, d in rows:
        tot = s + g + d
        lines.append(f"{name:<18} {s*1e6:9.2f} {g*1e6:9.2f} {d*1e6:10.2f} {tot*1e6:9.2f} {100*tot/total if total else 0:5.1f}%")
    lines.append(f"{'(master loop)':<18} {'':>9} {'':>9} {'':>10} {master*1e6:9.2f} {100*master/total if total else 0:5.1f}%")
    lines.append(f"{'total per step':<18} {'':>9} {'':>9} {'':>10} {total*1e6:9.2f}")
    return "\n".join(lines)


def boundary_cost(fmu: Profile, nofmi: Profile) -> dict[str, dict[str, float]]:
    """Per component (and the master): FMU and no-FMI seconds per step, and their difference.

    Keys per row: ``fmu_set``, ``fmu_get``, ``fmu_step``, ``fmu_total``, the same with ``nofmi_``,
    and ``boundary`` = ``fmu_total - nofmi_total`` (negative only within timing noise).
    """
    out: dict[str, dict[str, float]] = {}
    for name in list(fmu) + [n for n in nofmi if n not in fmu]:
        a, b = fmu.get(name, {}), nofmi.get(name, {})
        row: dict[str, float] = {}
        if name != MASTER:
            for k in _OPS:
                row[f"fmu_{k}"] = a.get(k, 0.0)
                row[f"nofmi_{k}"] = b.get(k, 0.0)
        row["fmu_total"], row["nofmi_total"] = _total(a), _total(b)
        row["boundary"] = row["fmu_total"] - row["nofmi_total"]
        out[name] = row
    return out


def format_comparison(fmu: Profile, nofmi: Profile) -> str:
    """FMU run | no-FMI run | difference, microseconds per base step, one row per block."""
    cost = boundary_cost(fmu, nofmi)
    hdr = (f"{'':<18} {'FMU run':^31} | {'no-FMI run':^31} | {'FMI boundary':^19}\n"
           f"{'component':<18} {'set':>7} {'get':>7} {'doStep':>7} {'total':>7} | {'set':>7} {'get':>7} "
           f"{'doStep':>7} {'total':>7} | {'us/step':>8} {'FMU/py':>8}")
    lines = ["per-block cost, microseconds per base step", hdr]
    sums = [0.0, 0.0]
    for name, r in cost.items():
        if name == MASTER:
            continue
        ratio = r["fmu_total"] / r["nofmi_total"] if r["nofmi_total"] > 0 else float("inf")
        lines.append(f"{name:<18} " + " ".join(f"{r[f'fmu_{k}']*1e6:7.2f}" for k in _OPS)
                     + f" {r['fmu_total']*1e6:7.2f} | " + " ".join(f"{r[f'nofmi_{k}']*1e6:7.2f}" for k in _OPS)
                     + f" {r['nofmi_total']*1e6:7.2f} | {r['boundary']*1e6:8.2f} {ratio:8.1f}")
        sums[0] += r["fmu_total"]
        sums[1] += r["nofmi_total"]
    m = cost.get(MASTER, {"fmu_total": 0.0, "nofmi_total": 0.0, "boundary": 0.0})
    pad = " " * 31
    lines.append(f"{'(master loop)':<18} {pad[:23]} {m['fmu_total']*1e6:7.2f} | {pad[:23]} {m['nofmi_total']*1e6:7.2f} | "
                 f"{m['boundary']*1e6:8.2f}")
    ft, nt = sums[0] + m["fmu_total"], sums[1] + m["nofmi_total"]
    lines.append(f"{'total per step':<18} {pad[:23]} {ft*1e6:7.2f} | {pad[:23]} {nt*1e6:7.2f} | "
                 f"{(ft - nt)*1e6:8.2f} {ft / nt if nt > 0 else float('inf'):8.1f}")
    return "\n".join(lines)


def write_profile(profile: Profile, path: Path, nofmi: Profile | None = None) -> Path:
    """``profile.csv`` beside the results: seconds per base step; with ``nofmi``, both runs and the
    boundary cost per component."""
    with opened(path, "w", newline="") as fh:
        w = csv.writer(fh)
        if nofmi is None:
            w.writerow(["component", "set_s_per_step", "get_s_per_step", "dostep_s_per_step", "total_s_per_step"])
            for name, d in profile.items():
                if name == MASTER:
                    w.writerow([name, "", "", "", d.get("total", 0.0)])
                else:
                    w.writerow([name, d.get("set", 0.0), d.get("get", 0.0), d.get("step", 0.0), _total(d)])
            return path
        keys = [f"{m}_{k}" for m in ("fmu", "nofmi") for k in _OPS + ("total",)] + ["boundary"]
        w.writerow(["component"] + [f"{k}_s_per_step" for k in keys])
        for name, r in boundary_cost(profile, nofmi).items():
            w.writerow([name] + [r.get(k, "") for k in keys])
    return path
