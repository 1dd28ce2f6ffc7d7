"""Execution: the only code that calls FMI (or, with ``--no-fmi``, the blocks' Python classes).

One loop for both modes. Per base tick k (t = t0 + k*h, never accumulated):

1. phase A: the SystemStructure's set/get operations in dependency order (batched per component);
2. a NaN/Inf check of every value got, and the recorder row;
3. phase B: late (non-feedthrough) input sets and ``doStep`` of every component that is due
   (component with step multiple m: every m-th tick, step m*h; inputs held in between).

Every value lives in one float array ``ext``: the outputs got this tick, their copies from the
previous tick (delayed edges) and the fixed input values, so an input set is one ``np.take`` into a
preallocated buffer plus one FMI call on cached ctypes arrays. Every FMI status is checked (a
Discard is a failure: ``FMU2Slave.doStep`` would hide it, FMPy #534), every Error-status log
message of an FMU fails the run, and every instance is released in ``finally`` except one that
returned Fatal (PythonFMU defect A: calling into it again can crash the process).
"""
from __future__ import annotations

import ctypes
import gc
import math
import os
import shutil
import sys
import tempfile
import time as _time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from orchestration.errors import SimulationError
from orchestration.master.recorder import Recorder, write_json
from orchestration.master.structure import CompStructure, SystemStructure

STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]


# ============================================================================================
# results
# ============================================================================================
@dataclass
class RunResult:
    """What a run produced: the recorded table (also on disk when an out_dir was given)."""

    columns: list[str]                       # "time", "comp.var" ... (units in ``units``)
    table: np.ndarray                        # (rows, columns)
    units: dict[str, str]
    ok: bool
    error: SimulationError | None
    scenario: str
    csv_path: Path | None = None
    npz_path: Path | None = None
    wall_time: float = 0.0
    steps: int = 0
    sim_time: float = 0.0
    profile: dict[str, dict[str, float]] | None = None
    setup_time: float = 0.0                  # s of wall_time spent before the first tick (loading, instantiation)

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

    @property
    def real_time_factor(self) -> float:
        return self.sim_time / self.wall_time if self.wall_time > 0 else math.inf


# ============================================================================================
# component adapters: Python block (no FMI) and FMI 2.0 / 3.0 FMU
# ============================================================================================
class _PyComponent:
    """A block's Python class driven directly (the no-FMI mode)."""

    def __init__(self, cs: CompStructure, t0: float, stop: float):
        from components.core.block import ParamValues
        from components.registry import block_class

        self.name = cs.name
        self.cs = cs
        cls = block_class(cs.registry_name)
        values = ParamValues(cls.Params)   # the same assembly as the FMU face's
        for var, v in cs.params:
            values.set(var.name, v)
        self.t = t0
        try:
            self.block = cls(values.params())
        except Exception as exc:  # noqa: BLE001
            raise SimulationError(cs.name, t0, f"invalid parameters: {type(exc).__name__}: {exc}") from exc
        in_pos = {n: i for i, n in enumerate(v.name for v in cs.itf.of("input"))}
        out_pos = {n: i for i, n in enumerate(v.name for v in cs.itf.of("output"))}
        self.u = cls.default_inputs()
        self._in_pos, self._out_pos = in_pos, out_pos
        self._y = None

    def make_set(self, names: list[str], ext: np.ndarray, src: np.ndarray) -> Callable[[float], None]:
        pos = np.array([self._in_pos[n] for n in names], dtype=np.intp)
        u = self.u

        def op(t: float) -> None:
            u[pos] = ext[src]
            self._y = None
        return op

    def make_get(self, names: list[str], ext: np.ndarray, lo: int, hi: int) -> Callable[[float], None]:
        pos = np.array([self._out_pos[n] for n in names], dtype=np.intp)
        contiguous = bool(len(pos) and np.all(np.diff(pos) == 1))
        a, b = (int(pos[0]), int(pos[-1]) + 1) if contiguous else (0, 0)
        name = self.name

        def op(t: float) -> None:
            y = self._y
            if y is None:
                try:
                    # The block's own clock, as an FMU keeps it (previous point + step size): it
                    # can differ from t0 + k*h by an ulp, and FMU and no-FMI runs must agree.
                    y = self.block.outputs(self.t, self.u)
                except Exception as exc:  # noqa: BLE001
                    raise SimulationError(name, t, f"{type(exc).__name__}: {exc}") from exc
                self._y = y
            ext[lo:hi] = y[a:b] if contiguous else y[pos]
        return op

    def make_step(self) -> Callable[[float, float], None]:
        name, block, u = self.name, self.block, self.u

        def op(t: float, dt: float) -> None:
            try:
                block.advance(t, dt, u)
            except Exception as exc:  # noqa: BLE001
                raise SimulationError(name, t, f"{type(exc).__name__}: {exc}") from exc
            self.t = t + dt
            self._y = None
        return op

    def close(self, failed: bool) -> None:
        pass


