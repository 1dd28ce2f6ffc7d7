"""The Python loop's ticks (the reference the C loop of :mod:`orchestration.master.cloop` matches
bit for bit): spans of ticks between two observer calls, the last tick, the recorded rows.

One tick k (t = t0 + k*h): phase A's sets and gets in dependency order, the NaN/Inf check of every
value got, the row (every ``every`` ticks), phase B's late sets and doSteps, the delayed copies. A
span ends at ``k_end`` or, earlier, after the tick that passes its wall-clock bound, so the
observers answer quickly whatever a component's speed (issue 24).
"""
from __future__ import annotations

import math
import time as _time
from typing import Callable, NamedTuple

import numpy as np

from orchestration.master.observers import Operations
from orchestration.master.structure import CompStructure
from orchestration.runstatus import RunStatus


def unpacked(ops: Operations, comps: list[CompStructure], multirate: bool) -> tuple[list, list]:
    """Phase A and B as the span functions iterate them: bare calls at a single rate, with each
    component's step multiple when some component steps less often."""
    if not multirate:
        return [op for _ci, _kind, op in ops.a], [(setter, step) for _ci, setter, step in ops.b]
    return ([(comps[ci].step_multiple, op) for ci, _kind, op in ops.a],
            [(comps[ci].step_multiple, setter, step) for ci, setter, step in ops.b])


class Context(NamedTuple):
    """What the span functions read, unpacked into local variables once per chunk."""

    t0: float
    h: float
    n: int                          # ticks of the run (the last one is _last_tick's)
    ext: np.ndarray                 # every value (ValueLayout)
    outs: np.ndarray                # the outputs got this tick: a view of ext
    nonfinite: Callable             # t -> the NaN/Inf error, or None
    rec: Callable                   # (k, t, values) of a recorded tick
    every: int                      # record every `every` ticks
    rec_pos: np.ndarray
    prev_dst: np.ndarray | None     # delayed copies (None: no delayed edge)
    prev_src: np.ndarray
    at: list                        # at[0]: the tick an exception left


def span(k, k_end, pa, pb, ctx, wall_end=math.inf):
    """Ticks k .. k_end - 1 of a single-rate loop (every component steps every tick), or fewer once
    the clock passes ``wall_end`` (``time.perf_counter``); returns the next tick to run."""
    t0, h, _n, ext, outs, nonfinite, rec, every, rec_pos, prev_dst, prev_src, at = ctx
    isfinite, clock = math.isfinite, _time.perf_counter
    try:
        for k in range(k, k_end):
            t = t0 + k * h
            for op in pa:
                op(t)
            if not isfinite(outs.sum()):
                err = nonfinite(t)
                if err is not None:
                    raise err
            if k % every == 0:
                rec(k, t, ext[rec_pos])
            for setter, step in pb:
                if setter is not None:
                    setter(t)
                step(t, h)
            if prev_dst is not None:
                ext[prev_dst] = ext[prev_src]
            if clock() > wall_end:
                return k + 1
    except BaseException:
        at[0] = k
        raise
    return k_end


def span_multirate(k, k_end, pa, pb, ctx, wall_end=math.inf):
    """Ticks k .. k_end - 1 where a component with step multiple m steps every m-th tick (its last
    step is shorter when the stop time is not a multiple of m*h); fewer once the clock passes
    ``wall_end``. Returns the next tick to run."""
    t0, h, n, ext, outs, nonfinite, rec, every, rec_pos, prev_dst, prev_src, at = ctx
    isfinite, clock = math.isfinite, _time.perf_counter
    try:
        for k in range(k, k_end):
            t = t0 + k * h
            for m, op in pa:
                if k % m == 0:
                    op(t)
            if not isfinite(outs.sum()):
                err = nonfinite(t)
                if err is not None:
                    raise err
            if k % every == 0:
                rec(k, t, ext[rec_pos])
            for m, setter, step in pb:
                if k % m == 0:
                    if setter is not None:
                        setter(t)
                    step(t, min(m, n - k) * h)
            if prev_dst is not None:
                ext[prev_dst] = ext[prev_src]
            if clock() > wall_end:
                return k + 1
    except BaseException:
        at[0] = k
        raise
    return k_end


def last_tick(t, pa, ctx, recs, multirate) -> None:
    """Phase A and the row of the last tick, recorded by every recording observer."""
    for item in pa:
        m, op = item if multirate else (1, item)
        if ctx.n % m == 0:
            op(t)
    if not math.isfinite(ctx.outs.sum()):
        err = ctx.nonfinite(t)
        if err is not None:
            raise err
    record(ctx.n, t, ctx, recs)


def record(k, t, ctx, recs) -> None:
    """The row of tick ``k`` (the last, or an early end's), recorded by every recording observer."""
    values = ctx.ext[ctx.rec_pos]
    for o in recs:
        o.on_record(k, t, values)


def with_status(ops: Operations, comps: list[CompStructure], record: RunStatus) -> Operations:
    """The operations of an FMU run on the Python loop, each writing what it calls into the run's
    status record first (the C loop writes it itself), so that a supervisor can name the FMU call
    a dead or stuck process was in."""
    cells = record.cells

    def marked(op, where, two):
        if two:
            def step(t, dt):
                cells[0] = where
                cells[1] = t
                op(t, dt)
            return step

        def one(t):
            cells[0] = where
            cells[1] = t
            op(t)
        return one

    def call(op, kind):
        plan = getattr(op, "plan", None)
        return plan[-1].call if plan else f"its {kind} operation"

    out = Operations()
    for ci, kind, op in ops.a:
        where = float(record.index(comps[ci].name, call(op, kind)))
        out.a.append((ci, kind, marked(op, where, False)))
    for ci, setter, step in ops.b:
        name = comps[ci].name
        s = None if setter is None else marked(setter, float(record.index(name, call(setter, "set"))), False)
        out.b.append((ci, s, marked(step, float(record.index(name, call(step, "step"))), True)))
    return out
