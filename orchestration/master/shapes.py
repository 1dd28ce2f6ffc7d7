"""The structure's checks of FMI 3 arrays: value shapes, connection shapes, arrays set whole.

An array is exchanged as its elements (``orchestration/fmi/arrays.py``), but the FMU reads and
writes it whole: every set of an array input sends all its elements, every array parameter is
set whole. So where a scenario gives part of an array (one element connected, one element of a
parameter set), the other elements take their start values, and a start value that is not known
(a structural parameter changed the array's size) is a problem at ``check``.
"""
from __future__ import annotations

from typing import Any

from orchestration.fmi.arrays import flatten, shape_text, show_shape, value_shape

__all__ = ["flatten", "value_problem", "connection_shape_problem", "held_elements", "complete_parameters"]


def value_problem(itf, name: str, value: Any, broadcast: bool = False) -> tuple[list | None, str | None]:
    """(The elements of ``value`` for array ``name`` in row-major order, or why its shape does
    not fit). A list for a 1-D array, nested lists for 2-D; with ``broadcast`` one number is
    taken for every element (a fixed input)."""
    elems = itf.arrays[name]
    shape = itf.variables[elems[0]].shape if elems else (0,)
    got = value_shape(value)
    if broadcast and got == ():
        return [value] * len(elems), None
    if got == shape:
        return flatten(value), None
    if got is None:
        what = "nested lists of different lengths"
    elif got == ():
        what = "a single value"
    else:
        what = show_shape(got)
    hint = " (nested lists, one per row)" if len(shape) > 1 else ""
    return None, f"{name} expected shape {shape_text(itf, name)}{hint}, got {what}"


def shape_of(itf, vname: str, n: int) -> tuple[int, ...]:
    """The shape of one connection end: an array's, (n,) for a vector port, () for a scalar."""
    if vname in itf.arrays:
        elems = itf.arrays[vname]
        return itf.variables[elems[0]].shape if elems else (0,)
    return () if n == 1 and vname in itf.variables else (n,)


def connection_shape_problem(sitf, sname: str, svars: list, ditf, dname: str, dvars: list) -> str | None:
    """Two ends of equal size but different shapes (a (2, 2) array into a 4-vector) are refused:
    row-major order would silently decide what meets what."""
    ss, ds = shape_of(sitf, sname, len(svars)), shape_of(ditf, dname, len(dvars))
    if len(svars) != len(dvars) or ss == ds or (len(ss) <= 1 and len(ds) <= 1):
        return None
    return f"shapes differ ({sname} {show_shape(ss)} -> {dname} {show_shape(ds)})"


def held_elements(itf, given: set[str]) -> tuple[list, list[str]]:
    """The elements of the arrays that ``given`` (element names) touches but does not cover, with
    the values they keep (their start values): ([(variable, start)], problems for the elements
    whose start is not known)."""
    out, problems = [], []
    touched = []
    for name in given:
        p = itf.variables[name].parent if name in itf.variables else ""
        if p and p not in touched:
            touched.append(p)
    for p in touched:
        rest = [itf.variables[e] for e in itf.arrays[p] if e not in given]
        unknown = [v.name for v in rest if v.start is None]
        if unknown:
            problems.append(f"{p} is set whole, and {', '.join(unknown)} {'have' if len(unknown) > 1 else 'has'} no "
                            f"start value for shape {shape_text(itf, p)} (the model description's start values "
                            f"do not fit it); give the whole array")
            continue
        out += [(v, v.start) for v in rest]
    return out, problems


def complete_parameters(cs, where: str, problems: list[str]) -> None:
    """An array parameter given in part (``A[1,2] = 5``) is set whole: the other elements at their
    start values. Elements are ordered as the array, so the instance sets each array in one call."""
    if not cs.itf.arrays:
        return
    given = {v.name for v, _ in cs.params}
    held, bad = held_elements(cs.itf, given)
    problems += [f"{where}: {b}" for b in bad]
    order = {}
    for k, n in enumerate(cs.itf.variables):
        order[n] = k
    cs.params = sorted(cs.params + held, key=lambda p: order.get(p[0].name, -1))
