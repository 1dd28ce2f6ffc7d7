"""One FMU instance for the loop: instantiate, set parameters, initialise, per-step operations, release.

``open`` instantiates, sets the parameters and enters initialisation mode; the master then sets the
connected inputs from their sources (``master/initialisation.py``) and calls ``exit_initialization``.

:class:`Fmu2Instance` (FMI 2.0) and :class:`Fmu3Instance` (FMI 3.0) share :class:`FmuInstance`:
status checks, the batched set/get on cached ctypes arrays that their :class:`~orchestration.fmi.calls.CallPath`
builds, and release. Every FMI status is checked (a Discard is a failure: ``FMU2Slave.doStep``
would hide it, FMPy #534), every Error-status log message of an FMU fails the run, and an
instance that returned Fatal is never called again (PythonFMU defect A of docs/fmi-notes.md: calling into it again can
crash the process).
"""
from __future__ import annotations

import ctypes
from typing import Any, Callable

import numpy as np

from orchestration.errors import ModelTerminated, SimulationError, StepDiscarded
from orchestration.fmi import calls, logs, typed
from orchestration.fmi.adapter import ComponentAdapter
from orchestration.fmi.arrays import array_runs, batch_vrs
from orchestration.fmi.describe import MODEL_EXCHANGE
from orchestration.fmi.loader import FmuLoader
from orchestration.fmi.me_slot import ModelExchangeSlot
from orchestration.runstatus import status as run_status

STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]


