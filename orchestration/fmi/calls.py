"""How the loop calls an FMU's per-step functions: one class per way (FMPy's fmi2.py is the model).

Each :class:`CallPath` builds the three operations the loop makes on one instance each tick: set
the inputs (``op(t)``), get the outputs (``op(t)``) and step (``op(t, dt)``). They make the same FMI
calls with the same arguments, so results are bit-identical whichever is chosen (a test runs
them all); they differ in what a call costs inside the loop:

================  ==========================================================  ===================
class             calls                                                       for
================  ==========================================================  ===================
``Fmi2Ctypes``    FMPy's ctypes functions (argtypes; ``CDLL`` releases the    any FMI 2.0 FMU
                  GIL around the call)
``Fmi2PyDll``     the same symbols through ``ctypes.PyDLL``, no argtypes      PythonFMU FMUs
                  (GIL held, no per-argument conversion)
``Fmi2CModule``   the optional C module ``orchestration.fmi._fmicall`` calls  PythonFMU FMUs
                  the function pointers (well under 0.1 us against ~1 us)
``Fmi3Ctypes``    FMPy's FMI 3.0 ctypes functions                             any FMI 3.0 FMU
``Fmi3PyDll``     FMI 3.0 symbols through ``ctypes.PyDLL``                    PythonFMU3 FMUs
================  ==========================================================  ===================

Why the GIL matters: FMPy loads every library with ``ctypes.CDLL``, which releases the GIL around
each call, and PythonFMU's binary takes it straight back (``PyGILState_Ensure``) to run the face,
so each call pays a release and a re-acquire for nothing. The same library opened as
``ctypes.PyDLL`` (dlopen returns the loaded handle) keeps it. Only PythonFMU FMUs, which hold the
GIL for the whole call anyway, are called that way; any other FMU keeps FMPy's functions.

:func:`choose` is the one place that picks a path: the FMI version, whether the FMU was exported by
PythonFMU, whether the C module was compiled, and ``MARINE_FMU_CALLS`` (``c``, the default,
``raw`` or ``ffi``) which forces a slower path for comparisons (``make bench``'s ``auv_calls``).
"""
from __future__ import annotations

import ctypes
import os
from typing import Any, Callable, NamedTuple

import numpy as np

from orchestration.errors import ModelTerminated, UsageError

try:
    from orchestration.fmi import _fmicall
except ImportError:  # no C compiler at install time: the ctypes paths give the same results
    _fmicall = None

CALLS_ENV = "MARINE_FMU_CALLS"
CALL_PATHS = ("c", "raw", "ffi")


def c_module():
    """The optional C module of direct FMI 2.0 calls, or None where it was not compiled."""
    return _fmicall


SET, GET, STEP = 0, 1, 2
#: Plan kinds that are no FMI call: a connection's factor/offset and map (written into the
#: transformed slot its input is set from, master/layout.py), and an operation without a plan of
#: its own called back as its Python closure, ``op(t)`` or a step's ``op(t, dt)`` (master/cloop.py).
LINEAR, MAP, PYTHON, PYTHON_STEP = 3, 4, 5, 6
#: A copy of ``n`` values of ext (``src`` -> ``dst``): a recorded input's value as the master sets it
#: (master/recorded.py).
COPY = 7
#: The check that ext[src] is one of the ``n`` values of ``buf`` (an Enumeration input's items; its
#: stop is the instance's ``error(t, k)``: master/items.py).
ITEMS = 8
#: Machine type -> the C executor's code for it (orchestration/fmi/_fmiplan.c numbers them alike).
MTYPES = {"Float64": 0, "Float32": 1, "Int8": 2, "UInt8": 3, "Int16": 4, "UInt16": 5, "Int32": 6, "UInt32": 7,
          "Int64": 8, "UInt64": 9, "Boolean8": 10}


