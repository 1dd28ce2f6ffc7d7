"""The contract of a component behind the master's loop: :class:`ComponentAdapter`.

Three kinds of object keep it, and the loop cannot tell them apart:

- an FMU co-simulation instance (:class:`~orchestration.fmi.instance.Fmu2Instance`,
  ``Fmu3Instance``, ``Fmu1Instance``, over :class:`~orchestration.fmi.instance.FmuInstance`);
- a model-exchange FMU integrated by the master's own solver
  (:class:`~orchestration.fmi.me_slot.ModelExchangeSlot`, as ``ModelExchangeInstance``);
- a block's Python class with ``--no-fmi`` (``_PyComponent`` in ``master/execution.py``), the
  twin of the block's FMU without any FMI.

It sits here, below the master, so that both the FMI side and the master can name it.
"""
from __future__ import annotations

from typing import Any, Callable, Protocol, runtime_checkable

import numpy as np

#: ``op(t)``: one batched set or get of the values of one component at time t.
ValueOp = Callable[[float], None]
#: ``op(t, dt)``: the component's step from t to t + dt.
StepOp = Callable[[float, float], None]


@runtime_checkable
class ComponentAdapter(Protocol):
    """One component of a run, as the master's loop drives it.

    The call order, which every adapter may rely on (``master/execution.py`` keeps it):

    1. **Construction and opening**, before anything else: an FMU is extracted, instantiated,
       given its parameters and put into initialisation mode (``open_fmu``: the adapter is in the
       run's list before it is instantiated, so one whose opening fails is still closed); a
       Python block is built from its parameters in its constructor.
    2. **Building the operations**: ``make_set`` and ``make_get`` for a fixed list of variable
       names each, ``make_step`` without arguments. They resolve the names once and return the
       closures the loop calls. They are built for initialisation mode first, then again for
       the loop's ticks (for tick 0 apart from the later ticks when a delayed edge reads its
       initial value at tick 0).
    3. **Initialisation mode**: the connected inputs are set and the outputs got at ``t0`` along
       the dependency order (``master/initialisation.py``), then ``exit_initialization(t0)`` is
       called once on every adapter, in component order.
    4. **Ticks** k = 0, 1, ..., t = t0 + k h: phase A runs the gets and sets of the schedule at t;
       phase B sets each component's inputs and calls its step op ``(t, h)``. The last tick runs
       phase A only. A value op or step op raises
       :class:`~orchestration.errors.SimulationError` (or ``ModelTerminated`` for an FMU that
       asks to end the run) naming the component and the time; after that, only ``close``.
    5. **Closing**: ``close(failed)`` exactly once, in the run's ``finally``, whatever happened
       before (also after a failed opening); ``failed`` says whether the run failed. An FMU that
       returned Fatal is not called into again, not even to be freed.

    ``name`` is the component's name in the scenario, ``cs`` its ``CompStructure`` (its
    interface ``cs.itf``, parameters and settings).
    """

    name: str
    cs: Any

    def make_set(self, names: list[str], ext: np.ndarray, src: np.ndarray) -> ValueOp:
        """``op(t)`` setting the inputs ``names`` to ``ext[src]`` (one value each, in order)."""
        ...

    def make_get(self, names: list[str], ext: np.ndarray, lo: int, hi: int) -> ValueOp:
        """``op(t)`` getting the outputs ``names`` into ``ext[lo:hi]``."""
        ...

    def make_step(self) -> StepOp:
        """``op(t, dt)``: the communication step from t to t + dt."""
        ...

    def exit_initialization(self, t0: float) -> None:
        """Leave initialisation mode, once every connected input holds its source's value."""
        ...

    def close(self, failed: bool) -> None:
        """Release the component (never raises for a release the run does not need)."""
        ...
