"""The master's ticks in C (issue 14): one run's operations compiled into a plan of FMI calls.

:class:`CTicks` runs the same ticks as the Python span functions of
:mod:`orchestration.master.execution`, in ``orchestration/fmi/_fmiplan.c``: every set, get and
doStep of a chunk of ticks without a Python object in between, the recorded rows written into a
preallocated array, back to Python at each chunk's end (for the CSV, the progress bar, Ctrl-C and
the time budget) and at the first failure, which Python then reports exactly as its own loop
would (the same SimulationError, every row before it delivered).

An operation that carries a ``plan`` (a list of :class:`~orchestration.fmi.calls.PlanCall`: what
its closure calls, built by the call paths, ``fmi/typed.py`` and, for a transformed connection,
``master/layout.py``) runs as those calls; one without (a String connection or recorded String,
a model-exchange component) is called from C as its Python closure, with the GIL held, and what
it raises is raised as the Python loop raises it; :meth:`CTicks.callback_note` names those
operations and why each has no plan (``run.json``: ``loop_callbacks``; ``--profile`` prints it).
So every FMU run takes the C loop, except where :func:`unsupported` says why not (``run.json``:
``loop``, ``loop_note``; ``--profile`` prints it): ``MARINE_FMU_LOOP=python``, a C module that was not compiled, the no-FMI mode (the
reference of the benchmarks' FMU/no-FMI ratio, kept on the Python loop on purpose), or an
observer that wraps the operations itself and cannot take the C loop's timings instead (the
profiler can).
"""
from __future__ import annotations

import ctypes
import math
import os
from typing import Any, Callable

import numpy as np

from orchestration.errors import ModelTerminated, UsageError
from orchestration.fmi.calls import COPY, GET, ITEMS, LINEAR, MAP, MTYPES, PYTHON, PYTHON_STEP, SET, STEP, PlanCall
from orchestration.fmi.typed import wide_error
from orchestration.master.observers import Observer, Operations, overrides
from orchestration.runstatus import status as run_status

try:
    from orchestration.fmi import _fmiplan
except ImportError:  # no C compiler at install time: the Python loop gives the same results
    _fmiplan = None

LOOP_ENV = "MARINE_FMU_LOOP"
LOOPS = ("c", "python")
DONE, STATUS, NONFINITE, RAISED, TERMINATE, WIDE, ROWS, ITEM = range(8)


def plan_module():
    """The optional C module of the tick loop, or None where it was not compiled."""
    return _fmiplan


def wanted() -> str:
    """The loop asked for in the environment (``MARINE_FMU_LOOP``: ``c``, the default, where it
    applies; ``python`` always the Python loop)."""
    want = os.environ.get(LOOP_ENV, "c")
    if want not in LOOPS:
        raise UsageError(f"{LOOP_ENV}: expected one of {', '.join(LOOPS)}, got {want!r}")
    return want


#: Why an operation is called back as its Python closure, where the closure does not say
#: (an operation that has no plan may say why in ``python_only``).
NO_PLAN = "no C plan"

NO_FMI = ("the no-FMI mode runs on the Python loop: it is the reference the FMU/no-FMI ratio of the "
          "benchmarks is measured against")


def unsupported(observers: list[Observer], no_fmi: bool = False) -> str | None:
    """Why a run cannot take the C loop (None: it can). Every operation of an FMU run can: one
    without a plan of its own is called back from C as its Python closure."""
    if wanted() == "python":
        return f"{LOOP_ENV}=python"
    if _fmiplan is None:
        return "the C module orchestration.fmi._fmiplan was not compiled"
    if no_fmi:
        return NO_FMI
    for o in observers:
        if overrides(o, "instrument") and not overrides(o, "on_plan_times"):
            return f"the observer {type(o).__name__} wraps the operations"
    return None