class PlanCall(NamedTuple):
    """One FMI call of an operation, described for the C executor (orchestration/master/cloop.py).

    An operation that carries ``plan`` (a list of these, in call order) promises that running
    them reproduces the closure exactly: same functions, arguments and values, the same skipping
    of unchanged inputs and the same checks. Anything a closure does beyond that (a transformation
    of the values, say) needs its own kind of call here (LINEAR, MAP), or no ``plan``: the C loop
    then calls the closure itself from C (PYTHON, PYTHON_STEP), with the GIL held."""

    kind: int                       # SET, GET, STEP; LINEAR, MAP, COPY, ITEMS; PYTHON, PYTHON_STEP
    abi: int                        # 2: fmi2 signatures; 3: fmi3 (the count of values twice, fmi3DoStep)
    mtype: str                      # machine type of the values (MTYPES); "Boolean8": a 1-byte bool
    fn: Any                         # function address (PYTHON kinds: the closure itself)
    c: int                          # instance handle
    vrs: Any = None                 # ctypes array of value references (None for a step)
    n: int = 0
    src: np.ndarray | None = None   # set, LINEAR, MAP: positions in ext the values come from
    dst: np.ndarray | None = None   # get of a typed batch, LINEAR, MAP: positions in ext the values go to
    buf: np.ndarray | None = None   # set: float64 gathering buffer; Float64 get: the view written;
                                    # LINEAR: [factor, offset]; MAP: the source values listed
    values: Any = None              # typed batch: the ctypes array the FMU reads or writes; MAP:
                                    # the target of each listed value (float64)
    # Whether the call needs the GIL (a PythonFMU library, a Python closure). No default: a call
    # left at a default of True made a native plan give the GIL up and take it back around every
    # native call (4x slower); one left at False would call Python without the GIL.
    hold_gil: bool | None = None
    inst: Any = None                # check(), call_failed(), name, log of the instance
    call: str = ""                  # the FMI function's name, for messages
    names: tuple = ()               # the variables (a get's wide-value message names one)
    wide: bool = False              # a get of 64-bit integers: values beyond 2^53 fail the run
    vtype: str = ""                 # the variables' machine type, for that message


def remember(inst, last: list) -> None:
    """Register a set's skip-unchanged cache with its instance (``FmuInstance.set_caches``)."""
    caches = getattr(inst, "set_caches", None)
    if caches is not None:
        caches.append(last)


def address(fn) -> int:
    """The address of a ctypes function."""
    return ctypes.cast(fn, ctypes.c_void_p).value


def handle(c) -> int:
    """An instance handle as an int (FMPy gives an int or a c_void_p)."""
    return c if isinstance(c, int) else (c.value or 0)


class CallPath:
    """The per-step operations of one instance (handle ``c``) through one way of calling it.

    ``inst`` (the instance adapter) gives the operations its ``name``, its log sink ``log`` (an
    Error-status message fails the call even with an OK status) and ``check(status, call, t)`` /
    ``call_failed(exc, call, t)``, which turn a bad status or a raised call into a SimulationError.
    """

    name = ""                    # the MARINE_FMU_CALLS value that selects it
    set_call, get_call, step_call = "fmi2SetReal", "fmi2GetReal", "fmi2DoStep"
    abi = 2                      # FMI version of the signatures (PlanCall.abi)
    holds_gil = True             # the calls keep the GIL (PyDLL, the C module); False: released

    def __init__(self, c: int, set_fn, get_fn, do_fn):
        self.c = c
        self.set_fn, self.get_fn, self.do_fn = set_fn, get_fn, do_fn
        self.addr = [address(fn) for fn in (set_fn, get_fn, do_fn)]

    def plan(self, kind: int, inst, **kw) -> list[PlanCall]:
        """The operation's call for the C executor."""
        call = (self.set_call, self.get_call, self.step_call)[kind]
        return [PlanCall(kind, self.abi, "Float64", self.addr[kind], handle(self.c), hold_gil=self.holds_gil,
                         inst=inst, call=call, **kw)]

    def values_args(self, vrs, n: int, values: np.ndarray, which: int) -> tuple:
        """Arguments of the set (which = 0) or get (1) call on ``values`` (an array the FMU reads
        or writes in place, alive as long as the operation)."""
        raise NotImplementedError

    def make_set(self, inst, vrs, n: int, ext: np.ndarray, src: np.ndarray) -> Callable[[float], None]:
        buf = np.zeros(n)
        args = self.values_args(vrs, n, buf, 0)
        setf, log, call = self.set_fn, inst.log, self.set_call
        last: list[bytes | None] = [None]
        remember(inst, last)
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
            except Exception as exc:  # noqa: BLE001 - see FmuInstance.call_failed
                raise inst.call_failed(exc, call, t) from None
            if st > 1 or log.error_count:
                inst.check(st, call, t)
        op.plan = self.plan(SET, inst, vrs=vrs, n=n, src=src, buf=buf)  # type: ignore[attr-defined]  # an operation carries its plan
        return op

    def make_get(self, inst, vrs, n: int, view: np.ndarray) -> Callable[[float], None]:
        """The FMU writes straight into ``view`` (a slice of the loop's value array)."""
        args = self.values_args(vrs, n, view, 1)
        getf, log, call = self.get_fn, inst.log, self.get_call

        def op(t: float) -> None:
            try:
                st = getf(*args)
            except Exception as exc:  # noqa: BLE001 - see FmuInstance.call_failed
                raise inst.call_failed(exc, call, t) from None
            if st > 1 or log.error_count:
                inst.check(st, call, t)
        op.plan = self.plan(GET, inst, vrs=vrs, n=n, buf=view)  # type: ignore[attr-defined]  # an operation carries its plan
        return op

    def make_step(self, inst) -> Callable[[float, float], None]:
        op = self._make_step(inst)
        op.plan = self.plan(STEP, inst)  # type: ignore[attr-defined]  # an operation carries its plan
        return op

    def _make_step(self, inst) -> Callable[[float, float], None]:
        raise NotImplementedError


