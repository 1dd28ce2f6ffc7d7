"""Initialisation mode of a run: every connected value flows along the connections before tick 0.

Each component has been instantiated, given its parameters and put into initialisation mode
(``open``); the structure's ``init_ops`` (:func:`~orchestration.master.ordering.initial_operations`)
then set every input from the output that drives it, in dependency order, reading each output
once its feedthrough inputs hold their values; last, every component leaves initialisation mode.
So every input at t0 agrees with its source, in Gauss-Seidel and Jacobi alike, as libcosim and
OMSimulator start a run, instead of holding the FMU's own start value. A fixed input gets its
value here too, a delayed edge its ``initial`` value, a transformed connection its transformed
value. String connections are transferred once after the numbers (as in a tick, they take no
part in the ordering).

The operations are built on the same ``make_set`` / ``make_get`` of the adapters as the loop's
(an FMU instance, a model-exchange slot, or a block's Python class with ``--no-fmi``), so the FMU
and no-FMI runs start alike. The values read are put where the loop keeps them
(:class:`~orchestration.master.layout.ValueLayout`); tick 0 reads them again after the exit.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from orchestration.errors import SimulationError
from orchestration.fmi.adapter import ComponentAdapter
from orchestration.master.layout import ValueLayout
from orchestration.master.strings import string_transfers
from orchestration.master.structure import SystemStructure
from orchestration.runstatus import status as run_status


def initialise(st: SystemStructure, layout: ValueLayout, adapters: Sequence[ComponentAdapter], t0: float,
               loop_stats=None) -> None:
    """Run initialisation mode's operations on ``adapters`` (one per component, all in
    initialisation mode), then leave initialisation mode on every one, in component order.
    Where the structure has algebraic loops, their span of operations is solved
    (master/loopexec.py; ``loop_stats`` counts the iterations)."""
    ops = [(ci, kind, _init_op(st, layout, adapters, ci, kind, names, t0)) for ci, kind, names in st.init_ops]
    if st.loops is not None:
        from orchestration.master.loopexec import LoopStats, solving
        from orchestration.master.loopjac import directional_jacobian
        lo, hi = st.loops.init_span
        jac = directional_jacobian(st.loops, st.init_ops[lo:hi], layout, list(adapters), st.components, True)
        ops = solving(ops, st.loops, st.loops.init_span, layout.ext, [layout.pos[t] for t in st.loops.tears],
                      [c.name for c in st.components], loop_stats if loop_stats is not None else LoopStats(),
                      jacobian=jac)
    for _ci, _kind, op in ops:
        op(t0)
    for _ci, _kind, op in string_transfers(st.components, adapters):
        op(t0)
    for a in adapters:
        a.exit_initialization(t0)


def _init_op(st: SystemStructure, layout: ValueLayout, adapters: Sequence[ComponentAdapter], ci: int, kind: str,
             names: list[str], t0: float):
    """One set or get of initialisation mode, as ``op(t)``."""
    ext, a, record = layout.ext, adapters[ci], run_status()
    where = st.components[ci].name
    if kind == "set":
        setter = layout.with_transforms(ci, names, True, a.make_set(names, ext, layout.sources(ci, names, True)))

        def set_op(t: float) -> None:
            record.at(where, "set in initialisation mode", t)
            setter(t)
        return set_op
    got = np.zeros(len(names))
    getter = a.make_get(names, got, 0, len(names))
    dst = [layout.pos[(ci, n)] for n in names]

    def get_op(t: float) -> None:
        record.at(where, "get in initialisation mode", t)
        getter(t)
        bad = np.flatnonzero(~np.isfinite(got))
        if len(bad):
            raise SimulationError(where, t, f"output is {got[bad[0]]} (NaN/Inf) in initialisation mode", names[bad[0]])
        ext[dst] = got
    return get_op
