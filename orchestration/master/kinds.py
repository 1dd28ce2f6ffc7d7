"""The master's string-tagged kinds, as ``Literal`` types, and the entries of a tick's plan.

Each kind is written once here; the tuples of allowed values that the validation lists in its
messages are read off the same types (``typing.get_args``), so the two cannot drift apart.
Nothing here imports the rest of the master.
"""
from __future__ import annotations

from typing import Literal, NamedTuple, get_args

#: The coupling algorithm of ``[simulation].algorithm`` (and ``--algorithm``).
Algorithm = Literal["gauss-seidel", "jacobi"]
ALGORITHMS: tuple[Algorithm, ...] = get_args(Algorithm)

#: What feeds an input: an output of the same tick, an output of the previous tick (an explicit
#: delayed edge), or a fixed value.
SourceKind = Literal["output", "delayed", "fixed"]

#: An operation of phase A or of initialisation mode: set a component's inputs, or get its outputs.
OpKind = Literal["set", "get"]
#: An operation as the observers see it (the profiler's columns): phase A's, or phase B's step.
TimedKind = Literal["set", "get", "step"]

#: The tick loop that ran (``RunResult.loop``): the C executor or Python; "" before a run.
LoopKind = Literal["c", "python", ""]


class PlanOp(NamedTuple):
    """One operation of phase A or of initialisation mode: ``kind`` the inputs or outputs
    ``names`` of component ``comp`` (one batched call per entry)."""

    comp: int
    kind: OpKind
    names: list[str]


class StepEntry(NamedTuple):
    """Phase B for component ``comp``: set ``inputs`` (those not set in phase A), then step."""

    comp: int
    inputs: list[str]