class _LogSink:
    """FMI logger callback target for one instance: keeps messages, remembers errors."""

    def __init__(self, name: str):
        self.name = name
        self.messages: list[tuple[int, str, str]] = []
        self.error_count = 0

    def add(self, status: int, category: bytes | None, message: bytes | None) -> None:
        msg = (message or b"").decode("utf-8", "replace")
        cat = (category or b"").decode("utf-8", "replace")
        self.messages.append((int(status), cat, msg))
        if status >= 2:
            self.error_count += 1

    def last_error(self) -> str:
        for status, _cat, msg in reversed(self.messages):
            if status >= 2:
                return msg
        return ""


_SINKS: dict[str, _LogSink] = {}
_CALLBACKS: list = []


def _fmi2_callbacks():
    """One process-wide FMI 2 callback struct, dispatching log messages by instance name.

    FMPy's native logger proxy (which formats the C varargs message) keeps a single global
    target, so per-instance Python callbacks would be misattributed and, once garbage collected,
    dangle; one callback that lives as long as the process avoids both.
    """
    if _CALLBACKS:
        return _CALLBACKS[0]
    from fmpy import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                           fmi2CallbackLoggerTYPE)

    def logger(env, instance, status, category, message):
        name = (instance or b"").decode("utf-8", "replace")
        sink = _SINKS.get(name)
        if sink is not None:
            sink.add(status, category, message)

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    try:
        from fmpy.logging import addLoggerProxy
        addLoggerProxy(ctypes.byref(cb))
    except Exception:  # noqa: BLE001 - older FMPy: messages arrive unformatted
        pass
    _CALLBACKS.append(cb)
    return cb


def _dedupe_sys_path() -> None:
    """PythonFMU inserts its resources folder at the front of ``sys.path`` at every instantiation
    (defect C); with extractions reused per process, the copies are exact duplicates: keep the
    first of each, so a long sweep's ``sys.path`` stays one entry per FMU file."""
    seen: set[str] = set()
    sys.path[:] = [p for p in sys.path if not (p in seen or seen.add(p))]