class Fmi2Ctypes(CallPath):
    """FMPy's ctypes functions (argtypes, GIL released): any FMI 2.0 FMU."""

    name = "ffi"
    holds_gil = False

    def values_args(self, vrs, n, values, which):
        return (self.c, vrs, n, values.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))

    def _make_step(self, inst):
        do, c, log, cd, check = self.do_fn, self.c, inst.log, ctypes.c_double, inst.check

        def op(t: float, dt: float) -> None:
            st = do(c, cd(t), cd(dt), 1)
            if st > 1 or log.error_count:
                check(st, "fmi2DoStep", t)
        return op


class Fmi2PyDll(CallPath):
    """Bare ``ctypes.PyDLL`` pointers without argtypes (GIL held): PythonFMU FMUs."""

    name = "raw"

    def values_args(self, vrs, n, values, which):
        c, nn = ctypes.c_void_p(self.c), ctypes.c_size_t(n)
        return (c, vrs, nn, values.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))

    def _make_step(self, inst):
        cd = ctypes.c_double
        do, c, log, one, h = self.do_fn, ctypes.c_void_p(self.c), inst.log, ctypes.c_int(1), [0.0, cd(0.0)]

        def op(t: float, dt: float) -> None:
            if dt != h[0]:
                h[0], h[1] = dt, cd(dt)   # the step size rarely changes: keep its ctypes double
            try:
                st = do(c, cd(t), h[1], one)
            except Exception as exc:  # noqa: BLE001 - see FmuInstance.call_failed
                raise inst.call_failed(exc, "fmi2DoStep", t) from None
            if st > 1 or log.error_count:
                inst.check(st, "fmi2DoStep", t)
        return op


class Fmi2CModule(CallPath):
    """The C module ``orchestration.fmi._fmicall`` calls the PyDLL function pointers (GIL held).

    Its arguments are plain addresses, so the objects behind them (the value-reference arrays and
    value buffers) are kept in ``keep`` as long as the operations live."""

    name = "c"

    def __init__(self, c, set_fn, get_fn, do_fn):
        super().__init__(c, set_fn, get_fn, do_fn)     # self.addr: the PyDLL functions' addresses
        self.set_fn, self.get_fn, self.do_fn = _fmicall.vr_values, _fmicall.vr_values, _fmicall.do_step
        self.keep: list = []

    def values_args(self, vrs, n, values, which):
        self.keep.extend((vrs, values))
        return (self.addr[which], self.c, ctypes.addressof(vrs), n, values.ctypes.data)

    def _make_step(self, inst):
        do, c, log, fn = self.do_fn, self.c, inst.log, self.addr[2]

        def op(t: float, dt: float) -> None:
            try:
                st = do(fn, c, t, dt)
            except Exception as exc:  # noqa: BLE001 - see FmuInstance.call_failed
                raise inst.call_failed(exc, "fmi2DoStep", t) from None
            if st > 1 or log.error_count:
                inst.check(st, "fmi2DoStep", t)
        return op


