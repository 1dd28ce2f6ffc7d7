"""How the tick's operations of isolated components are linked before a run (master/isolated.py):
the gets a step prefetches, the steps that run in their get's exchange, the group of steps that
are posted without waiting and waited for together. Called by the Execution."""
from __future__ import annotations

from typing import Any

from orchestration.master.isolated import Group, IsolatedComponent, link_group
from orchestration.runstatus import status as run_status


def link_operations(run: Any, first, rest) -> Group | None:
    """Link the isolated components' operations of tick 0 (``first``) and of the later ticks
    (``rest``) of ``run`` (an Execution); the group of their steps, None without any."""
    members: list[tuple[IsolatedComponent, int]] = []
    tcell = run_status().address() + 8      # the time cell: the tick the loops are running
    comps = run.st.components
    for ci, _setter, _step in rest.b:
        a = run.adapters[ci]
        if isinstance(a, IsolatedComponent):   # its step fetches the next gets
            a.prefetch(rest, ci)
            members.append((a, comps[ci].step_multiple))
    for ops in ((first, rest) if rest is not first else (first,)):
        for ci, setter, step in ops.b:     # a feedthrough one's step runs in its get's exchange
            a = run.adapters[ci]
            if isinstance(a, IsolatedComponent):
                a.run_ahead(ops, ci, setter, step, (run.t0, run.h, run.n_ticks, comps[ci].step_multiple), tcell)
    # their steps are posted without waiting and waited for together (master/isolated.py)
    return link_group(members, run.t0, run.h)


def end_ahead(adapters) -> None:
    """The run ends early (phase A of its last tick only): no isolated step runs ahead any more."""
    for a in adapters:
        if isinstance(a, IsolatedComponent):
            a.end_ahead()