class _FmuBase:
    """What the FMI 2.0 and 3.0 adapters share: status checks, batched set/get on cached ctypes
    arrays, release. A subclass sets ``_set``/``_get`` (raw function pointers), ``_prefix``
    ("fmi2"/"fmi3") and ``_n_values`` (FMI 3 passes the number of values as a last argument)."""

    _prefix = "fmi2"
    _n_values = False

    def _start(self, cs: CompStructure) -> None:
        self.name = cs.name
        self.cs = cs
        self.fatal = False
        self.instantiated = False
        self.initialized = False
        self.log = _LogSink(cs.name)
        self._keep: list = []   # objects whose addresses the "c" calls pass (see _args)

    def _check(self, status: int, call: str, t: float, variable: str | None = None) -> None:
        if status >= 2 or self.log.error_count:
            if status == 4:
                self.fatal = True
            # PythonFMU delivers a message logged while instantiating with the next call, so the
            # message, not the call it arrived with, is what the user needs.
            msg = self.log.last_error() or f"{call} returned {STATUS[status] if 0 <= status < 6 else status}"
            raise SimulationError(self.name, t, msg, variable)

    # How the per-step calls are made: "ffi" FMPy's ctypes functions (argtypes, GIL released),
    # "raw" bare ctypes.PyDLL pointers, "c" the optional C module orchestration.fmi._fmicall (see
    # _hold_gil_for_python_fmus).
    _mode = "ffi"

    def _hold_gil_for_python_fmus(self, lib_path: str) -> None:
        """Call a PythonFMU library's three per-step functions with the GIL held, as directly as
        this installation allows.

        FMPy loads every library with ``ctypes.CDLL``, which releases the GIL around each call;
        PythonFMU's binary takes it straight back (``PyGILState_Ensure``) to run the face, so each
        call pays a release and a re-acquire for nothing. The same library opened as
        ``ctypes.PyDLL`` (dlopen returns the loaded handle) keeps the GIL, and without argtypes
        ctypes skips the per-argument conversions ("raw"). Where the C module
        ``orchestration.fmi._fmicall`` was compiled at install time (FMI 2.0 only), it calls the
        function pointers itself ("c"): ctypes costs about 1 us per call in the loop, the module
        well under 0.1 us. Measured on AUV Case 1 (19 calls per step): 0.98 s (ffi) -> 0.94 s (raw);
        see the README's benchmarks for "c". Only for PythonFMU FMUs, which hold the GIL for the
        whole call anyway; any other FMU keeps FMPy's functions. ``MARINE_FMU_CALLS=raw`` (or
        ``ffi``) in the environment forces a slower path, for comparisons.
        """
        if not self.cs.itf.generation_tool.startswith("PythonFMU"):
            return
        want = os.environ.get("MARINE_FMU_CALLS", "c")
        if want == "ffi":
            return
        lib = ctypes.PyDLL(lib_path)
        fns = []
        for name in (f"{self._prefix}Set{'Float64' if self._n_values else 'Real'}",
                     f"{self._prefix}Get{'Float64' if self._n_values else 'Real'}", f"{self._prefix}DoStep"):
            fn = getattr(lib, name)
            fn.restype = ctypes.c_int
            fns.append(fn)
        fast = _fmicall() if want == "c" and not self._n_values else None
        if fast is not None:
            self._addr = [ctypes.cast(fn, ctypes.c_void_p).value for fn in fns]
            self._set = self._get = fast.vr_values
            self._do = fast.do_step
            self._mode = "c"
        else:
            self._set, self._get, self._do = fns
            self._mode = "raw"

    def _args(self, vrs, n: int, values: np.ndarray, which: int) -> tuple:
        """Arguments of the set (which = 0) or get (1) call on ``values`` (an array the FMU reads
        or writes in place, alive as long as the operation)."""
        if self._mode == "c":
            # plain addresses: the objects behind them must outlive the operation
            self._keep.extend((vrs, values))
            return (self._addr[which], self.c, ctypes.addressof(vrs), n, values.ctypes.data)
        p = values.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        if self._mode == "raw":
            c, nn = ctypes.c_void_p(self.c), ctypes.c_size_t(n)
            return (c, vrs, nn, p, nn) if self._n_values else (c, vrs, nn, p)
        return (self.c, vrs, n, p, n) if self._n_values else (self.c, vrs, n, p)

    def _call_failed(self, exc: BaseException, call: str, t: float):
        """A GIL-holding call (PyDLL or the C module) raises only if the library left a Python
        error set: the instance is then not called again."""
        self.fatal = True
        return SimulationError(self.name, t, f"{call} raised {type(exc).__name__}: {exc}")

    def make_set(self, names: list[str], ext: np.ndarray, src: np.ndarray) -> Callable[[float], None]:
        n = len(names)
        vrs = (ctypes.c_uint * n)(*[self.vr[x] for x in names])
        buf = np.zeros(n)
        args = self._args(vrs, n, buf, 0)
        setf, log, call = self._set, self.log, f"{self._prefix}Set{'Float64' if self._n_values else 'Real'}"
        last = [None]
        take = ext.take   # the bound method: np.take's Python wrapper costs 1 us more per call

        def op(t: float) -> None:
            take(src, None, buf)
            # Setting an input to the value it already holds changes nothing (FMI 2.0 3.2.3), so
            # piecewise-constant inputs (set-points, fixed values) cost one bytes comparison.
            key = buf.tobytes()
            if key == last[0]:
                return
            last[0] = key
            try:
                st = setf(*args)
            except Exception as exc:  # noqa: BLE001 - see _call_failed
                raise self._call_failed(exc, call, t) from None
            if st > 1 or log.error_count:
                self._check(st, call, t)
        return op

    def make_get(self, names: list[str], ext: np.ndarray, lo: int, hi: int) -> Callable[[float], None]:
        n = len(names)
        vrs = (ctypes.c_uint * n)(*[self.vr[x] for x in names])
        # The FMU writes straight into ext.
        view = ext[lo:hi]
        args = self._args(vrs, n, view, 1)
        getf, log, call = self._get, self.log, f"{self._prefix}Get{'Float64' if self._n_values else 'Real'}"

        def op(t: float) -> None:
            try:
                st = getf(*args)
            except Exception as exc:  # noqa: BLE001 - see _call_failed
                raise self._call_failed(exc, call, t) from None
            if st > 1 or log.error_count:
                self._check(st, call, t)
        return op

    def close(self, failed: bool) -> None:
        if getattr(self, "log", None) is not None and _SINKS.get(self.name) is self.log:
            del _SINKS[self.name]
        if not getattr(self, "instantiated", False) or self.fatal:
            return  # never call into an instance that returned Fatal (PythonFMU defect A)
        # The library stays loaded (see _extract).
        if self.initialized:
            self._f[f"{self._prefix}Terminate"](self.c)
        self._f[f"{self._prefix}FreeInstance"](self.c)
        _SLAVES.setdefault(self._slave_key, []).append(self.fmu)


_SLAVES: dict[tuple, list] = {}
_FMICALL: list = []


def _fmicall():
    """The optional C module of direct FMI calls, or None where it was not compiled."""
    if not _FMICALL:
        try:
            from orchestration.fmi import _fmicall as mod
        except ImportError:
            mod = None
        _FMICALL.append(mod)
    return _FMICALL[0]