class CTicks:
    """The plan of one run and its chunks: ``span(k, k_end)`` runs ticks k .. k_end - 1 (raising
    the run's SimulationError at a failure), ``last(k)`` phase A of the last tick.

    ``first`` and ``rest``: the operations of tick 0 and of later ticks (the same object when no
    edge is delayed); ``ctx``: what the Python span functions read (execution._Context);
    ``recs``: the recording observers; ``timers``: the observers that take per-call times."""

    def __init__(self, first: Operations, rest: Operations, comps, ctx, recs: list[Observer],
                 timers: list[Observer]):
        self.ctx, self.recs, self.timers = ctx, recs, timers
        self.comp_names = [c.name for c in comps]
        self.calls: list[PlanCall] = []
        self.owner: list[tuple[int, str]] = []        # (component index, "set"|"get"|"step") per call
        # (component, kind, why) of each operation called back as its Python closure
        self.callbacks: list[tuple[str, str, str]] = []
        self.n_ops = 0
        ops = []
        for (ci, kind, op), (_ci, _kind, op0) in zip(rest.a, first.a):
            ops += self._add(ci, kind, op, op0, comps[ci].step_multiple)
        n_a = len(ops)
        for (ci, setter, step), (_ci, setter0, step0) in zip(rest.b, first.b):
            m = comps[ci].step_multiple
            if setter is not None:
                ops += self._add(ci, "set", setter, setter0, m)
            ops += self._add(ci, "step", step, step0, m)
        record = run_status()
        self.record = record
        self.progress = record.progress()     # in the status record: a supervisor reads it
        self.times = np.zeros(len(ops)) if timers else None
        self.rows = np.zeros((0, 1 + len(ctx.rec_pos)))
        release_all = not any(pc.hold_gil for pc in self.calls)
        prev_dst = ctx.prev_dst if ctx.prev_dst is not None else np.zeros(0, dtype=np.intp)
        self._arrays = [ctx.ext, ctx.rec_pos, ctx.prev_src, prev_dst, self.progress, self.times]
        # Before each call the plan writes its number (from status_base) and the tick's time into
        # the run's status record, which a supervisor reads if the process dies or hangs there.
        base = record.extend([(self.comp_names[ci], pc.call) for (ci, _kind), pc in zip(self.owner, self.calls)])
        self.plan = _fmiplan.Plan(
            tuple(ops), n_a, ctx.ext.ctypes.data, ctx.outs.shape[0], ctx.n, ctx.t0, ctx.h, ctx.every,
            ctx.rec_pos.ctypes.data, len(ctx.rec_pos), ctx.prev_src.ctypes.data, prev_dst.ctypes.data,
            len(prev_dst), release_all, rest is not first, self.progress.ctypes.data,
            None if self.times is None else self.times.ctypes.data, (self._arrays, self.calls, first, rest, record),
            record.address(), float(base))
        self.k0 = self.delivered = 0
        self.rows_shared = False
        self.stopped_at = -1               # the call the plan stopped at

    def _add(self, ci: int, kind: str, op: Callable, op0: Callable, m: int) -> list[tuple]:
        """The plan's tuples of one operation (``op0``: the same operation at tick 0). One without
        a plan of its own is called back as its Python closure (op0 at tick 0, op later)."""
        plan, plan0, why = _plans(op, op0, kind)
        out = []
        for pc, pc0 in zip(plan, plan0):
            self.calls.append(pc)
            self.owner.append((ci, kind))
            out.append(_encode(pc, pc0, m) + (ci, int(kind == "set")))
        self.n_ops += 1
        if why is not None:
            self.callbacks.append((self.comp_names[ci], kind, why))
        return out

    def callback_note(self) -> str | None:
        """Which operations run as Python closures called back from C, and why, e.g. ``"3 of 9
        operations called back in Python: me set, get, step (model exchange)"``; None where every
        operation runs as its plan."""
        if not self.callbacks:
            return None
        kinds: dict[tuple[str, str], list[str]] = {}
        for name, kind, why in self.callbacks:
            kinds.setdefault((name, why), []).append(kind)
        parts = [f"{name} {', '.join(ks)} ({why})" for (name, why), ks in kinds.items()]
        return f"{len(self.callbacks)} of {self.n_ops} operations called back in Python: {'; '.join(parts)}"

    def span(self, k: int, k_end: int, max_wall: float = math.inf) -> int:
        """Ticks k .. k_end - 1, or fewer once ``max_wall`` seconds have passed; the next tick to run."""
        every = self.ctx.every
        need = (k_end - k) // every + 1
        if self.rows.shape[0] < need:
            n_rows, width = max(need, 2 * self.rows.shape[0]), self.rows.shape[1]
            # in the block shared with a supervisor where there is one and the chunk fits: the rows
            # of a chunk in which the process dies are then not lost (runstatus.chunk_rows)
            shared = self.record.rows_array(n_rows, width)
            self.rows = shared if shared is not None else np.zeros((n_rows, width))
            self.rows_shared = shared is not None
        self.k0, self.delivered = k, 0
        self.record.chunk(k, every, self.rows_shared)
        reason, k_stop, op, status, elem, exc = self.plan.run(k, k_end, self.rows, False, max_wall)
        self.deliver()
        self._time()
        if reason != DONE:
            self.ctx.at[0] = k_stop
            self._raise(reason, k_stop, op, status, elem, exc)
        return k_stop

    def last(self, k: int) -> None:
        """Phase A of tick ``k`` (the last) and its non-finite check; the caller records it."""
        self.k0, self.delivered = k, 0
        reason, k_stop, op, status, elem, exc = self.plan.run(k, k + 1, self.rows, True, math.inf)
        self._time()
        if reason != DONE:
            self._raise(reason, k_stop, op, status, elem, exc)

    def deliver(self) -> None:
        """The rows written so far in this chunk to the recording observers (also called by the
        time budget's watchdog while the loop is stuck inside an FMU call)."""
        n_rows, done = int(self.progress[0]), self.delivered
        if n_rows <= done:
            return
        self.delivered = n_rows
        every = self.ctx.every
        first = (-(-self.k0 // every) + done) * every
        ticks = np.arange(first, first + (n_rows - done) * every, every)
        rows = self.rows[done:n_rows]
        for o in self.recs:
            if o.interval == every:
                o.on_records(ticks, rows)
            else:
                keep = ticks % o.interval == 0
                o.on_records(ticks[keep], rows[keep])

    def _time(self) -> None:
        if self.times is None:
            return
        per: dict[tuple[int, str], float] = {}
        for (ci, kind), s in zip(self.owner, self.times):
            per[(ci, kind)] = per.get((ci, kind), 0.0) + float(s)
        self.times[:] = 0.0
        for o in self.timers:
            o.on_plan_times(per)

    def finish(self, k: int, stopper: int) -> None:
        """An early end (component ``stopper``'s doStep at tick ``k`` asked to end the simulation,
        see Execution._end_early): the rest of phase B of tick k, then phase A of tick k + 1
        without the stopper's sets; the caller records its row."""
        reason, k_stop, op, status, elem, exc = self.plan.finish(k, self.stopped_at, stopper)
        self._time()
        if reason != DONE:
            self.ctx.at[0] = k_stop
            self._raise(reason, k_stop, op, status, elem, exc)

    def _raise(self, reason: int, k: int, op: int, status: int, elem: int, exc) -> None:
        self.stopped_at = op
        t = self.ctx.t0 + k * self.ctx.h
        if reason == NONFINITE:
            err = self.ctx.nonfinite(t)
            if err is not None:
                raise err
            raise RuntimeError(f"the C loop found a non-finite output at t = {t:g} that the layout does not see")
        if reason == ROWS:
            raise RuntimeError(f"the C loop's row buffer was too small at tick {k} (a bug of cloop.CTicks)")
        if reason == ITEM:
            raise self.calls[op].inst.error(t, k)
        raise_call_error(self.calls[op], reason, t, status, elem, exc, f"at tick {k}")


def raise_call_error(pc: PlanCall, reason: int, t: float, status: int, elem: int, exc, where: str = "") -> None:
    """Raise what the Python loop raises where the plan's call ``pc`` stopped it at time ``t``
    (also for the calls an isolated component's helper process runs, master/isolated_helper.py)."""
    if reason == RAISED and pc.kind in (PYTHON, PYTHON_STEP) and exc is not None:
        raise exc      # what the Python loop raises from the same closure, as it is
    if reason == STATUS:
        pc.inst.check(status, pc.call, t)
    elif reason == RAISED:
        raise pc.inst.call_failed(exc, pc.call, t) from None
    elif reason == TERMINATE:
        raise ModelTerminated(pc.inst.name, t, "terminateSimulation from fmi3DoStep")
    elif reason == WIDE:
        raise wide_error(pc, t, elem)
    raise RuntimeError(f"the C loop stopped {where} with reason {reason}, status {status} of {pc.call}, "
                       "which its instance does not count as a failure")


def _plans(op: Callable, op0: Callable, kind: str) -> tuple[list[PlanCall], list[PlanCall], str | None]:
    """The calls of an operation at later ticks and at tick 0: its own plan, or its closures; and
    why the closures (None for the plan)."""
    plan, plan0 = getattr(op, "plan", None), getattr(op0, "plan", None)
    if plan is not None and plan0 is not None:
        if len(plan) == len(plan0):
            return plan, plan0, None
        # The C loop pairs tick 0's calls with the later ticks' one by one. The shipped call paths
        # never differ (a plan follows from its batch's names and types, and layout.py gives tick 0
        # the later ticks' transformation calls); a new one that does runs here, correct but slow.
        why = f"its tick-0 plan has {len(plan0)} calls, the later ticks' {len(plan)}"
    elif plan is not None or plan0 is not None:
        which = "tick-0" if plan is None else "later ticks'"
        why = f"only its {which} operation has a plan"
    else:
        why = getattr(op, "python_only", None) or getattr(op0, "python_only", None) or NO_PLAN
    py = PYTHON_STEP if kind == "step" else PYTHON
    return ([PlanCall(py, 0, "Float64", op, 0, hold_gil=True, call=f"its {kind} operation in Python")],
            [PlanCall(py, 0, "Float64", op0, 0, hold_gil=True, call=f"its {kind} operation in Python")], why)


def _at(a) -> int:
    """The address of an array (0 for None)."""
    return 0 if a is None else (a.ctypes.data if isinstance(a, np.ndarray) else ctypes.addressof(a))


def _float64(pc: PlanCall, a, what: str) -> None:
    if a is not None and (a.dtype != np.float64 or not a.flags.c_contiguous):
        raise ValueError(f"{pc.call}: expected a contiguous float64 {what}, got {a.dtype}")


def _sizes(pc: PlanCall, pc0: PlanCall) -> None:
    """Every array the plan reads or writes for ``pc`` holds its ``n`` values: the C executor
    takes addresses only, and would read or write past a shorter one where the Python closure
    fails (numpy's take into a buffer of another size raises)."""
    n = pc.n
    need: list[tuple[str, Any, int]] = []
    if pc.kind == SET:
        need = [("positions", pc.src, n), ("tick-0 positions", pc0.src, n), ("buffer", pc.buf, n)]
    elif pc.kind == GET:
        need = [("buffer", pc.buf, n)] if pc.values is None else [("positions", pc.dst, n)]
    elif pc.kind in (LINEAR, MAP, COPY, ITEMS):
        width = n if pc.kind == COPY else 1
        need = [("positions", pc.src, width), ("tick-0 positions", pc0.src, width)]
        need += [("slots", pc.dst, width)] if pc.kind != ITEMS else []
        need += [("factor and offset", pc.buf, 2)] if pc.kind == LINEAR else [("values", pc.buf, n)] if pc.kind != COPY else []
        need += [("targets", pc.values, n)] if pc.kind == MAP else []
    if pc.kind in (SET, GET):
        need += [("values", pc.values, n)] if pc.values is not None else []
        need += [("value references", pc.vrs, 1 if pc.abi == 3 and n else n)]
    for what, a, want in need:
        if a is not None and len(a) < want:     # None: checked by _encode where it is required
            raise ValueError(f"{pc.call}: expected {want} {what} for its {n} values, got {len(a)}")


def _encode(pc: PlanCall, pc0: PlanCall, m: int) -> tuple:
    """The first 16 items of one call as _fmiplan.Plan reads them (the 17th and 18th: its
    component, and whether it is part of the component's set operation)."""
    if not isinstance(pc.hold_gil, bool):
        raise TypeError(f"{pc.call}: PlanCall.hold_gil must say whether the call needs the GIL, got {pc.hold_gil!r}")
    _sizes(pc, pc0)
    for a in (pc.src, pc0.src, pc.dst):
        if a is not None and (a.dtype != np.intp or not a.flags.c_contiguous):
            raise ValueError(f"{pc.call}: expected contiguous intp positions, got {a.dtype}")
    if pc.kind in (PYTHON, PYTHON_STEP):
        return (pc.kind, 0, 0, pc.fn, pc0.fn, 0, 0, 0, 0, 0, 0, m, 1, 0, 0, 0)
    if pc.kind == COPY:
        return (pc.kind, 0, 0, 0, 0, _at(pc.dst), pc.n, _at(pc0.src), _at(pc.src), 0, 0, m, 0, 0, 0, 0)
    if pc.kind == ITEMS:
        _float64(pc, pc.buf, "item values")
        return (pc.kind, 0, 0, 0, 0, 0, pc.n, _at(pc0.src), _at(pc.src), _at(pc.buf), 0, m, 0, 0, 0, 0)
    if pc.kind in (LINEAR, MAP):
        _float64(pc, pc.buf, "factor and offset" if pc.kind == LINEAR else "map")
        if pc.kind == MAP:
            _float64(pc, pc.values, "map")
        # tick 0 reads no transformed slot where the edge is delayed (its initial value is read as given)
        return (pc.kind, 0, 0, 0, 0, _at(pc.dst), pc.n, _at(pc0.src), _at(pc.src), _at(pc.buf), _at(pc.values), m,
                0, 0, 0, 0)
    _float64(pc, pc.buf, "buffer")
    if pc.kind == GET and pc.values is None and pc.buf is None:
        raise ValueError(f"{pc.call}: expected a buffer or typed values to get into, got neither")
    if pc.kind == SET:
        pos0, pos1 = _at(pc0.src), _at(pc.src)
    else:
        pos0, pos1 = _at(pc.dst), 0
    buf = _at(pc.buf)
    if pc.kind == SET and pc.buf is None:
        raise ValueError(f"{pc.call}: expected a gathering buffer, got none")
    # FMI 3: an array is one value reference and all its elements, so a batch may pass fewer
    # value references than values
    nvr = len(pc.vrs) if pc.kind != STEP else 0
    return (pc.kind, pc.abi, MTYPES[pc.mtype], pc.fn, pc.c, _at(pc.vrs) if pc.kind != STEP else 0, pc.n, pos0, pos1,
            buf, _at(pc.values), m, int(pc.hold_gil), pc.inst.log.errors_address, int(pc.wide), nvr)
