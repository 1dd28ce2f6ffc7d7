"""FMI 3 arrays: an array variable is exchanged as its elements, flattened in row-major order.

An FMI 3 variable with ``<Dimension>`` children is an array whose sizes are fixed numbers
(``start``) or the values of structural parameters (``valueReference``). Once the structural
parameters are known (their start values, or the scenario's), :func:`sized` turns the interface
read from the model description into one in which every exchanged array is a run of element
variables named ``y[1]``, ``y[2]``, ... or ``A[1,1]``, ``A[1,2]``, ... (1-based, row-major, as
Modelica and FMI 2's scalarised vectors number them, and as this project's own vector ports are
named). Every element keeps the array's value reference; a batch of the loop holds whole arrays,
contiguous and in element order, so one FMI call with ``nValueReferences`` array references and
``nValues`` elements moves them (:func:`batch_vrs`).
"""
from __future__ import annotations

import itertools
import re
from dataclasses import replace
from typing import Any

from orchestration.fmi.vartypes import INT_RANGES

_ELEMENT = re.compile(r"^(.*)\[\s*([0-9]+(?:\s*,\s*[0-9]+)*)\s*\]$")
_SIZE_TYPES = frozenset(INT_RANGES)
#: Causalities whose arrays the loop or the parameters touch (a local array is never exchanged, but is
#: sized too where it can be, so that its elements can be recorded).
EXCHANGED_CAUSALITIES = ("input", "output", "parameter", "calculatedParameter")


class ArrayBatchError(RuntimeError):
    """A batch of the loop holds part of an array (an internal error: the structure sets and gets
    whole arrays)."""


def element_names(name: str, shape: tuple[int, ...]) -> list[str]:
    """``name``'s elements in row-major order, 1-based: ("A", (2, 2)) -> A[1,1], A[1,2], A[2,1], A[2,2]."""
    return [f"{name}[{','.join(map(str, idx))}]" for idx in itertools.product(*(range(1, s + 1) for s in shape))]


def show_shape(shape: tuple[int, ...]) -> str:
    """(3,) -> "(3,)", (2, 3) -> "(2, 3)": numpy's notation, which the messages use."""
    return str(tuple(shape))


def value_shape(value: Any) -> tuple[int, ...] | None:
    """The shape of a scenario value: () for a scalar, (3,) for a list, (2, 3) for a list of two
    lists of three; None when nested lists differ in length (ragged)."""
    if not isinstance(value, list):
        return ()
    inner = [value_shape(v) for v in value]
    if not inner:
        return (0,)
    if any(s is None or s != inner[0] for s in inner):
        return None
    return (len(value),) + inner[0]


def flatten(value: Any) -> list:
    """Nested lists -> their values in row-major order."""
    if not isinstance(value, list):
        return [value]
    return [x for v in value for x in flatten(v)]


def _size(itf, v, dim: str, given: dict[str, Any]) -> tuple[int | None, str | None]:
    """One dimension of ``v``: a fixed size, or the value of the structural parameter it names."""
    if dim.isdigit():
        return int(dim), None
    p = itf.variables.get(dim)
    if p is None:
        return None, f"array {v.name!r}: its <Dimension> refers to {dim}, which is not a variable of the FMU"
    if p.causality != "structuralParameter" and p.variability != "constant":
        return None, (f"array {v.name!r}: its size is given by {p.name!r}, a {p.causality}; expected a structural "
                      f"parameter or a constant")
    if p.machine_type not in _SIZE_TYPES:
        return None, f"array {v.name!r}: its size is given by {p.name!r} of type {p.fmi_type or p.type}; expected an integer type"
    size = given.get(p.name, p.start)
    if isinstance(size, bool) or not isinstance(size, int) or size < 0:
        return None, f"array {v.name!r}: its size {p.name} = {size!r}; expected an integer >= 0"
    return size, None


def _element_starts(start: Any, n: int) -> list[Any]:
    """Each element's start: the array's start values in row-major order, one value for every
    element, or None for each when the model description's count does not fit the size (a
    structural parameter changed it: the FMU's own start is then not known here)."""
    values = start if isinstance(start, list) else ([] if start is None else [start])
    if len(values) == n:
        return list(values)
    if len(values) == 1:
        return values * n
    return [None] * n