def _slave(cls, itf, unzipdir: str, name: str):
    """FMPy's wrapper object for one instance of an FMU, reused once an earlier instance of the
    same extracted FMU has been freed.

    Constructing an ``FMU2Slave``/``FMU3Slave`` loads and wraps every FMI function of the library
    (``inspect.signature`` for each): 3-4 ms per FMU, 25 ms of an AUV run's 0.85 s and most of
    a short sweep run's set-up. The wrapper holds no instance state but ``component`` and the
    callbacks, which ``instantiate`` sets again. Only wrappers whose instance was freed normally
    return to the pool (never one that reported Fatal).
    """
    key = (cls, unzipdir, itf.model_identifier, itf.guid)
    pool = _SLAVES.get(key)
    if pool:
        fmu = pool.pop()
        fmu.instanceName, fmu.component = name, None
    else:
        fmu = cls(guid=itf.guid, unzipDirectory=unzipdir, modelIdentifier=itf.model_identifier, instanceName=name)
    return fmu, key


class _Fmu2Component(_FmuBase):
    """An FMI 2.0 co-simulation FMU through FMPy's low-level API (raw function pointers)."""

    def __init__(self, cs: CompStructure, unzipdir: str, t0: float, stop: float):
        from fmpy.fmi2 import FMU2Slave

        self._start(cs)
        itf = cs.itf
        self.fmu, self._slave_key = _slave(FMU2Slave, itf, unzipdir, cs.name)
        sink = self.log
        cb = _fmi2_callbacks()
        _SINKS[cs.name] = sink
        self._cb = cb  # keep the callbacks alive as long as the instance
        f = getattr(self.fmu, "_functions", None)
        if not f:  # pragma: no cover - FMPy without raw function table
            raise SimulationError(cs.name, t0, "this FMPy version exposes no raw FMI function table (need fmpy>=0.3.20)")
        self._set, self._get, self._do = f["fmi2SetReal"], f["fmi2GetReal"], f["fmi2DoStep"]
        self._f = f
        try:
            self.fmu.instantiate(callbacks=cb, loggingOn=True)
        except Exception as exc:  # noqa: BLE001
            raise SimulationError(cs.name, t0, f"instantiation failed: {sink.last_error() or exc}") from None
        self.instantiated = True
        self.c = self.fmu.component
        _dedupe_sys_path()
        if sink.error_count:
            raise SimulationError(cs.name, t0, f"instantiation failed: {sink.last_error()}")
        self._check(f["fmi2SetupExperiment"](self.c, 0, 0.0, t0, 1, stop), "fmi2SetupExperiment", t0)
        self._set_params(t0)
        self._check(f["fmi2EnterInitializationMode"](self.c), "fmi2EnterInitializationMode", t0)
        self._check(f["fmi2ExitInitializationMode"](self.c), "fmi2ExitInitializationMode", t0)
        self.initialized = True
        self.vr = {v.name: v.vr for v in itf.variables.values()}
        self._hold_gil_for_python_fmus(self.fmu.dll._name)

    def _set_params(self, t0: float) -> None:
        from fmpy.fmi2 import fmi2Boolean, fmi2Integer, fmi2Real, fmi2ValueReference

        groups: dict[str, list] = {"Real": [], "Integer": [], "Boolean": []}
        for var, v in self.cs.params:
            groups[var.type].append((var.vr, v))
        for tname, ctype, fname in (("Real", fmi2Real, "fmi2SetReal"), ("Integer", fmi2Integer, "fmi2SetInteger"),
                                    ("Boolean", fmi2Boolean, "fmi2SetBoolean")):
            items = groups[tname]
            if not items:
                continue
            vrs = (fmi2ValueReference * len(items))(*[i[0] for i in items])
            vals = (ctype * len(items))(*[(int(bool(i[1])) if tname == "Boolean" else i[1]) for i in items])
            self._check(self._f[fname](self.c, vrs, len(items), vals), f"{fname} (parameters)", t0)

    def make_step(self) -> Callable[[float, float], None]:
        do, c, log, cd = self._do, self.c, self.log, ctypes.c_double
        if self._mode == "c":
            fn = self._addr[2]

            def op(t: float, dt: float) -> None:
                try:
                    st = do(fn, c, t, dt)
                except Exception as exc:  # noqa: BLE001 - see _call_failed
                    raise self._call_failed(exc, "fmi2DoStep", t) from None
                if st > 1 or log.error_count:
                    self._check(st, "fmi2DoStep", t)
            return op
        if self._mode == "raw":
            c, one, h = ctypes.c_void_p(c), ctypes.c_int(1), [0.0, cd(0.0)]

            def op(t: float, dt: float) -> None:
                if dt != h[0]:
                    h[0], h[1] = dt, cd(dt)   # the step size rarely changes: keep its ctypes double
                try:
                    st = do(c, cd(t), h[1], one)
                except Exception as exc:  # noqa: BLE001 - see _call_failed
                    raise self._call_failed(exc, "fmi2DoStep", t) from None
                if st > 1 or log.error_count:
                    self._check(st, "fmi2DoStep", t)
            return op

        def op(t: float, dt: float) -> None:
            st = do(c, cd(t), cd(dt), 1)
            if st > 1 or log.error_count:
                self._check(st, "fmi2DoStep", t)
        return op