class FmuInstance(ComponentAdapter):
    """What the FMI 2.0 and 3.0 instances share. A subclass instantiates and enters
    initialisation mode in ``_open``, leaves it in ``exit_initialization``, and sets ``calls``
    (the per-step call path), ``vr`` (name -> value reference) and ``prefix`` ("fmi2"/"fmi3")."""

    prefix = "fmi2"
    fmi3 = False
    # Set by a subclass's _open: FMPy's wrapper and its key in the loader, the FMI function table
    # (name -> function) and the instance pointer.
    fmu: Any
    _wrapper_key: Any
    _f: dict[str, Any]
    c: Any

    def __init__(self, cs, loader: FmuLoader, log_level: str = logs.DEFAULT_LEVEL):
        self.name = cs.name
        self.cs = cs
        self.loader = loader
        self.fatal = False
        self.instantiated = False
        self.initialized = False
        self.log_level = log_level
        self.log = logs.make_sink(cs.name, log_level)     # the instance's log messages, bounded
        self.calls: calls.CallPath | None = None
        # The skip-unchanged caches of its input sets: forgotten when its state is set back
        # (master/retry.py), which puts back the inputs it held then, not the last ones set.
        self.set_caches: list[list] = []

    def open(self, unzipdir: str, t0: float, stop: float) -> None:
        self._open(unzipdir, t0, stop)
        self.vr = {v.name: v.vr for v in self.cs.itf.variables.values()}
        python_fmu = self.cs.itf.generation_tool.startswith("PythonFMU")
        self.calls = calls.choose(self.fmi3, python_fmu, self._f, self.fmu.dll._name, self.c)

    def _open(self, unzipdir: str, t0: float, stop: float) -> None:
        raise NotImplementedError

    def exit_initialization(self, t0: float) -> None:
        """Leave initialisation mode, once every connected input holds its source's value."""
        raise NotImplementedError

    def check(self, status: int, call: str, t: float, variable: str | None = None) -> None:
        if status >= 2 or self.log.error_count:
            if status == 4:
                self.fatal = True
            # PythonFMU delivers a message logged while instantiating with the next call, so the
            # message, not the call it arrived with, is what the user needs.
            if status == 2 and call == "fmi2DoStep" and self._fmi2_terminated():
                raise ModelTerminated(self.name, t, "fmi2DoStep returned Discard with fmi2Terminated")
            msg = self.log.last_error() or f"{call} returned {STATUS[status] if 0 <= status < 6 else status}"
            if status == 2 and call.endswith("DoStep"):
                raise StepDiscarded(self.name, t, msg, variable)   # master/retry.py may retry it shorter
            raise SimulationError(self.name, t, msg, variable)

    def narrow_logging(self, fn) -> None:
        """Enable only the error and warning categories the model description lists (all of them
        with ``--log debug``, see logs.enabled_categories), with ``fn``, the FMU's raw
        fmi2SetDebugLogging / fmi3SetDebugLogging. Its status is not checked: logging stays as
        instantiated where the FMU refuses, and an Error-status message it logs fails the run at
        the next call, as any other."""
        names = logs.enabled_categories(self.cs.itf.log_categories, self.log_level)
        if names is not None and fn is not None:
            fn(self.c, 1, len(names), logs.category_array(names))

    def _fmi2_terminated(self) -> bool:
        """After a Discard from fmi2DoStep: does the FMU ask to end the simulation (FMI 2.0 4.2.3,
        ``fmi2GetBooleanStatus(fmi2Terminated)``)? False when it says no or cannot say."""
        fn = self._f.get("fmi2GetBooleanStatus") if isinstance(getattr(self, "_f", None), dict) else None
        if fn is None or self.log.error_count:
            return False
        value = ctypes.c_int(0)
        try:
            st = fn(self.c, 3, ctypes.byref(value))   # fmi2Terminated
        except Exception:  # noqa: BLE001 - an FMU without the function: a plain Discard
            return False
        return st == 0 and bool(value.value)

    def call_failed(self, exc: BaseException, call: str, t: float) -> SimulationError:
        """A GIL-holding call (PyDLL or the C module) raises only if the library left a Python
        error set: the instance is then not called again."""
        self.fatal = True
        return SimulationError(self.name, t, f"{call} raised {type(exc).__name__}: {exc}")

    def _vrs(self, names: list[str]):
        # one reference per scalar, one per FMI 3 array (whose elements follow each other)
        refs = batch_vrs(self.cs.itf, names) if self.cs.itf.arrays else [self.vr[x] for x in names]
        return (ctypes.c_uint * len(refs))(*refs)

    def make_set(self, names: list[str], ext: np.ndarray, src: np.ndarray) -> Callable[[float], None]:
        if typed.groups(self.cs.itf, names) is not None:   # not all Float64: one call per type
            return typed.split_set(self, names, ext, src, lambda sub, s: self.make_set(sub, ext, s))
        return self.calls.make_set(self, self._vrs(names), len(names), ext, src)

    def make_get(self, names: list[str], ext: np.ndarray, lo: int, hi: int) -> Callable[[float], None]:
        if typed.groups(self.cs.itf, names) is not None:
            return typed.split_get(self, names, ext, lo)
        return self.calls.make_get(self, self._vrs(names), len(names), ext[lo:hi])

    def make_step(self) -> Callable[[float, float], None]:
        return self.calls.make_step(self)

    def _mark(self, call: str, t: float | None = None) -> None:
        """Say in the run's status record which FMI function is called next (runstatus.py)."""
        run_status().at(self.name, call, t)

    def close(self, failed: bool) -> None:
        self.loader.logs.forget(self.log)
        if not self.instantiated or self.fatal:
            return  # never call into an instance that returned Fatal (PythonFMU defect A)
        # The library stays loaded (see FmuLoader.extract).
        if self.initialized:
            self._mark(f"{self.prefix}Terminate")
            self._f[f"{self.prefix}Terminate"](self.c)
        self._mark(f"{self.prefix}FreeInstance")
        self._f[f"{self.prefix}FreeInstance"](self.c)
        self.loader.release_wrapper(self._wrapper_key, self.fmu)


