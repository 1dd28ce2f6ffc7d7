"""Set and get values of every numeric FMI type, batched per type, through FMPy's ctypes functions.

The loop keeps every value in one float array (``ext``, see ``master/layout.py``): a Float64 is
stored as it is, and so is every value of Float32, Int8 ... UInt32, Boolean (0/1) and an
Enumeration (its item's value), which a double holds exactly. Int64 and UInt64 are exact up to
2^53; a value beyond that fails the run naming the variable rather than being rounded silently.

An instance whose batch is all Float64 (every block of this project) never comes here: its call
path's own set/get stays as fast as before. A batch that mixes types is split into one call per
type (``fmi2SetInteger`` for all its Integer inputs, ``fmi3SetInt16`` for all its Int16 ones, ...)
on cached ctypes arrays. String parameters and fixed String inputs are set once, before
initialisation; a String-to-String connection gets and sets its texts once per tick
(:func:`make_get_strings`, :func:`make_set_strings`), outside the float array.
"""
from __future__ import annotations

import ctypes
from typing import TYPE_CHECKING, Callable

import numpy as np

from orchestration.errors import SimulationError
from orchestration.fmi.arrays import batch_vrs
from orchestration.fmi.calls import GET, SET, PlanCall, address, handle, remember

if TYPE_CHECKING:
    from orchestration.fmi.describe import Variable

#: FMI 2 function suffix and C type per machine type (fmi2Boolean is a C int).
_FMI2 = {"Float64": ("Real", ctypes.c_double), "Int32": ("Integer", ctypes.c_int),
         "Enumeration": ("Integer", ctypes.c_int), "Boolean": ("Boolean", ctypes.c_int)}
#: FMI 3 function suffix and C type per machine type (an Enumeration is set and got as Int64).
_FMI3 = {"Float64": ("Float64", ctypes.c_double), "Float32": ("Float32", ctypes.c_float),
         "Int8": ("Int8", ctypes.c_int8), "UInt8": ("UInt8", ctypes.c_uint8),
         "Int16": ("Int16", ctypes.c_int16), "UInt16": ("UInt16", ctypes.c_uint16),
         "Int32": ("Int32", ctypes.c_int32), "UInt32": ("UInt32", ctypes.c_uint32),
         "Int64": ("Int64", ctypes.c_int64), "UInt64": ("UInt64", ctypes.c_uint64),
         "Enumeration": ("Int64", ctypes.c_int64), "Boolean": ("Boolean", ctypes.c_bool)}
_EXACT = 2.0 ** 53


def groups(itf, names: list[str]) -> list[tuple[str, np.ndarray]] | None:
    """``names`` split by machine type: [(type, positions in names)], or None when every one is
    a Float64 (the call path's own batched call then serves the whole batch)."""
    types = [itf.variables[n].machine_type for n in names]
    if all(t == "Float64" for t in types):
        return None
    out: dict[str, list[int]] = {}
    for i, t in enumerate(types):
        out.setdefault(t, []).append(i)
    return [(t, np.array(idx, dtype=np.intp)) for t, idx in out.items()]


def _function(inst, mtype: str, verb: str):
    """(function name, FMPy ctypes function, C value type) of ``verb`` ("Set"/"Get") for ``mtype``."""
    table = _FMI3 if inst.fmi3 else _FMI2
    if mtype not in table:
        raise SimulationError(inst.name, 0.0, f"values of type {mtype} cannot be exchanged by this master")
    suffix, ctype = table[mtype]
    name = f"{inst.prefix}{verb}{suffix}"
    return name, inst._f[name], ctype


def _args(inst, vrs, n: int, values) -> tuple:
    # FMI 3: an array is one value reference and all its elements (fmi/arrays.py)
    return (inst.c, vrs, len(vrs), values, n) if inst.fmi3 else (inst.c, vrs, n, values)


def _vrs(inst, names: list[str]):
    refs = batch_vrs(inst.cs.itf, names)
    return (ctypes.c_uint * len(refs))(*refs)