class _Fmu3Component(_FmuBase):
    """An FMI 3.0 co-simulation FMU through FMPy's FMU3Slave (Float64 scalars)."""

    _prefix = "fmi3"
    _n_values = True

    def __init__(self, cs: CompStructure, unzipdir: str, t0: float, stop: float):
        from fmpy.fmi3 import FMU3Slave

        self._start(cs)
        itf = cs.itf
        self.fmu, self._slave_key = _slave(FMU3Slave, itf, unzipdir, cs.name)
        sink = self.log

        def logger(env, status, category, message):
            sink.add(status, category, message)

        f = self.fmu._functions
        self._f = f
        try:
            # loggingOn: an FMU may drop even its Error-status messages when logging is off, and the
            # message is what the user needs (FMI 3 messages arrive formatted: one callback each).
            self.fmu.instantiate(loggingOn=True, logMessage=logger)
        except Exception as exc:  # noqa: BLE001
            raise SimulationError(cs.name, t0, f"instantiation failed: {sink.last_error() or exc}") from None
        self.instantiated = True
        self.c = self.fmu.component
        self._set_params(t0)
        self._call(lambda: self.fmu.enterInitializationMode(startTime=t0, stopTime=stop), "fmi3EnterInitializationMode", t0)
        self._call(self.fmu.exitInitializationMode, "fmi3ExitInitializationMode", t0)
        self.initialized = True
        self.vr = {v.name: v.vr for v in itf.variables.values()}
        self._set, self._get, self._do = f["fmi3SetFloat64"], f["fmi3GetFloat64"], f["fmi3DoStep"]
        self._hold_gil_for_python_fmus(self.fmu.dll._name)
        self._flags = [ctypes.c_bool(False), ctypes.c_bool(False), ctypes.c_bool(False), ctypes.c_double(0.0)]

    def _call(self, fn, call, t):
        from fmpy.fmi1 import FMICallException
        try:
            fn()
        except FMICallException as exc:
            self._check(exc.status, call, t)
        self._check(0, call, t)

    def _set_params(self, t0: float) -> None:
        # FMI 3 has one setter per machine type: a Float32 or Int64 parameter set through
        # setFloat64 / setInt32 would be misread by the FMU.
        for var, v in self.cs.params:
            ftype = var.fmi_type or {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}.get(var.type, "")
            if ftype == "Enumeration":
                ftype = "Int64"
            setter = getattr(self.fmu, f"set{ftype}", None)
            if setter is None:
                raise SimulationError(self.name, t0, f"parameter {var.name!r} of type {ftype} cannot be set by this master")
            value = float(v) if ftype.startswith("Float") else bool(v) if ftype == "Boolean" else int(v)
            self._call(lambda setter=setter, var=var, value=value: setter([var.vr], [value]), f"fmi3Set{ftype}", t0)

    def make_step(self):
        do, c, log = self._do, self.c, self.log
        e, term, early, last = self._flags
        refs = [ctypes.byref(x) for x in self._flags]

        cd, yes = ctypes.c_double, True
        if self._mode == "raw":
            c, yes = ctypes.c_void_p(c), ctypes.c_bool(True)

        def op(t, dt):
            try:
                st = do(c, cd(t), cd(dt), yes, *refs)
            except Exception as exc:  # noqa: BLE001 - see _call_failed
                raise self._call_failed(exc, "fmi3DoStep", t) from None
            if st > 1 or log.error_count:
                self._check(st, "fmi3DoStep", t)
            if term.value:
                raise SimulationError(self.name, t, "the FMU asked to terminate the simulation (terminateSimulation)")
        return op


# ============================================================================================
# the loop
# ============================================================================================
_UNZIPPED: dict[tuple, str] = {}
_UNZIP_ROOT: list[Path] = []


