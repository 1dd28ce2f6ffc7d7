"""Transformations on a connection: SSP 1.0's ``LinearTransformation`` and mapping transformations.

A ``[[connections]]`` entry may change the value it passes, as an SSP connection may:

* ``factor``, ``offset``: the input reads ``factor * source + offset`` (SSP's
  ``LinearTransformation``, how SSP converts units). The destination must be a float type; the
  two ends' units may then differ (the transformation is the conversion the author declares;
  the master itself converts no units).
* ``map = { source = target, ... }``: a table from source values to target values (SSP's
  ``BooleanMappingTransformation``, ``IntegerMappingTransformation`` and
  ``EnumerationMappingTransformation``, by the source's type). Keys are TOML keys, so text:
  ``true``/``false`` for a Boolean source, integers (``1 = 3``) for an integer source, item names
  (``"Option 1" = "Option 2"``) or values for an Enumeration source. Targets are values of the
  destination's type (an enumeration item by name or value). A source value the map does not
  list passes unchanged, so it must still be a value of the destination's type: the usual
  widening rule applies to the unlisted values only.

Both are checked at ``check`` against the two variables; in the loop a transformed input reads
its own slot of the value array, computed from the source's value just before the input is set
(:class:`~orchestration.master.layout.ValueLayout`). A connection without a transformation takes
the path it always took. A delayed edge's ``initial`` is the value the input reads at the first
tick, after any transformation (it is not transformed again).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from orchestration.fmi.vartypes import FLOATS, INT_RANGES, convert, widening_problem

KEYS = ("factor", "offset", "map")
#: What a connection element does: factor/offset, or an SSP MappingTransformation of that type.
TransformKind = Literal["linear", "Boolean", "Integer", "Enumeration"]


@dataclass(frozen=True)
class Transform:
    """What one connection element does to the value it passes."""

    kind: TransformKind                        # "linear", or the SSP mapping: "Boolean", "Integer", "Enumeration"
    factor: float = 1.0
    offset: float = 0.0
    pairs: tuple[tuple[float, float], ...] = ()   # a map, as the loop holds the values (source -> target)
    labels: tuple[tuple[str, str], ...] = ()      # the same map as SSP writes its MapEntry source/target

    def apply(self, x: np.ndarray) -> np.ndarray:
        """The transformed values of ``x`` (the sources' values in the loop's float array)."""
        if self.kind == "linear":
            return x * self.factor + self.offset
        y = x.copy()
        for a, b in self.pairs:
            y[x == a] = b
        return y


def parse_spec(c: dict, where: str, problems: list[str]) -> dict[str, Any] | None:
    """The transformation keys of one [[connections]] entry, checked for shape (not yet against
    the variables): {"factor": f, "offset": o}, {"map": {...}} or None."""
    given = [k for k in KEYS if k in c]
    if not given:
        return None
    if "map" in given and len(given) > 1:
        problems.append(f"{where}: expected either factor/offset (a linear transformation) or map, got both")
        return None
    if "map" in given:
        m = c["map"]
        if not isinstance(m, dict) or not m:
            problems.append(f"{where}: map expected a table of source = target values, got {m!r}")
            return None
        bad = [k for k, v in m.items() if not (isinstance(v, (bool, int, str)) and not isinstance(v, float))]
        if bad:
            problems.append(f"{where}: map: the target of {bad[0]!r} expected a boolean, an integer or an item "
                            f"name, got {m[bad[0]]!r}")
            return None
        return {"map": dict(m)}
    out = {}
    for k in ("factor", "offset"):
        if k not in c:
            continue
        v = c[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            problems.append(f"{where}: {k} expected a finite number, got {v!r}")
            return None
        out[k] = float(v)
    return out


def _type(v) -> str:
    return v.fmi_type or v.type


def element_transform(spec: dict[str, Any], src_itf, sv, dst_itf, dv) -> tuple[Transform | None, str | None]:
    """The :class:`Transform` of one connection element ``sv -> dv`` (Variables of the
    interfaces ``src_itf``, ``dst_itf``), or the problem that refuses it, naming both types."""
    if "map" not in spec:
        if dv.machine_type not in FLOATS:
            return None, (f"factor/offset (a linear transformation) needs a float destination, and {dv.name} is "
                          f"{_type(dv)}; use map for a discrete one")
        why = widening_problem(sv.machine_type, src_itf.items(sv), dv.machine_type, dst_itf.items(dv))
        if why:
            return None, f"type mismatch {sv.name} ({_type(sv)}) -> {dv.name} ({_type(dv)}): {why}"
        return Transform("linear", spec.get("factor", 1.0), spec.get("offset", 0.0)), None
    return _map_transform(spec["map"], src_itf, sv, dst_itf, dv)


def _map_transform(m: dict[str, Any], src_itf, sv, dst_itf, dv) -> tuple[Transform | None, str | None]:
    st = sv.machine_type
    kind: TransformKind
    if st == "Boolean":
        kind = "Boolean"
    elif st in INT_RANGES:
        kind = "Integer"
    elif st == "Enumeration":
        kind = "Enumeration"
    else:
        return None, (f"map needs a Boolean, integer or Enumeration source, and {sv.name} is {_type(sv)} "
                      f"(use factor/offset for a float)")
    s_items, d_items = src_itf.items(sv), dst_itf.items(dv)
    pairs, labels, mapped = [], [], set()
    for key, target in m.items():
        a, problem = _key(key, kind, sv, s_items)
        if problem:
            return None, f"map: {problem}"
        b, problem = convert(dv.name, _type(dv), dv.machine_type, target, d_items, dv.min, dv.max)
        if problem:
            return None, f"map: target of {key!r}: {problem}"
        if dv.machine_type in INT_RANGES and abs(b) > 2 ** 53:
            return None, f"map: target of {key!r}: {dv.name} is {_type(dv)}, got {target!r}; expected a value within +-2^53"
        pairs.append((float(a), float(b)))
        labels.append((_label(a, kind, s_items), _label(b, _kind_of(dv), d_items)))
        mapped.add(a)
    # Values the map does not list pass unchanged: they must fit the destination as they are.
    rest = {k: v for k, v in (s_items or {}).items() if v not in mapped} if kind == "Enumeration" else s_items
    if not (kind == "Enumeration" and not rest):
        why = widening_problem(st, rest, dv.machine_type, d_items)
        if why:
            return None, (f"type mismatch {sv.name} ({_type(sv)}) -> {dv.name} ({_type(dv)}) for the values the map "
                          f"does not list (they pass unchanged): {why}")
    return Transform(kind, pairs=tuple(pairs), labels=tuple(labels)), None


def _kind_of(v) -> str:
    mt = v.machine_type
    return "Boolean" if mt == "Boolean" else "Enumeration" if mt == "Enumeration" else "Integer" if mt in INT_RANGES else "float"


def _key(key: str, kind: str, sv, items: dict[str, int] | None) -> tuple[Any, str | None]:
    """A map key (TOML keys are text) as the source's value."""
    if kind == "Boolean":
        if key not in ("true", "false"):
            return None, f"{sv.name} is Boolean: expected the keys true and false, got {key!r}"
        return key == "true", None
    if kind == "Enumeration" and key in (items or {}):
        return (items or {})[key], None
    try:
        value = int(key)
    except ValueError:
        what = "an item name or value" if kind == "Enumeration" else "an integer"
        return None, f"{sv.name} is {_type(sv)}: expected {what} as key, got {key!r}"
    return convert(sv.name, _type(sv), sv.machine_type, value, items, sv.min, sv.max)


def _label(x: Any, kind: str, items: dict[str, int] | None) -> str:
    """A value as an SSP MapEntry writes it: true/false, an integer, an enumeration item's name."""
    if kind == "Boolean":
        return "true" if x else "false"
    if kind == "Enumeration":
        names = [k for k, v in (items or {}).items() if v == x]
        return names[0] if names else str(int(x))
    if kind == "float":
        return repr(float(x))
    return str(int(x))


def spec_of(tr: Transform) -> dict[str, Any]:
    """The [[connections]] keys that give ``tr`` (export and messages)."""
    if tr.kind == "linear":
        return {"factor": tr.factor, "offset": tr.offset}
    return {"map": dict(tr.labels)}


__all__ = ["KEYS", "Transform", "parse_spec", "element_transform", "spec_of"]