def _plan_type(ctype) -> str:
    """The C executor's name of the values a ``ctype`` array holds (calls.MTYPES): by their numpy
    dtype, which is how the Python operations convert them (an FMI 2 Boolean is a C int)."""
    name = np.dtype(ctype).name
    return "Boolean8" if name == "bool" else name.replace("uint", "UInt").replace("int", "Int").replace("float", "Float")


def _plan(kind: int, inst, mtype: str, fn, ctype, call: str, **kw) -> list[PlanCall]:
    # FMPy's ctypes functions release the GIL around the call; so does the C executor.
    return [PlanCall(kind, 3 if inst.fmi3 else 2, _plan_type(ctype), address(fn), handle(inst.c),
                     hold_gil=False, inst=inst, call=call, **kw)]


def make_set(inst, mtype: str, names: list[str], ext: np.ndarray, src: np.ndarray) -> Callable[[float], None]:
    """One batched set of ``names`` (all of machine type ``mtype``) from ``ext[src]``."""
    call, fn, ctype = _function(inst, mtype, "Set")
    n = len(names)
    vrs = _vrs(inst, names)
    values = (ctype * n)()
    view = np.ctypeslib.as_array(values)
    buf = np.zeros(n)
    args = _args(inst, vrs, n, values)
    last: list[bytes | None] = [None]
    remember(inst, last)
    log, take = inst.log, ext.take

    def op(t: float) -> None:
        take(src, None, buf)
        key = buf.tobytes()
        if key == last[0]:      # unchanged inputs need no call (FMI 2.0 3.2.3)
            return
        last[0] = key
        view[:] = buf           # exact: the values were checked against the input's type
        st = fn(*args)
        if st > 1 or log.error_count:
            inst.check(st, call, t)
    op.plan = _plan(SET, inst, mtype, fn, ctype, call, vrs=vrs, n=n, src=src, buf=buf, values=values,  # type: ignore[attr-defined]  # an operation carries its plan
                    names=tuple(names))
    return op


def make_get(inst, mtype: str, names: list[str], ext: np.ndarray, pos: np.ndarray) -> Callable[[float], None]:
    """One batched get of ``names`` (all of machine type ``mtype``) into ``ext[pos]``."""
    call, fn, ctype = _function(inst, mtype, "Get")
    n = len(names)
    vrs = _vrs(inst, names)
    values = (ctype * n)()
    view = np.ctypeslib.as_array(values)
    args = _args(inst, vrs, n, values)
    log = inst.log
    wide = mtype in ("Int64", "UInt64", "Enumeration") and inst.fmi3

    def op(t: float) -> None:
        st = fn(*args)
        if st > 1 or log.error_count:
            inst.check(st, call, t)
        ext[pos] = view
        if wide and np.any(np.abs(ext[pos]) > _EXACT):
            k = int(np.flatnonzero(np.abs(ext[pos]) > _EXACT)[0])
            raise SimulationError(inst.name, t, f"{mtype} value {int(view[k])} is beyond 2^53, which the master's "
                                  f"value array cannot hold exactly", names[k])
    op.plan = _plan(GET, inst, mtype, fn, ctype, call, vrs=vrs, n=n, dst=np.asarray(pos, dtype=np.intp),  # type: ignore[attr-defined]  # as above
                    values=values, names=tuple(names), wide=wide, vtype=mtype)
    return op


def wide_error(pc: PlanCall, t: float, k: int) -> SimulationError:
    """The error of a typed get whose ``k``-th value is beyond 2^53 (the C executor's stop)."""
    view = np.ctypeslib.as_array(pc.values)
    return SimulationError(pc.inst.name, t, f"{pc.vtype} value {int(view[k])} is beyond 2^53, which the master's "
                           f"value array cannot hold exactly", pc.names[k])


