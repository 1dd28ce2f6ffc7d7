"""A model-exchange component in a scenario slot: the loop's per-tick operations on a
:class:`~orchestration.fmi.model_exchange.ModelExchangeFmu` (which integrates it between
communication points).

The slot offers what a co-simulation instance offers the loop: ``make_set`` and ``make_get``
(``op(t)``) and ``make_step`` (``op(t, dt)``). Its inputs and outputs are every number type the
master exchanges: a batch that is all Float64 (Real) goes through the driver's ``set_real`` /
``get_real``; any other is split by machine type into one batched call per type by
:mod:`orchestration.fmi.typed`, the same calls a co-simulation instance makes (an FMI 2
Enumeration as an Integer, an FMI 3 one as an Int64; an Int64 or UInt64 beyond 2^53 fails the
run). For that the slot shows typed.py what it reads of an instance: the FMU's raw function
table ``_f``, its handle ``c``, ``prefix``, ``fmi3`` and ``check``.

A changed input is set as the driver sets a changed Real one (``ModelExchangeFmu.set_inputs``):
in event mode followed by an event iteration where a discrete input is among the batch (every
integer and Boolean input is discrete) or the FMU has event indicators, and the solver restarts
after it; a batch whose values did not change makes no call. Tick 0 compares its values with
those set in initialisation mode (:class:`_SetMemory`), so a value found again at t0 is no input
event. None of these operations has a C
plan: the C loop calls them back as these closures (master/cloop.py), so both loops run the same
code. String inputs and outputs of a model-exchange component are not exchanged: ``check``
refuses them (master/structure.py).
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from orchestration.errors import SimulationError
from orchestration.fmi import typed
from orchestration.fmi.adapter import ComponentAdapter
from orchestration.fmi.arrays import array_runs, batch_vrs
from orchestration.fmi.me_group import ModelExchangeGroup
from orchestration.fmi.model_exchange import ModelExchangeFmu, SolverSettings
from orchestration.runstatus import status as run_status


def _called_back(op):
    """``op``, marked as what the C loop calls back in Python and names so (master/cloop.py)."""
    op.python_only = "model exchange"
    return op


class _SetMemory:
    """What a slot's set operations compare their values with, to skip a batch that did not change.

    Every operation remembers what it set last. Until the slot's first step the values set are
    also kept here, by variable, and an operation called for the first time then starts from
    them: tick 0's, after initialisation mode set the same variables (perhaps in other batches,
    as Jacobi's initialisation does). An operation first called after that starts with nothing:
    the later ticks' own operations (where a delayed edge gives tick 0 operations of their own)
    set their first values at tick 1 as before, an input event and a solver restart that moves
    CVode's results (by 3e-6 at its default tolerance 1e-6, on the Reference FMU StateSpace with
    fixed inputs), so dropping that one would change results, not only the bookkeeping.
    """

    def __init__(self, names) -> None:
        self.pos = {n: i for i, n in enumerate(names)}
        self.values = np.zeros(len(self.pos))
        self.known = np.zeros(len(self.pos), dtype=bool)
        self.initial = True     # no step yet: the values kept here are the FMU's inputs now

    def tracker(self, names: list[str]) -> Callable[[np.ndarray], bool]:
        """``changed(values)`` for one operation's batch of ``names``: False where they equal,
        byte for byte (a NaN as a NaN, -0.0 apart from 0.0), what it set last, else True, the
        values now remembered as set."""
        idx = np.array([self.pos[n] for n in names], dtype=np.intp)
        values, known = self.values, self.known
        last: list[bytes | None] = [None]

        def changed(new: np.ndarray) -> bool:
            key = new.tobytes()
            if last[0] is None and self.initial and known[idx].all():
                last[0] = values[idx].tobytes()
            if key == last[0]:
                return False
            last[0] = key
            if self.initial:
                values[idx] = new
                known[idx] = True
            return True
        return changed


class ModelExchangeSlot(ComponentAdapter):
    """A model-exchange component behind the loop's per-step operations, as the co-simulation
    instances offer them: ``make_set`` / ``make_get`` (``op(t)``) and ``make_step`` (``op(t, dt)``).

    ``cs`` is the component's ``CompStructure`` (its ``solver`` settings, parameters and
    interface); ``log`` the instance's log sink (``add``, ``error_count``, ``last_error``): as for
    every FMU of the master, an Error-status log message fails the run even when the call
    returned OK. ``fmi2_callbacks`` is the FMI 2 callback struct the instance is given (its log
    sink's), ``log_categories`` the categories to enable after instantiating (None: all).
    """

    def __init__(self, cs, log, fmi2_callbacks=None, log_categories: list[str] | None = None) -> None:
        self.name = cs.name
        self.cs = cs
        self.log = log
        self._cb = fmi2_callbacks
        self._log_categories = log_categories
        self.me: ModelExchangeFmu | None = None
        self.fatal = False
        # a model-exchange group this slot is a member of (fmi/me_group.py), and the inputs its
        # right-hand side sets: after initialisation the slot's own set operations skip them
        self.group: ModelExchangeGroup | None = None
        self.group_index = -1
        self.group_inputs: set[str] = set()
        self.fmi3, self.prefix = False, "fmi2"

    def open(self, unzipdir: str, t0: float, stop: float) -> None:
        """Instantiate, set the scenario's parameters, enter initialisation mode (left by
        :meth:`exit_initialization`, which ends in continuous-time mode)."""
        from fmpy import read_model_description

        log = self.log
        try:
            md = read_model_description(unzipdir, validate=False)
        except Exception as exc:  # noqa: BLE001 - FMPy's parser raises bare exceptions
            raise SimulationError(self.name, t0, f"modelDescription.xml cannot be read by FMPy: {exc}") from None

        def fmi3_logger(env, status, category, message) -> None:
            log.add(status, category, message)

        call = "fmi3InstantiateModelExchange" if md.fmiVersion.startswith("3") else "fmi2Instantiate"
        run_status().at(self.name, call, t0)
        self.me = ModelExchangeFmu(md, unzipdir, self.name, self.cs.solver or SolverSettings(),
                                   fmi2_callbacks=self._cb, fmi3_logger=fmi3_logger, last_error=log.last_error,
                                   log_categories=self._log_categories)
        # what typed.py calls an instance by (the driver keeps FMPy's model object in .fmu)
        self.fmi3 = self.me.fmi3
        self.prefix = "fmi3" if self.fmi3 else "fmi2"
        self._f, self.c = self.me.fmu._functions, self.me.fmu.component
        self.vr = {v.name: v.vr for v in self.cs.itf.variables.values()}
        self._memory = _SetMemory(self.cs.itf.variables)
        pairs = list(self.cs.params) + list(getattr(self.cs, "start_values", []))
        # an FMI 3 array by its name, with all its elements (fmi/arrays.py)
        start = {var.parent or var.name: values if var.parent else values[0] for var, values in array_runs(
            [p for p in pairs if p[0].causality != "structuralParameter"])}
        structural = {var.name: value for var, value in pairs if var.causality == "structuralParameter"}
        run_status().at(self.name, "entering initialisation mode (model exchange)")
        try:
            self.me.enter_initialization(t0, stop, start, structural)
        finally:
            self.fatal = self.me.fatal
        self._check(t0)

    def exit_initialization(self, t0: float) -> None:
        run_status().at(self.name, "leaving initialisation mode (model exchange)", t0)
        try:
            self.me.exit_initialization()
        finally:
            self.fatal = self.me.fatal
        self._check(t0)

    def _check(self, t: float) -> None:
        if self.log.error_count:
            raise SimulationError(self.name, t, self.log.last_error())

    def check(self, status: int, call: str, t: float, variable: str | None = None) -> None:
        """The status check of typed.py's calls: a failing status is raised as FMPy raises it, for
        the driver's ``_calls`` around every such call to report (and to mark the instance
        failed, or Fatal and never called again); an Error-status log message fails as well."""
        from fmpy.fmi1 import FMICallException

        if status >= 2:
            raise FMICallException(function=call, status=status)
        self._check(t)

    def make_set(self, names: list[str], ext: np.ndarray, src: np.ndarray) -> Callable[[float], None]:
        inner = [i for i, n in enumerate(names) if n in self.group_inputs]
        if not inner:
            return self._make_set(names, ext, src)
        # the group's inputs: set in initialisation mode only, the group's solver sets them after
        outer = [i for i in range(len(names)) if i not in inner]
        src = np.asarray(src)
        set_inner = self._make_set([names[i] for i in inner], ext, src[inner])
        set_outer = self._make_set([names[i] for i in outer], ext, src[outer]) if outer else None
        me = self.me

        def op(t: float) -> None:
            if not me.initialized:
                set_inner(t)
            if set_outer is not None:
                set_outer(t)
        return _called_back(op)

    def _make_set(self, names: list[str], ext: np.ndarray, src: np.ndarray) -> Callable[[float], None]:
        if typed.groups(self.cs.itf, names) is not None:      # not all Float64: one call per type
            return self._typed_set(names, ext, src)
        vrs = batch_vrs(self.cs.itf, names)
        buf = np.zeros(len(names))
        changed = self._memory.tracker(names)
        me, take = self.me, ext.take

        def op(t: float) -> None:
            take(src, None, buf)
            if not changed(buf):
                return    # unchanged inputs: no input event, no solver restart
            me.set_real(vrs, buf)
            if self.log.error_count:
                self._check(t)
        return _called_back(op)

    def _typed_set(self, names: list[str], ext: np.ndarray, src: np.ndarray) -> Callable[[float], None]:
        """A batch of several types: typed.py's call of each type whose values changed, all inside
        one input event."""
        groups = [(idx, self._memory.tracker([names[i] for i in idx]),
                   typed.make_set(self, mtype, [names[i] for i in idx], ext, src[idx]))
                  for mtype, idx in typed.groups(self.cs.itf, names)]
        discrete = bool(self.me._discrete_inputs.intersection(batch_vrs(self.cs.itf, names)))
        buf = np.zeros(len(names))
        due: list = []
        now = [0.0]
        me, take = self.me, ext.take

        def apply() -> None:
            for s in due:
                s(now[0])

        def op(t: float) -> None:
            take(src, None, buf)
            # every tracker sees its values, so each remembers what is set now
            due[:] = [s for idx, changed, s in groups if changed(buf[idx])]
            if not due:
                return    # unchanged inputs: no input event, no solver restart
            now[0] = t
            me.set_inputs(apply, discrete)
            if self.log.error_count:
                self._check(t)
        return _called_back(op)

    def make_get(self, names: list[str], ext: np.ndarray, lo: int, hi: int) -> Callable[[float], None]:
        me = self.me
        if typed.groups(self.cs.itf, names) is not None:
            get = typed.split_get(self, names, ext, lo)

            def op_typed(t: float) -> None:
                with me._calls("getting outputs", t):
                    get(t)
            return _called_back(op_typed)
        vrs = batch_vrs(self.cs.itf, names)
        n = len(names)

        def op(t: float) -> None:
            ext[lo:hi] = me.get_real(vrs, n)
            if self.log.error_count:
                self._check(t)
        return _called_back(op)

    def make_step(self) -> Callable[[float, float], None]:
        me, memory = self.me, self._memory
        group = self.group
        if group is not None:
            index = self.group_index

            def group_op(t: float, dt: float) -> None:
                memory.initial = False
                group.request(index, t, dt)
            return _called_back(group_op)

        def op(t: float, dt: float) -> None:
            memory.initial = False
            try:
                me.do_step(t, dt)
            finally:
                self.fatal = me.fatal
            if self.log.error_count:
                self._check(t + dt)
        return _called_back(op)

    def close(self, failed: bool = False) -> None:
        if self.me is not None:
            run_status().at(self.name, f"{self.prefix}Terminate / {self.prefix}FreeInstance")
            self.me.close()