def _extract(path: Path, component: str = "", python_fmu: bool = False) -> str:
    """Extract an FMU once per process (keyed by path, size and mtime) and reuse the folder.

    The FMU's shared library is never unloaded: unloading PythonFMU's library and loading it
    again in the same process crashes it, and dlopen of the same path just reuses the handle.
    """
    import atexit
    from orchestration.fmi.archive import safe_extract

    st = path.stat()
    key = (str(path), st.st_size, st.st_mtime_ns)
    if key not in _UNZIPPED and python_fmu:
        earlier = [k for k in _UNZIPPED if k[0] == str(path)]
        if earlier:
            # A second version of a PythonFMU library in one process would share the first one's
            # Python modules by name (defect B) and has been seen to corrupt the heap at exit.
            raise SimulationError(component, 0.0, f"{path.name} changed on disk after this process loaded it "
                                  f"(rebuilt?); a PythonFMU FMU cannot be loaded again in the same process: "
                                  f"start a new process")
    if key not in _UNZIPPED:
        if not _UNZIP_ROOT:
            root = Path(tempfile.mkdtemp(prefix="marine-fmu-"))
            _UNZIP_ROOT.append(root)
            atexit.register(shutil.rmtree, root, True)
        folder = safe_extract(path, _UNZIP_ROOT[0] / f"{len(_UNZIPPED)}_{path.stem}")
        if python_fmu:
            _share_binaries(folder)
        _UNZIPPED[key] = str(folder)
    return _UNZIPPED[key]


_BINARIES: dict[tuple[int, str], Path] = {}


def _share_binaries(folder: Path) -> None:
    """Make a PythonFMU FMU's library a hard link to an identical one extracted before.

    Every PythonFMU FMU carries the same export binary under its own name; loaded from seven
    files it is seven copies of the same code competing for the instruction cache on every FMI
    call. dlopen recognises a file it has loaded by device and inode, so hard links give one
    loaded copy (the binary keeps no per-library state: each instance names its own resources
    folder and Python module). Measured on AUV Case 1, seven FMUs: 0.88 -> 0.84 s. Only
    byte-identical files are linked; where the file system refuses a link the copy stays.
    """
    import hashlib

    for lib in (folder / "binaries").glob("*/*"):
        if not lib.is_file() or lib.suffix not in (".so", ".dll", ".dylib"):
            continue
        data = lib.read_bytes()
        key = (len(data), hashlib.sha256(data).hexdigest())
        first = _BINARIES.get(key)
        if first is None:
            _BINARIES[key] = lib
            continue
        tmp = lib.with_name(lib.name + ".link")
        try:
            os.link(first, tmp)
            os.replace(tmp, lib)
        except OSError:
            tmp.unlink(missing_ok=True)