class Fmu2Instance(FmuInstance):
    """An FMI 2.0 co-simulation FMU through FMPy's low-level API (raw function pointers)."""

    def _open(self, unzipdir: str, t0: float, stop: float) -> None:
        from fmpy.fmi2 import FMU2Slave

        self.fmu, self._wrapper_key = self.loader.wrapper(FMU2Slave, self.cs.itf, unzipdir, self.name)
        sink = self.log
        cb = fmi2_callbacks(sink, self.loader)
        self._cb = cb  # keep the callbacks alive as long as the instance
        f = getattr(self.fmu, "_functions", None)
        if not f:  # pragma: no cover - FMPy without raw function table
            raise SimulationError(self.name, t0, "this FMPy version exposes no raw FMI function table (need fmpy>=0.3.20)")
        self._f = f
        self._mark("fmi2Instantiate", t0)
        try:
            self.fmu.instantiate(callbacks=cb, loggingOn=True)
        except Exception as exc:  # noqa: BLE001 - FMPy's instantiate raises bare Exception
            raise SimulationError(self.name, t0, f"instantiation failed: {sink.last_error() or exc}") from None
        self.instantiated = True
        self.c = self.fmu.component
        self.loader.dedupe_sys_path()
        if sink.error_count:
            raise SimulationError(self.name, t0, f"instantiation failed: {sink.last_error()}")
        self.narrow_logging(f.get("fmi2SetDebugLogging"))
        self._mark("fmi2SetupExperiment")
        self.check(f["fmi2SetupExperiment"](self.c, 0, 0.0, t0, 1, stop), "fmi2SetupExperiment", t0)
        self._mark("setting the parameters")
        self._set_params(t0)
        self._mark("fmi2EnterInitializationMode")
        self.check(f["fmi2EnterInitializationMode"](self.c), "fmi2EnterInitializationMode", t0)

    def exit_initialization(self, t0: float) -> None:
        self._mark("fmi2ExitInitializationMode", t0)
        self.check(self._f["fmi2ExitInitializationMode"](self.c), "fmi2ExitInitializationMode", t0)
        self.initialized = True

    def _set_params(self, t0: float) -> None:
        from fmpy.fmi2 import fmi2Boolean, fmi2Integer, fmi2Real, fmi2ValueReference

        groups: dict[str, list] = {"Real": [], "Integer": [], "Boolean": []}
        strings = []
        for var, v in self.cs.params + self.cs.start_values:
            if var.type == "String":
                strings.append((var, v))
            else:   # an FMI 2 Enumeration is set as an Integer
                groups["Integer" if var.type == "Enumeration" else var.type].append((var.vr, v))
        typed.set_strings(self, strings, t0)
        for tname, ctype, fname in (("Real", fmi2Real, "fmi2SetReal"), ("Integer", fmi2Integer, "fmi2SetInteger"),
                                    ("Boolean", fmi2Boolean, "fmi2SetBoolean")):
            items = groups[tname]
            if not items:
                continue
            vrs = (fmi2ValueReference * len(items))(*[i[0] for i in items])
            vals = (ctype * len(items))(*[(int(bool(i[1])) if tname == "Boolean" else i[1]) for i in items])
            self.check(self._f[fname](self.c, vrs, len(items), vals), f"{fname} (parameters)", t0)


class Fmu1Instance(Fmu2Instance):
    """An FMI 1.0 co-simulation FMU through FMPy's FMU1Slave, called like an FMI 2.0 one.

    FMI 1.0's set/get of Real and Integer and its doStep take the FMI 2.0 arguments (``newStep``
    is a char there, passed as 1 like FMI 2.0's int), so the FMI 2.0 call paths run it once its
    functions are filed under the FMI 2.0 names. FMPy declares the status-returning FMI 1.0
    functions as returning a string (docs/fmi-notes.md): they are given an int result here, or
    a failing status would be read as a pointer."""

    _NAMES = {"fmi2SetReal": "fmi1SetReal", "fmi2GetReal": "fmi1GetReal", "fmi2SetInteger": "fmi1SetInteger",
              "fmi2GetInteger": "fmi1GetInteger", "fmi2SetString": "fmi1SetString", "fmi2DoStep": "fmi1DoStep",
              "fmi2Terminate": "fmi1TerminateSlave", "fmi2FreeInstance": "fmi1FreeSlaveInstance"}

    def _open(self, unzipdir: str, t0: float, stop: float) -> None:
        from fmpy.fmi1 import FMU1Slave, fmi1True

        self.fmu, self._wrapper_key = self.loader.wrapper(FMU1Slave, self.cs.itf, unzipdir, self.name)
        for name in ("fmi1InitializeSlave", "fmi1DoStep", "fmi1TerminateSlave", "fmi1GetStatus", "fmi1CancelStep",
                     "fmi1SetReal", "fmi1GetReal", "fmi1SetInteger", "fmi1GetInteger", "fmi1SetString"):
            self.fmu._functions[name].restype = ctypes.c_int
        self._f = {n2: self.fmu._functions[n1] for n2, n1 in self._NAMES.items()}
        # FMI 1.0's logger has no environment: its messages come by instance name, through FMPy's
        # proxy (which formats them) and the router, into the same bounded sink.
        sink, router = self.log, self.loader.logs
        cb = router.fmi1_callbacks()
        router.listen(sink)
        self._cb = cb
        self._mark("fmiInstantiateSlave", t0)
        try:
            self.fmu.instantiate(functions=cb, loggingOn=True)
        except Exception as exc:  # noqa: BLE001 - FMPy's instantiate raises bare Exception
            raise SimulationError(self.name, t0, f"instantiation failed: {sink.last_error() or exc}") from None
        if not self.fmu.component:
            raise SimulationError(self.name, t0, f"instantiation failed: {sink.last_error() or 'fmiInstantiateSlave returned NULL'}")
        self.instantiated = True
        self.c = self.fmu.component
        if sink.error_count:
            raise SimulationError(self.name, t0, f"instantiation failed: {sink.last_error()}")
        self._mark("setting the parameters")
        self._set_params(t0)
        self._mark("fmiInitializeSlave")
        self.check(self.fmu._functions["fmi1InitializeSlave"](self.c, t0, fmi1True, stop), "fmiInitializeSlave", t0)
        self.initialized = True

    def exit_initialization(self, t0: float) -> None:
        """FMI 1.0 has no initialisation mode: fmiInitializeSlave (in ``_open``) initialised the
        FMU; inputs set after it, as the master's initialisation sets them, hold from the first step."""


