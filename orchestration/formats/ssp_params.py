"""Parameter values of an imported SSP (1.0 and 2.0): the ``ssd:ParameterBinding`` of a component or
of the system, its parameter set (inline ``ssv:ParameterSet`` or an ``.ssv`` file named by
``source``) and its parameter mapping (inline ``ssm:ParameterMapping`` or an ``.ssm`` file), each
file checked against the schema of the version it declares (:func:`ssp_schema.validate`; an
``.ssv`` of version 1.0 value by value as it is read, which names the parameter).

A mapping works as the standard says (SSP 1.0 and 2.0, "System Structure Parameter Mapping"):
only the parameters of the set that a ``MappingEntry`` names (``source``, the binding's
``prefix`` prepended) are applied, each under the name it is mapped to (``target``), its value
transformed by the entry's transformation if it has one (``LinearTransformation``: factor * x +
offset; ``Boolean``/``Integer``/``EnumerationMappingTransformation``: the listed value's target,
an unlisted value unchanged). Without a mapping every parameter is applied under its own name
(with ``prefix`` removed, as OMSimulator writes component bindings).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path, PurePosixPath
from typing import Any

from orchestration.formats.ssp2_schema import FLOAT_TYPES, INT_TYPES
from orchestration.formats.ssp_schema import NS, validate

_BOOLEAN = {"true": True, "1": True, "false": False, "0": False}   # xs:boolean
_VALUE_TYPES = FLOAT_TYPES + INT_TYPES + ("Boolean", "String", "Enumeration", "Binary")


def inside(base: Path, rel: str) -> Path | None:
    """``rel`` (a relative URI of the archive) under ``base``, or None when it leaves it."""
    p = PurePosixPath(rel)
    if p.is_absolute() or ".." in p.parts or ":" in rel.split("/")[0]:
        return None
    return base / Path(*p.parts)


def number(text: str | None, kind: type, where: str, problems: list[str]) -> Any:
    """``kind(text)`` (float or int) of an attribute, or None with "expected a number" in ``problems``."""
    try:
        return kind((text or "").strip())
    except ValueError:
        what = "an integer" if kind is int else "a number"
        problems.append(f"{where}: expected {what}, got {text!r}")
        return None


def _value(el: ET.Element, where: str, problems: list[str]) -> tuple[str, Any] | None:
    """(type, value) of an ssv:Parameter, or None: no value, or one not of its type (reported)."""
    for tname in _VALUE_TYPES:
        v = el.find(f"ssv:{tname}", NS)
        if v is None:
            continue
        if v.get("value") is None and v.find("ssv:Value", NS) is not None:
            problems.append(f"{where}: array values (ssv:Value elements) are not supported; give one value")
            return None
        text = v.get("value", "")
        if tname in FLOAT_TYPES or tname in INT_TYPES:
            value = number(text, float if tname in FLOAT_TYPES else int, f"{where}: ssv:{tname} value", problems)
            return None if value is None else (tname, value)
        if tname == "Boolean":
            if text.strip() not in _BOOLEAN:
                problems.append(f"{where}: ssv:Boolean value: expected true, false, 1 or 0, got {text!r}")
                return None
            return tname, _BOOLEAN[text.strip()]
        return tname, text
    problems.append(f"{where}: no value (expected an ssv:Real, Integer, Boolean, String or Enumeration element)")
    return None


def _read(base: Path, src: str, kind: str, where: str, problems: list[str]) -> ET.Element | None:
    """The root of the .ssv or .ssm file ``src`` inside the archive, checked against its version's schema."""
    p = inside(base, src)
    if p is None or not p.is_file():
        problems.append(f"{where}: parameter {'binding' if kind == 'ssv' else 'mapping'} source {src!r}: expected "
                        f"a .{kind} file inside the archive, got none")
        return None
    xml = p.read_bytes()
    version, invalid = validate(xml, kind)
    if kind == "ssv" and version == "1.0":
        invalid = []   # each value is checked as it is read, with a message naming it (_value)
    if invalid:
        problems.append(f"{where}: {src} does not validate against the SSP {version or '?'} schema: "
                        + "; ".join(invalid[:5]))
        return None
    return ET.fromstring(xml)