def split_set(inst, names: list[str], ext: np.ndarray, src: np.ndarray, float64_set) -> Callable[[float], None]:
    """A set of mixed types: one batched call per type (``float64_set(names, src)`` for Float64)."""
    ops = []
    for mtype, idx in groups(inst.cs.itf, names):
        sub = [names[i] for i in idx]
        ops.append(float64_set(sub, src[idx]) if mtype == "Float64" else make_set(inst, mtype, sub, ext, src[idx]))

    def op(t: float) -> None:
        for o in ops:
            o(t)
    _joined_plan(op, ops)
    return op


def split_get(inst, names: list[str], ext: np.ndarray, lo: int) -> Callable[[float], None]:
    """A get of mixed types: one batched call per type, each into its own positions of ``ext``."""
    ops = [make_get(inst, mtype, [names[i] for i in idx], ext, lo + idx) for mtype, idx in groups(inst.cs.itf, names)]

    def op(t: float) -> None:
        for o in ops:
            o(t)
    _joined_plan(op, ops)
    return op


def _whole_arrays(itf, names: list[str]) -> tuple[list[str], list[int]]:
    """(``names`` with each element of an FMI 3 array widened to the whole array, in its order;
    where each of ``names`` is in that list). A get of one reference of an array gives all its
    elements: the buffer must hold them."""
    arrays = getattr(itf, "arrays", None) or {}
    full: list[str] = []
    for name in names:
        v = itf.variables[name]
        for m in (arrays[v.parent] if v.parent and v.parent in arrays else [name]):
            if m not in full:
                full.append(m)
    pos = {m: i for i, m in enumerate(full)}
    return full, [pos[name] for name in names]


def make_get_strings(inst, names: list[str]) -> Callable[[float], list[str]]:
    """A batched get of the String variables ``names`` (one ``GetString`` call): t -> their texts.
    An element of an FMI 3 String array is got with the whole array (one reference, all its
    elements), as every get of an array is."""
    call = f"{inst.prefix}GetString"
    full, pick = _whole_arrays(inst.cs.itf, names) if inst.fmi3 else (names, list(range(len(names))))
    fn, n = inst._f[call], len(full)
    vrs = _vrs(inst, full) if inst.fmi3 else (ctypes.c_uint * n)(*[inst.vr[x] for x in full])
    values = (ctypes.c_char_p * n)()
    args = _args(inst, vrs, n, values)

    def op(t: float) -> list[str]:
        inst.check(fn(*args), call, t)
        # The FMU owns the buffers only until its next call: copy them now.
        return [(values[i] or b"").decode("utf-8", "replace") for i in pick]
    return op


def make_set_strings(inst, names: list[str]) -> Callable[[list[str], float], None]:
    """A batched set of the String variables ``names`` (one ``SetString`` call per change)."""
    call = f"{inst.prefix}SetString"
    fn, n = inst._f[call], len(names)
    vrs = (ctypes.c_uint * n)(*[inst.vr[x] for x in names])
    last: list = [None]
    remember(inst, last)

    def op(texts: list[str], t: float) -> None:
        if texts == last[0]:      # unchanged inputs need no call
            return
        last[0] = list(texts)
        values = (ctypes.c_char_p * n)(*[x.encode("utf-8") for x in texts])
        inst.check(fn(*_args(inst, vrs, n, values)), call, t)
    return op


def _joined_plan(op, ops) -> None:
    """``op`` runs ``ops`` in turn: its plan is theirs, if every one has one."""
    if all(hasattr(o, "plan") for o in ops):
        op.plan = [pc for o in ops for pc in o.plan]


def set_strings(inst, pairs: list[tuple[Variable, str]], t: float) -> None:
    """Set String variables (parameters, fixed inputs) in one call, before initialisation."""
    if not pairs:
        return
    call = f"{inst.prefix}SetString"
    n = len(pairs)
    vrs = (ctypes.c_uint * n)(*[v.vr for v, _ in pairs])
    values = (ctypes.c_char_p * n)(*[s.encode("utf-8") for _, s in pairs])
    inst.check(inst._f[call](*_args(inst, vrs, n, values)), f"{call} (start values)", t)
