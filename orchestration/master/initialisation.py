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


def initialise(st: SystemStructure, layout: ValueLayout, adapters: Sequence[ComponentAdapter], t0: float) -> None:
    """Run initialisation mode's operations on ``adapters`` (one per component, all in
    initialisation mode), then leave initialisation mode on every one, in component order."""
    ext = layout.ext
    record = run_status()
    for ci, kind, names in st.init_ops:
        a = adapters[ci]
        record.at(st.components[ci].name, f"{kind} in initialisation mode", t0)
        if kind == "set":
            setter = a.make_set(names, ext, layout.sources(ci, names, True))
            layout.with_transforms(ci, names, True, setter)(t0)
            continue
        got = np.zeros(len(names))
        a.make_get(names, got, 0, len(names))(t0)
        bad = np.flatnonzero(~np.isfinite(got))
        if len(bad):
            raise SimulationError(st.components[ci].name, t0,
                                  f"output is {got[bad[0]]} (NaN/Inf) in initialisation mode", names[bad[0]])
        ext[[layout.pos[(ci, n)] for n in names]] = got
    for _ci, _kind, op in string_transfers(st.components, adapters):
        op(t0)
    for a in adapters:
        a.exit_initialization(t0)
