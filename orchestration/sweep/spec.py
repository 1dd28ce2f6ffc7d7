"""What a sweep is, as plain data: its axes, metrics and planned runs, and the error of a bad file.

:func:`orchestration.sweep.load.load_sweep` builds a :class:`Sweep` from a sweep file; everything
downstream (the runners, the store, the summary) reads only these objects. The file format is
described in docs/sweeps.md.
"""
from __future__ import annotations

import dataclasses
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np

from orchestration.errors import ScenarioError

#: How an axis gives its values: listed or on a grid, or drawn at random (seeded per run).
GridKind = Literal["values", "linspace", "range"]
RandomKind = Literal["uniform", "normal", "integers"]
AxisKind = Literal[GridKind, RandomKind]
GRID_KINDS: tuple[GridKind, ...] = get_args(GridKind)
RANDOM_KINDS: tuple[RandomKind, ...] = get_args(RandomKind)
AXIS_KINDS: tuple[AxisKind, ...] = GRID_KINDS + RANDOM_KINDS
#: How one run of a sweep ended, as its record says.
RunStatus = Literal["ok", "failed", "crashed", "timeout"]
STATUSES: tuple[RunStatus, ...] = get_args(RunStatus)
#: Runs served by one runner process before it is replaced (docs/fmi-notes.md, defect C: every PythonFMU
#: instantiation leaks; measured here about 0.3 MB per 100 instantiations, see `make bench`).
RUNS_PER_PROCESS = 50


class SweepError(ScenarioError):
    """A sweep file (or the scenario it names) is wrong; ``problems`` lists every problem."""


@dataclass(frozen=True)
class Axis:
    """One varied parameter: ``name`` is "comp.param" or "stop"."""

    name: str
    kind: AxisKind
    spec: Any                      # as written in the file
    values: tuple = ()             # the grid values (grid kinds only)

    @property
    def random(self) -> bool:
        return self.kind in RANDOM_KINDS

    def draw(self, seed: int, sample: int) -> Any:
        """This parameter's value in random sample ``sample`` (depends on nothing else)."""
        rng = np.random.default_rng([seed, sample, zlib.crc32(self.name.encode())])
        a, b = self.spec
        if self.kind == "uniform":
            return float(rng.uniform(a, b))
        if self.kind == "normal":
            return float(rng.normal(a, b))
        return int(rng.integers(a, b))


@dataclass(frozen=True)
class MetricSpec:
    name: str
    fn: str                        # a key of METRICS or "components.module:function"
    signals: tuple[str, ...]       # built-in: one signal; dotted: the signals passed after t
    reference: str | float | None = None
    window: tuple[float, float] | None = None
    band: float | None = None
    args: dict = field(default_factory=dict)
    time: bool = True              # dotted: pass the sample times first

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["signals"] = list(self.signals)
        d["window"] = list(self.window) if self.window else None
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "MetricSpec":
        return cls(d["name"], d["fn"], tuple(d["signals"]), d.get("reference"),
                   tuple(d["window"]) if d.get("window") else None, d.get("band"), dict(d.get("args") or {}),
                   bool(d.get("time", True)))


@dataclass(frozen=True)
class Run:
    index: int                     # position in the plan (the ``run`` column of the index)
    params: dict                   # varied name -> value, in file order
    group: int                     # grid point (runs of one grid point differ in random draws only)
    key: str                       # fingerprint; the result files are runs/<key>.npz|json

    @property
    def overrides(self) -> dict:
        return {k: v for k, v in self.params.items() if k != "stop"}


@dataclass(kw_only=True)
class SweepOptions:
    """The ``[sweep]`` table: how every run of the sweep is made (defaults as in docs/sweeps.md)."""

    scenario: Path | None = None   # resolved; None only while a file is being checked
    stop: float | None = None      # s, as written (an int stays an int: it is part of the run keys)
    no_fmi: bool = False
    combine: str = "grid"          # "grid" or "zip"
    samples: int = 1
    seed: int = 0
    runs_per_process: int = RUNS_PER_PROCESS
    timeout: float | None = None   # s


@dataclass(kw_only=True)
class Sweep(SweepOptions):
    """A checked sweep file: its options, the scenario's time span, the axes and metrics, and the
    planned runs with their keys."""

    source: Path
    title: str
    scenario_start: float
    scenario_stop: float
    axes: list[Axis]
    metrics: list[MetricSpec]
    runs: list[Run]
    metrics_key: str
    source_hash: str