class Fmi3Ctypes(CallPath):
    """FMPy's FMI 3.0 ctypes functions (Float64 values; the counts of value references and of
    values differ where a batch holds an array)."""

    name = "ffi"
    set_call, get_call, step_call = "fmi3SetFloat64", "fmi3GetFloat64", "fmi3DoStep"
    abi = 3
    holds_gil = False

    def __init__(self, c, set_fn, get_fn, do_fn):
        super().__init__(c, set_fn, get_fn, do_fn)
        # fmi3DoStep's outputs: eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime
        self.flags: list[ctypes.c_bool | ctypes.c_double] = [ctypes.c_bool(False), ctypes.c_bool(False),
                                                            ctypes.c_bool(False), ctypes.c_double(0.0)]

    def values_args(self, vrs, n, values, which):
        # len(vrs) < n where the batch holds an array: one reference, all its elements
        return (self.c, vrs, len(vrs), values.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), n)

    def _handle(self):
        """(instance handle, noSetFMUStatePriorToCurrentPoint) as this path passes them."""
        return self.c, True

    def _make_step(self, inst):
        do, log, cd, name = self.do_fn, inst.log, ctypes.c_double, inst.name
        c, yes = self._handle()
        term = self.flags[1]
        refs = [ctypes.byref(x) for x in self.flags]

        def op(t, dt):
            try:
                st = do(c, cd(t), cd(dt), yes, *refs)
            except Exception as exc:  # noqa: BLE001 - see FmuInstance.call_failed
                raise inst.call_failed(exc, "fmi3DoStep", t) from None
            if st > 1 or log.error_count:
                inst.check(st, "fmi3DoStep", t)
            if term.value:
                raise ModelTerminated(name, t, "terminateSimulation from fmi3DoStep")
        return op


class Fmi3PyDll(Fmi3Ctypes):
    """FMI 3.0 symbols through ``ctypes.PyDLL`` without argtypes (GIL held): PythonFMU3 FMUs."""

    name = "raw"
    holds_gil = True

    def values_args(self, vrs, n, values, which):
        c, nvr, nn = ctypes.c_void_p(self.c), ctypes.c_size_t(len(vrs)), ctypes.c_size_t(n)
        return (c, vrs, nvr, values.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), nn)

    def _handle(self):
        return ctypes.c_void_p(self.c), ctypes.c_bool(True)


def wanted() -> str:
    """The call path asked for in the environment (``MARINE_FMU_CALLS``, default ``c``)."""
    want = os.environ.get(CALLS_ENV, "c")
    if want not in CALL_PATHS:
        raise UsageError(f"{CALLS_ENV}: expected one of {', '.join(CALL_PATHS)}, got {want!r}")
    return want


def _pydll_functions(lib_path: str, names: tuple[str, str, str]) -> list:
    lib = ctypes.PyDLL(lib_path)
    fns = []
    for name in names:
        fn = getattr(lib, name)
        fn.restype = ctypes.c_int
        fns.append(fn)
    return fns


def choose(fmi3: bool, python_fmu: bool, functions: dict, lib_path: str, c: int) -> CallPath:
    """The call path for one instance (handle ``c``) of an FMU whose FMPy function table is
    ``functions`` and whose library is ``lib_path``: the fastest this installation allows for a
    PythonFMU FMU unless ``MARINE_FMU_CALLS`` asks for a slower one; FMPy's functions otherwise."""
    slow, fast = (Fmi3Ctypes, Fmi3PyDll) if fmi3 else (Fmi2Ctypes, Fmi2PyDll)
    names = (fast.set_call, fast.get_call, fast.step_call)
    want = wanted()
    if not python_fmu or want == "ffi":
        return slow(c, *(functions[n] for n in names))
    fns = _pydll_functions(lib_path, names)
    if want == "c" and not fmi3 and _fmicall is not None:
        return Fmi2CModule(c, *fns)
    return fast(c, *fns)