class Fmu3Instance(FmuInstance):
    """An FMI 3.0 co-simulation FMU through FMPy's FMU3Slave (Float64 scalars)."""

    prefix = "fmi3"
    fmi3 = True

    def _open(self, unzipdir: str, t0: float, stop: float) -> None:
        from fmpy.fmi3 import FMU3Slave

        self.fmu, self._wrapper_key = self.loader.wrapper(FMU3Slave, self.cs.itf, unzipdir, self.name)
        sink = self.log
        self._f = self.fmu._functions
        self._mark("fmi3InstantiateCoSimulation", t0)
        try:
            # loggingOn: an FMU may drop even its Error-status messages when logging is off, and the
            # message is what the user needs (FMI 3 messages arrive formatted: one callback each).
            if logs.in_c(sink):
                _instantiate3_in_c(self.fmu, sink)
            else:
                def logger(env, status, category, message):
                    sink.add(status, category, message)
                self.fmu.instantiate(loggingOn=True, logMessage=logger)
        except Exception as exc:  # noqa: BLE001 - FMPy's instantiate raises bare Exception
            raise SimulationError(self.name, t0, f"instantiation failed: {sink.last_error() or exc}") from None
        self.instantiated = True
        self.c = self.fmu.component
        self.narrow_logging(self._f.get("fmi3SetDebugLogging"))
        self._set_params(t0)
        self._call(lambda: self.fmu.enterInitializationMode(startTime=t0, stopTime=stop), "fmi3EnterInitializationMode", t0)

    def exit_initialization(self, t0: float) -> None:
        self._call(self.fmu.exitInitializationMode, "fmi3ExitInitializationMode", t0)
        self.initialized = True

    def _call(self, fn, call, t):
        from fmpy.fmi1 import FMICallException
        self._mark(call, t)
        try:
            fn()
        except FMICallException as exc:
            self.check(exc.status, call, t)
        self.check(0, call, t)

    def _set_params(self, t0: float) -> None:
        # Structural parameters first, in configuration mode (FMI 3.0 section 3.2.2): the sizes of
        # the arrays set next depend on them. Left at their defaults, the FMU is never configured.
        structural = [(var, v) for var, v in self.cs.params if var.causality == "structuralParameter"]
        if structural:
            self._call(self.fmu.enterConfigurationMode, "fmi3EnterConfigurationMode", t0)
            self._set_values(structural, t0)
            self._call(self.fmu.exitConfigurationMode, "fmi3ExitConfigurationMode", t0)
        typed.set_strings(self, [(var, v) for var, v in self.cs.params + self.cs.start_values
                                 if var.fmi_type == "String"], t0)
        self._set_values([(var, v) for var, v in self.cs.params
                          if var.fmi_type != "String" and var.causality != "structuralParameter"], t0)

    def _set_values(self, pairs: list, t0: float) -> None:
        # FMI 3 has one setter per machine type: a Float32 or Int64 parameter set through
        # setFloat64 / setInt32 would be misread by the FMU. An array is set whole, in one call.
        for var, values in array_runs(pairs):
            ftype = var.fmi_type or {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}.get(var.type, "")
            if ftype == "Enumeration":
                ftype = "Int64"
            setter = getattr(self.fmu, f"set{ftype}", None)
            if setter is None:
                raise SimulationError(self.name, t0, f"parameter {var.name!r} of type {ftype} cannot be set by this master")
            conv = float if ftype.startswith("Float") else bool if ftype == "Boolean" else int
            vals = [conv(v) for v in values]
            self._call(lambda setter=setter, var=var, vals=vals: setter([var.vr], vals), f"fmi3Set{ftype}", t0)