def sized(itf, given: dict[str, Any] | None = None):
    """(``itf`` with every exchanged array replaced by its elements, sized by the structural
    parameters' values ``given`` (name -> value; the others at their start), problems).

    The element variables carry ``parent`` (the array's name), ``elem`` (their row-major index)
    and ``shape``; ``Interface.arrays`` maps each array to its element names, and the output
    dependencies name elements. An interface without arrays is returned as it is."""
    if not any(v.dims and not v.parent for v in itf.variables.values()):
        return itf, []
    given = given or {}
    problems: list[str] = []
    out = replace(itf, variables={}, output_deps={}, arrays={})
    for v in itf.variables.values():
        local = v.causality == "local" and v.machine_type != "Clock"   # recordable by element (issue 25)
        if not v.dims or v.parent or not (v.causality in EXCHANGED_CAUSALITIES or local):
            out.variables[v.name] = v
            continue
        sizes = [_size(itf, v, d, given) for d in v.dims]
        bad = [p for _, p in sizes if p]
        if bad:
            problems += [] if local else bad   # a local the master cannot size is only not recordable
            out.variables[v.name] = v
            continue
        shape = tuple(s for s, _ in sizes)
        names = element_names(v.name, shape)
        for k, (name, start) in enumerate(zip(names, _element_starts(v.start, len(names)))):
            out.variables[name] = replace(v, name=name, start=start, array=False, shape=shape, parent=v.name, elem=k)
        out.arrays[v.name] = names
    for name, deps in itf.output_deps.items():
        expanded = None if deps is None else tuple(e for d in deps for e in out.arrays.get(d, [d]))
        for element in out.arrays.get(name, [name]):
            out.output_deps[element] = expanded
    return out, problems


def shape_text(itf, name: str) -> str:
    """An array's shape for a message, with the structural parameters that give it:
    "(3, 3)" or "(3, 3) (n, n)"."""
    first = itf.variables[itf.arrays[name][0]] if itf.arrays.get(name) else None
    shape = show_shape(first.shape) if first is not None else "(0,)"
    dims = first.dims if first is not None else ()
    symbolic = [d for d in dims if not d.isdigit()]
    return f"{shape} ({', '.join(dims)})" if symbolic else shape


def index_problem(itf, ref: str) -> str | None:
    """Why ``ref`` ("y[4]", "A[1]") names no element of an array of ``itf``, naming the valid
    indices; None when ``ref`` is not an indexed name of an array."""
    m = _ELEMENT.match(ref)
    if m is None or m.group(1) not in itf.arrays:
        return None
    base, names = m.group(1), itf.arrays[m.group(1)]
    idx = tuple(int(i) for i in m.group(2).split(","))
    if not names:
        return f"{base} has no elements (shape {shape_text(itf, base)})"
    shape = itf.variables[names[0]].shape
    if len(idx) != len(shape):
        form = f"{base}[{','.join('ijkl'[:len(shape)])}]" if len(shape) <= 4 else f"{base}[...]"
        return (f"{base} has {len(shape)} dimension{'s' if len(shape) > 1 else ''}, shape {shape_text(itf, base)}: "
                f"expected {form}, got {ref}")
    return (f"{ref} is out of range: {base} has shape {shape_text(itf, base)}, elements {names[0]} .. {names[-1]} "
            f"(indices start at 1)")


def batch_vrs(itf, names: list[str]) -> list[int]:
    """The value references of one batched call over ``names``: one per scalar, one per array
    (whose elements must follow each other, whole and in order: the FMU reads or writes an
    array's ``nValues`` elements at once)."""
    if not itf.arrays:
        return [itf.variables[n].vr for n in names]
    out, i = [], 0
    while i < len(names):
        v = itf.variables[names[i]]
        if v.parent:
            elems = itf.arrays[v.parent]
            if names[i:i + len(elems)] != elems:
                raise ArrayBatchError(f"internal: a batch holds part of array {v.parent!r} ({', '.join(names)}); "
                                      f"expected all of {', '.join(elems)} in order")
            i += len(elems)
        else:
            i += 1
        out.append(v.vr)
    return out


def array_runs(pairs: list) -> list[tuple[Any, list]]:
    """[(variable, value)] -> [(variable, values)]: each scalar alone, the elements of one array
    (consecutive, in order) as one run named by its first element (which has the array's
    value reference), so each run is one set call."""
    out: list[tuple[Any, list]] = []
    for var, value in pairs:
        if var.parent and out and out[-1][0].parent == var.parent:
            out[-1][1].append(value)
        else:
            out.append((var, [value]))
    return out