def parameter_sets(element: ET.Element, base: Path, where: str, problems: list[str]) -> list[tuple[str, str, Any]]:
    """(name, type, value) of every parameter bound to ``element``, as its mapping applies them."""
    out = []
    for b in element.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        prefix = b.get("prefix", "")
        sets = []
        src = b.get("source")
        if src is not None:
            root = _read(base, src, "ssv", where, problems)
            if root is None:
                continue
            sets.append(root)
        sets += b.findall("ssd:ParameterValues/ssv:ParameterSet", NS)
        mapping = _mapping(b, base, where, problems)
        for ps in sets:
            for par in ps.findall("ssv:Parameters/ssv:Parameter", NS):
                raw = par.get("name", "")
                name = raw[len(prefix):] if prefix and raw.startswith(prefix) else raw
                val = _value(par, f"{where}: parameter {name!r}", problems)
                if val is None:
                    continue
                if mapping is None:
                    out.append((name, val[0], val[1]))
                    continue
                for target, tr in mapping.get(prefix + raw, mapping.get(raw, [])):
                    value = _transformed(tr, val, f"{where}: parameter mapping {raw!r} -> {target!r}", problems)
                    if value is not None:
                        out.append((target, val[0], value))
    return out


def _mapping(b: ET.Element, base: Path, where: str,
             problems: list[str]) -> dict[str, list[tuple[str, ET.Element | None]]] | None:
    """source name -> [(target name, its transformation element or None)] of a binding's
    ssd:ParameterMapping, None when it has none ({} when it is refused: nothing is applied)."""
    pm = b.find("ssd:ParameterMapping", NS)
    if pm is None:
        return None
    inline = pm.find("ssm:ParameterMapping", NS)
    if pm.get("source") is not None:
        root = _read(base, pm.get("source", ""), "ssm", where, problems)
    elif inline is not None:
        root = inline
    else:
        problems.append(f"{where}: ssd:ParameterMapping: expected an inline ssm:ParameterMapping or a source "
                        f"naming an .ssm file, got neither")
        return {}
    if root is None:
        return {}
    out: dict[str, list[tuple[str, ET.Element | None]]] = {}
    for e in root.findall("ssm:MappingEntry", NS):
        tr = next((t for t in e if t.tag.startswith(f"{{{NS['ssc']}}}") and t.tag.endswith("Transformation")), None)
        out.setdefault(e.get("source", ""), []).append((e.get("target", ""), tr))
    return out


def _transformed(tr: ET.Element | None, val: tuple[str, Any], where: str, problems: list[str]) -> Any:
    """A parameter's value through a mapping entry's transformation (None: refused, reported)."""
    tname, value = val
    if tr is None:
        return value
    kind = tr.tag.rpartition("}")[2]
    if kind == "LinearTransformation":
        if tname not in FLOAT_TYPES:
            problems.append(f"{where}: a LinearTransformation needs a Real value, got ssv:{tname}")
            return None
        factor = number(tr.get("factor", "1"), float, f"{where}: factor", problems)
        offset = number(tr.get("offset", "0"), float, f"{where}: offset", problems)
        return None if factor is None or offset is None else value * factor + offset
    key = ("true" if value else "false") if tname == "Boolean" else str(value)
    for m in tr.findall("ssc:MapEntry", NS):
        src = m.get("source", "").strip()
        if (src in ("true", "1") if tname == "Boolean" and key == "true" else
                src in ("false", "0") if tname == "Boolean" else src == key):
            target = m.get("target", "").strip()
            if tname == "Boolean":
                return target in ("true", "1")
            return number(target, int, f"{where}: MapEntry target", problems) if tname in INT_TYPES else target
    return value