class ModelExchangeInstance(ModelExchangeSlot):
    """A model-exchange component (FMI 2.0 or 3.0): the master's solver integrates it between
    communication points (orchestration.fmi.model_exchange); its log sink is given its messages
    as any instance's (FMI 3 ones through FMPy's callback, then ``add``)."""

    def __init__(self, cs, loader: FmuLoader, log_level: str = logs.DEFAULT_LEVEL):
        self.loader = loader
        log = logs.make_sink(cs.name, log_level)
        super().__init__(cs, log, fmi2_callbacks(log, loader),
                         logs.enabled_categories(cs.itf.log_categories, log_level))

    def close(self, failed: bool = False) -> None:
        self.loader.logs.forget(self.log)
        super().close(failed)


def fmi2_callbacks(sink, loader: FmuLoader):
    """The FMI 2 callback struct an instance whose messages go to ``sink`` is given: the C sink's
    own (its C logger, the sink as componentEnvironment), else the process's, routed by name."""
    if logs.in_c(sink):
        from fmpy.fmi2 import fmi2CallbackFunctions
        return fmi2CallbackFunctions.from_address(sink.callbacks_address)
    loader.logs.listen(sink)
    return loader.logs.fmi2_callbacks()


def _instantiate3_in_c(fmu, sink) -> None:
    """FMPy's ``FMU3Slave.instantiate(loggingOn=True)`` with the C sink's logger and the sink as
    instanceEnvironment (FMPy passes none, so a C logger could not tell its instances apart)."""
    import os
    from fmpy.fmi3 import fmi3IntermediateUpdateCallback, fmi3LogMessageCallback, fmi3ValueReference

    fmu.logMessage = fmi3LogMessageCallback(logs.c_module().logger3_address)
    fmu.intermediateUpdate = fmi3IntermediateUpdateCallback()
    required = (fmi3ValueReference * 0)()
    resources = os.path.join(fmu.unzipDirectory, "resources") + os.path.sep
    fmu.component = fmu.fmi3InstantiateCoSimulation(
        fmu.instanceName.encode("utf-8"), fmu.guid.encode("utf-8"), resources.encode("utf-8"), False, True, False,
        False, required, 0, ctypes.c_void_p(sink.environment), fmu.logMessage, fmu.intermediateUpdate)
    if not fmu.component:
        raise Exception("Failed to instantiate FMU")   # FMPy's own words, as its instantiate says it


def open_fmu(cs, loader: FmuLoader, t0: float, stop: float, opened: list[ComponentAdapter],
             log_level: str = logs.DEFAULT_LEVEL) -> FmuInstance | ModelExchangeInstance:
    """Extract and instantiate one component's FMU and enter its initialisation mode (left by
    ``exit_initialization``). The instance is appended to ``opened`` before it is instantiated, so
    one whose initialisation fails is still released. ``log_level``: ``--log`` (fmi/logs.py)."""
    cls: type[FmuInstance] | type[ModelExchangeInstance]
    if cs.interface == MODEL_EXCHANGE:
        cls = ModelExchangeInstance
    else:
        cls = {"3": Fmu3Instance, "1": Fmu1Instance}.get(cs.itf.fmi_version[:1], Fmu2Instance)
    unzipped = loader.extract(cs.fmu_path.resolve(), cs.name, cs.itf.generation_tool.startswith("PythonFMU"))
    inst = cls(cs, loader, log_level)
    opened.append(inst)
    inst.open(unzipped, t0, stop)
    return inst