def execute(st: SystemStructure, out_dir: Path | None = None, progress: bool | None = None,
            stop: float | None = None, profile: bool = False) -> RunResult:
    """Run the structure; never raises for a simulation failure (see ``RunResult.ok``)."""
    scen = st.scenario
    t0, h = scen.start, scen.step
    t_stop = scen.stop if stop is None else min(float(stop), scen.stop)
    n_steps = int(round((t_stop - t0) / h))
    comps = st.components
    n = len(comps)

    # -- value layout: outputs got (contiguous per get op), previous copies, fixed values ------
    pos: dict[tuple[int, str], int] = {}
    get_ranges = []
    k = 0
    for ci, kind, names in st.phase_a:
        if kind == "get":
            get_ranges.append((k, k + len(names)))
            for nm in names:
                pos[(ci, nm)] = k
                k += 1
    n_out = k
    delayed_srcs = sorted({pos[(s.comp, s.var)] for cs in comps for s in cs.inputs.values() if s.kind == "delayed"})
    prev_pos = {p: n_out + i for i, p in enumerate(delayed_srcs)}
    consts: list[float] = []
    src_index: dict[tuple[int, str], int] = {}
    base_const = n_out + len(delayed_srcs)
    ext_init_delayed: dict[int, float] = {}
    for ci, cs in enumerate(comps):
        for iname, s in cs.inputs.items():
            if s.kind == "output":
                src_index[(ci, iname)] = pos[(s.comp, s.var)]
            elif s.kind == "fixed":
                src_index[(ci, iname)] = base_const + len(consts)
                consts.append(float(s.value))
            else:
                # A delayed edge reads the previous tick's copy; before the first tick, its initial value.
                # Two edges from one source with different initial values need their own slots.
                slot = base_const + len(consts)
                consts.append(float(s.value))
                src_index[(ci, iname)] = ("delayed", slot, prev_pos[pos[(s.comp, s.var)]])  # type: ignore[assignment]
    # Delayed edges: at tick 0 read their initial slot; from tick 1 on the shared previous copy.
    ext = np.zeros(base_const + len(consts))
    ext[base_const:] = consts
    prev_src = np.array(delayed_srcs, dtype=np.intp)
    prev_dst = np.array([prev_pos[p] for p in delayed_srcs], dtype=np.intp)

    def source_positions(ci: int, names: list[str], first_tick: bool) -> np.ndarray:
        out = []
        for nm in names:
            s = src_index[(ci, nm)]
            if isinstance(s, tuple):
                out.append(s[1] if first_tick else s[2])
            else:
                out.append(s)
        return np.array(out, dtype=np.intp)

    rec_pos = np.array([pos[r] for r in st.recorded], dtype=np.intp)
    columns = ["time"] + [f"{comps[ci].name}.{v}" for ci, v in st.recorded]
    units = {f"{comps[ci].name}.{v}": comps[ci].itf.variables[v].unit for ci, v in st.recorded}
    interval = scen.output_interval
    n_rows = n_steps // interval + 2
    csv_path = npz_path = None
    if out_dir is not None:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        csv_path = out_dir / f"{scen.source.stem}.csv"
        npz_path = out_dir / f"{scen.source.stem}.npz"
    rec = Recorder(st.column_names(), n_rows, csv_path)

    adapters: list[Any] = []
    tmp = None
    error: SimulationError | None = None
    wall0 = _time.perf_counter()
    k = 0
    prof = None
    try:
        if st.no_fmi:
            for cs in comps:
                adapters.append(_PyComponent(cs, t0, t_stop))
        else:
            for cs in comps:
                cls = _Fmu3Component if cs.itf.fmi_version.startswith("3") else _Fmu2Component
                unzipped = _extract(cs.fmu_path.resolve(), cs.name, cs.itf.generation_tool.startswith("PythonFMU"))
                # Registered before its constructor runs, so an instance whose initialisation
                # fails is still released in `finally`.
                adapter = cls.__new__(cls)
                adapters.append(adapter)
                adapter.__init__(cs, unzipped, t0, t_stop)

        def build_ops(first_tick: bool):
            ops_a = []
            gi = 0
            for ci, kind, names in st.phase_a:
                m = comps[ci].step_multiple
                if kind == "set":
                    ops_a.append((ci, m, adapters[ci].make_set(names, ext, source_positions(ci, names, first_tick))))
                else:
                    lo, hi = get_ranges[gi]
                    gi += 1
                    ops_a.append((ci, m, adapters[ci].make_get(names, ext, lo, hi)))
            ops_b = []
            for ci, names in st.phase_b:
                setter = adapters[ci].make_set(names, ext, source_positions(ci, names, first_tick)) if names else None
                ops_b.append((ci, comps[ci].step_multiple, setter, adapters[ci].make_step()))
            return ops_a, ops_b

        first_a, first_b = build_ops(True)
        ops_a, ops_b = build_ops(False) if len(prev_src) else (first_a, first_b)
        multirate = any(c.step_multiple > 1 for c in comps)
        if profile:
            prof = {c.name: {"set": 0.0, "get": 0.0, "step": 0.0} for c in comps}
            prof["(master)"] = {"total": 0.0}
            ops_a, ops_b, first_a, first_b = (_profiled_a(ops_a, comps, prof), _profiled_b(ops_b, comps, prof),
                                              _profiled_a(first_a, comps, prof), _profiled_b(first_b, comps, prof))
        # A bar appears once a run has taken PROGRESS_AFTER_S of wall time, on a terminal only.
        show_progress = sys.stderr.isatty() if progress is None else bool(progress)
        bar = None
        # The loop makes no reference cycles; the FMI calls make many short-lived lists, which
        # trigger collections that cost more than the blocks themselves on light models.
        gc_was_enabled = gc.isenabled()
        gc.disable()
        update_every = max(1, n_steps // 200)
        pa, pb = first_a, first_b
        loop0 = _time.perf_counter()   # the profile's master share is the loop's, not the set-up's
        for k in range(n_steps + 1):
            t = t0 + k * h
            if k == 1:
                pa, pb = ops_a, ops_b
            if multirate:
                for ci, m, op in pa:
                    if k % m == 0:
                        op(t)
            else:
                for _, _, op in pa:
                    op(t)
            if n_out:
                s = ext[:n_out].sum()
                if not math.isfinite(s):
                    _raise_nonfinite(ext[:n_out], pos, comps, t)
            if k % interval == 0 or k == n_steps:
                rec.append(t, ext[rec_pos])
            if k == n_steps:
                break
            if multirate:
                for ci, m, setter, step in pb:
                    if k % m == 0:
                        if setter is not None:
                            setter(t)
                        step(t, min(m, n_steps - k) * h)
            else:
                for _, _, setter, step in pb:
                    if setter is not None:
                        setter(t)
                    step(t, h)
            if len(prev_src):
                ext[prev_dst] = ext[prev_src]
            if k % update_every == 0 and show_progress:
                if bar is None and _time.perf_counter() - wall0 > PROGRESS_AFTER_S:
                    bar = _progress(n_steps, t_stop - t0, k)
                elif bar is not None:
                    bar.update(update_every)
        if bar is not None:
            bar.close()
    except SimulationError as exc:
        error = exc
    except KeyboardInterrupt:
        error = SimulationError("(master)", t0 + k * h, "interrupted by the user")
    finally:
        if "gc_was_enabled" in locals() and gc_was_enabled:
            gc.enable()
        wall = _time.perf_counter() - wall0
        loop_wall = _time.perf_counter() - loop0 if "loop0" in locals() else 0.0
        for a in adapters:
            try:
                a.close(error is not None)
            except Exception:  # noqa: BLE001 - releasing must not hide the run's own error
                pass
        rec.close()
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    res = RunResult(columns, rec.table.copy(), units, error is None, error, str(scen.source), csv_path, None,
                    wall, k, (k * h), None, (loop0 - wall0) if "loop0" in locals() else wall)
    if prof is not None:
        # Per base step: each component's set/get/doStep time, and the master's own share (the
        # loop's wall time minus all of those: scheduling, NaN check, recording, delayed copies).
        total = sum(v for c in comps for v in prof[c.name].values())
        prof["(master)"]["total"] = max(0.0, loop_wall - total)
        res.profile = {name: {kk: vv / max(1, k) for kk, vv in d.items()} for name, d in prof.items()}
    if out_dir is not None:
        rec.write_npz(npz_path)
        res.npz_path = npz_path
        info = {"scenario": str(scen.source), "mode": "no-fmi" if st.no_fmi else "fmu", "ok": res.ok,
                "error": None if error is None else {"component": error.component, "time": error.time,
                                                     "variable": error.variable, "message": error.message},
                "start": t0, "stop": t_stop, "step": h, "steps_done": k, "wall_time_s": wall, "setup_time_s": res.setup_time,
                "real_time_factor": res.real_time_factor, "csv": csv_path.name, "npz": npz_path.name,
                "algorithm": st.algorithm}
        if res.profile:
            info["profile_s_per_step"] = res.profile
        write_json(out_dir / "run.json", info)
    return res


def _raise_nonfinite(vals: np.ndarray, pos: dict, comps, t: float) -> None:
    bad = np.flatnonzero(~np.isfinite(vals))
    if len(bad) == 0:
        return  # a finite overflow of the sum, not a NaN
    inv = {p: key for key, p in pos.items()}
    ci, var = inv[int(bad[0])]
    raise SimulationError(comps[ci].name, t, f"output is {vals[bad[0]]} (NaN/Inf)", var)


def _profiled_a(ops, comps, prof):
    pc = _time.perf_counter
    out = []
    for ci, m, op in ops:
        d = prof[comps[ci].name]
        key = "get" if "make_get" in op.__qualname__ else "set"

        def wrapped(t, op=op, d=d, key=key):
            a = pc()
            op(t)
            d[key] += pc() - a
        out.append((ci, m, wrapped))
    return out


def _profiled_b(ops, comps, prof):
    pc = _time.perf_counter
    out = []
    for ci, m, setter, step in ops:
        d = prof[comps[ci].name]

        def wset(t, setter=setter, d=d):
            a = pc()
            setter(t)
            d["set"] += pc() - a

        def wstep(t, dt, step=step, d=d):
            a = pc()
            step(t, dt)
            d["step"] += pc() - a
        out.append((ci, m, wset if setter is not None else None, wstep))
    return out


PROGRESS_AFTER_S = 2.0


def _progress(n_steps: int, horizon: float, done: int):
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return None
    return tqdm(total=n_steps, initial=done, unit="step", unit_scale=True, desc=f"simulating {horizon:g} s",
                leave=False, file=sys.stderr)


def fmu_libraries_loaded() -> bool:
    """True once this process has loaded an FMU's shared library (they are never unloaded)."""
    return bool(_UNZIPPED)


def exit_process(code: int) -> None:
    """End the process with ``code`` without running native library destructors.

    PythonFMU's binary (and FMUs importing numpy) can corrupt the heap while the process exits
    (seen as "corrupted double-linked list" and SIGABRT after a successful run, in our master, in
    pytest and in a C host), which would turn a success into exit code 134. Once an FMU library is
    loaded, this runs the atexit handlers, flushes the standard streams and leaves with
    ``os._exit``; otherwise it returns and the interpreter exits normally.
    """
    if not fmu_libraries_loaded():
        return
    import atexit
    import os

    try:
        atexit._run_exitfuncs()
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except Exception:  # noqa: BLE001
                pass
        os._exit(code)


def exit_main(code: int):
    """``raise SystemExit(exit_main(main()))`` for a command's ``__main__``: see exit_process."""
    exit_process(code)
    return code

