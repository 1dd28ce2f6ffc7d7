"""Variable types: which values a variable of each FMI type takes, and which connections lose nothing.

FMI 2.0 has five scalar types (Real, Integer, Boolean, String, Enumeration); FMI 3.0 names the
machine types (Float32, Float64, Int8 ... UInt64, Boolean, String, Binary, Enumeration, Clock).
Here every variable has a *machine type*, the FMI 3 name of what it holds (FMI 2's Real is a
Float64, its Integer and Enumeration an Int32), so both versions follow one set of rules:

- a value given in a scenario (parameter, fixed input, delayed edge's initial value) must be of
  the variable's type and in its range: the integer type's range and the declared min/max, an
  enumeration's item given by name or by value, true/false for a Boolean, text for a String;
- a connection is accepted when every value of the source's type is a value of the destination's
  type: equal types, an integer type into a wider one, Boolean or Enumeration into an integer or a
  float type that holds all its values (Int32 into Float64, not Int64), Float32 into Float64. This
  is SSP's and most masters' widening; anything else would change values and is refused, naming
  both types.
"""
from __future__ import annotations

import math
from typing import Any

#: The integer machine types and their closed ranges.
INT_RANGES = {
    "Int8": (-2**7, 2**7 - 1), "UInt8": (0, 2**8 - 1),
    "Int16": (-2**15, 2**15 - 1), "UInt16": (0, 2**16 - 1),
    "Int32": (-2**31, 2**31 - 1), "UInt32": (0, 2**32 - 1),
    "Int64": (-2**63, 2**63 - 1), "UInt64": (0, 2**64 - 1),
}
#: Float machine types -> significand bits (integers up to 2**bits are exact) and largest value.
FLOATS = {"Float32": (24, 3.4028234663852886e38), "Float64": (53, 1.7976931348623157e308)}
#: Types whose values the master never moves: refused where a scenario uses them, with this reason.
NOT_EXCHANGED = {
    "Binary": "Binary values (byte strings) are not exchanged by this master",
    "Clock": "FMI 3 Clocks need the FMU's event mode, which this master does not use",
}

_FMI2 = {"Real": "Float64", "Integer": "Int32", "Enumeration": "Enumeration", "Boolean": "Boolean",
         "String": "String"}


def machine_type(fmi_type: str) -> str:
    """The FMI 3 name of what a variable holds: FMI 2 "Real" -> "Float64", "Integer" -> "Int32"."""
    return _FMI2.get(fmi_type, fmi_type)


def is_numeric(mtype: str) -> bool:
    """Recorded as a number (a CSV/NPZ column): floats, integers, Boolean (0/1), Enumeration."""
    return mtype in FLOATS or mtype in INT_RANGES or mtype in ("Boolean", "Enumeration")


def _value_set(mtype: str, items: dict[str, int] | None) -> tuple[str, Any]:
    """("float", bits) | ("int", (lo, hi)) | ("enum", frozenset of values) | ("other", mtype)."""
    if mtype in FLOATS:
        return "float", FLOATS[mtype][0]
    if mtype in INT_RANGES:
        return "int", INT_RANGES[mtype]
    if mtype == "Boolean":
        return "int", (0, 1)
    if mtype == "Enumeration":
        return "enum", frozenset((items or {}).values())
    return "other", mtype


def widening_problem(src_type: str, src_items: dict[str, int] | None, dst_type: str,
                     dst_items: dict[str, int] | None) -> str | None:
    """Why a ``src_type`` output cannot drive a ``dst_type`` input without changing a value, or None.

    Types are machine types; ``*_items`` are an Enumeration's items (name -> value)."""
    if src_type == dst_type and src_type != "Enumeration":
        return None
    (skind, sset), (dkind, dset) = _value_set(src_type, src_items), _value_set(dst_type, dst_items)
    if skind == "enum":
        # An enumeration's values as a range of integers: it fits where the range fits.
        skind, sset = "int", (min(sset), max(sset)) if sset else (0, 0)
    if dkind == "enum":
        if src_type == "Enumeration" and set((src_items or {}).items()) <= set((dst_items or {}).items()):
            return None
        return "not every value of the source is an item of the destination's enumeration"
    if skind == "other" or dkind == "other":
        return "only equal types, or a numeric type into a wider one, can be connected"
    if dkind == "float":
        if skind == "float":
            return None if sset <= dset else "the destination has fewer significant bits"
        lo, hi = sset
        return None if max(abs(lo), abs(hi)) <= 2**dset else f"integers beyond 2^{dset} are not exact in it"
    if skind == "float":
        return "a float does not fit an integer without rounding"
    (slo, shi), (dlo, dhi) = sset, dset
    return None if dlo <= slo and shi <= dhi else "the destination's range is narrower"


def convert(name: str, label: str, mtype: str, value: Any, items: dict[str, int] | None = None,
            vmin: Any = None, vmax: Any = None) -> tuple[Any, str | None]:
    """A scenario's value for variable ``name`` of machine type ``mtype`` -> (value, problem or None).

    ``label`` is the type as the FMU names it, for the message. A number for a float type is
    returned as given (an int stays an int, as the file wrote it); integers stay Python ints (an
    Int64 or UInt64 is never rounded through a float); an enumeration item given by name becomes
    its value."""
    got = f"{name} is {label}, got {value!r}"
    if mtype in NOT_EXCHANGED:
        return None, f"{name} is {label}: {NOT_EXCHANGED[mtype]}"
    if mtype in FLOATS:
        if isinstance(value, bool):
            return None, f"{name} is {label}, got the boolean {value!r}; expected a number"
        if not isinstance(value, (int, float)):
            return None, f"{got}; expected a number"
        try:
            x = float(value)
        except OverflowError:
            x = math.inf
        if not math.isfinite(x):
            return None, f"{name} expected a finite number, got {value!r}"
        if abs(x) > FLOATS[mtype][1]:
            return None, f"{got}; expected a number within the range of a {mtype} (+-{FLOATS[mtype][1]:.7g})"
        return _bounded(name, label, value, vmin, vmax)
    if mtype in INT_RANGES:
        if isinstance(value, bool) or not isinstance(value, int):
            return None, f"{got}; expected an integer"
        lo, hi = INT_RANGES[mtype]
        if not lo <= value <= hi:
            return None, f"{got}; expected an integer in [{lo}, {hi}] ({mtype})"
        return _bounded(name, label, value, vmin, vmax)
    if mtype == "Boolean":
        if not isinstance(value, bool):
            return None, f"{name} is Boolean (true/false), got {value!r}"
        return value, None
    if mtype == "String":
        if not isinstance(value, str):
            return None, f"{got}; expected a text in quotes"
        return value, None
    if mtype == "Enumeration":
        items = items or {}
        listed = ", ".join(f"{k!r} = {v}" for k, v in items.items()) or "(none declared)"
        if isinstance(value, str) and value in items:
            return items[value], None
        if isinstance(value, int) and not isinstance(value, bool) and value in items.values():
            return value, None
        return None, f"{got}; expected one of its items by name or by value: {listed}"
    return None, f"{name} is of type {label}, which this master does not set"


def _bounded(name: str, label: str, x: Any, vmin: Any, vmax: Any) -> tuple[Any, str | None]:
    """The declared min/max (FMI: setting a value outside them is the importer's error)."""
    if (vmin is not None and x < vmin) or (vmax is not None and x > vmax):
        lo = "-inf" if vmin is None else f"{vmin:g}"
        hi = "inf" if vmax is None else f"{vmax:g}"
        return None, f"{name} is {label}, got {x!r}; expected a value in its declared [min, max] = [{lo}, {hi}]"
    return x, None
