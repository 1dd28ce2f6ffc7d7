"""What a run produced: :class:`RunResult` (the recorded table, how the run ended, what ran)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from orchestration.errors import SimulationError
from orchestration.master.kinds import LoopKind

if TYPE_CHECKING:  # pragma: no cover
    from orchestration.master.structure import SystemStructure


@dataclass(kw_only=True)
class RunResult:
    """What a run produced: the recorded table (also on disk when an out_dir was given).

    Built by keyword only: twenty fields, most of them optional, are too many to pass by position."""

    columns: list[str]                       # "time", "comp.var" ... (units in ``units``)
    table: np.ndarray                        # (rows, columns)
    units: dict[str, str]                    # column -> unit: "time" -> "s", "" for a column without one
    ok: bool
    error: SimulationError | None
    scenario: str
    csv_path: Path | None = None
    npz_path: Path | None = None
    files: dict[str, Path] = field(default_factory=dict)   # format -> file written ("csv", "npz", "mat", "h5")
    wall_time: float = 0.0
    steps: int = 0
    sim_time: float = 0.0
    profile: dict[str, dict[str, float]] | None = None
    setup_time: float = 0.0                  # s of wall_time spent before the first tick (loading, instantiation)
    structure: SystemStructure | None = None  # what ran (its scenario: ``structure.scenario``)
    terminated: SimulationError | None = None  # an FMU asked to end the run early: a clean end, ``ok`` stays True
    strings: dict[str, list[tuple[float, str]]] | None = None   # recorded String outputs: (t, text) at each change
    loop: LoopKind = ""                      # the tick loop that ran: "c" or "python" (master/cloop.py)
    loop_note: str | None = None             # why not the C loop (None when it ran)
    loop_callbacks: str | None = None        # on the C loop: the operations it calls back in Python, and why
    log: dict | None = None                  # the FMUs' log messages: counts by status, the last kept (fmi/logs.py)
    coupling: dict | None = None             # the loop solver's counts and the step retries (run.json "coupling")

    @property
    def termination_note(self) -> str | None:
        """The sentence that says an FMU ended the run early, or None."""
        e = self.terminated
        if e is None:
            return None
        end = self.time[-1] if len(self.table) else e.time
        return (f"{e.component} asked to end the simulation in its step from t = {e.time:.6g} s ({e.message}): "
                f"the run ended there cleanly at t = {end:.6g} s, every row kept")

    @property
    def loop_text(self) -> str:
        """The loop that ran, in words (``run --profile`` prints it)."""
        if self.loop != "c":
            return f"Python ({self.loop_note})"
        return f"C executor, {self.loop_callbacks}" if self.loop_callbacks else "C executor"

    @property
    def time(self) -> np.ndarray:
        return self.table[:, 0]

    @property
    def data(self) -> np.ndarray:
        """The table as a NumPy structured array, ``time`` first."""
        dt = np.dtype([(c, "f8") for c in self.columns])
        out = np.empty(self.table.shape[0], dtype=dt)
        for i, c in enumerate(self.columns):
            out[c] = self.table[:, i]
        return out

    def signal(self, name: str) -> np.ndarray:
        """(N,) for a scalar ``comp.var``, (N, n) for a vector port ``comp.x`` (x[1]..x[n])."""
        if name in self.columns:
            return self.table[:, self.columns.index(name)]
        idx = []
        k = 1
        while f"{name}[{k}]" in self.columns:
            idx.append(self.columns.index(f"{name}[{k}]"))
            k += 1
        if not idx:
            raise KeyError(f"no recorded signal {name!r}; recorded: {', '.join(self.columns[1:])}")
        return self.table[:, idx]

    def to_pandas(self):
        """The table as a ``pandas.DataFrame``: the columns named as ``columns`` (``time`` is the
        index), the units in ``df.attrs["units"]``. pandas is optional (the ``pandas`` extra)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("RunResult.to_pandas() needs pandas, which is not installed: "
                              "pip install 'marine-fmu[pandas]' (or pip install pandas)") from None
        df = pd.DataFrame(self.table[:, 1:], columns=list(self.columns[1:]),
                          index=pd.Index(self.table[:, 0], name=self.columns[0]))
        df.attrs["units"] = dict(self.units)
        return df

    @property
    def real_time_factor(self) -> float:
        return self.sim_time / self.wall_time if self.wall_time > 0 else math.inf
