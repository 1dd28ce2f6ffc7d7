"""SSP 2.0's structure, checked in Python: the SSD, SSV and SSM files of version 2.0.

SSP 2.0 keeps the namespaces of SSP 1.0 (``http://ssp-standard.org/SSP1/...``) and the file
layout; a file says which version it conforms to in its root's ``version`` attribute ("1.0" or
"2.0"; a 1.0 file must conform fully to 1.0, which :mod:`ssp_schema` checks with the normative
1.0 XSD). What 2.0 adds, and what these checks accept besides 1.0's structure:

* connector and parameter types by machine type: ``Float64``, ``Float32``, ``Int8`` ...
  ``UInt64`` beside ``Real`` and ``Integer``, and ``Clock`` (connectors only);
* connector kinds ``structuralParameter``, ``constant``, ``local``, ``unspecified`` beside
  input, output, parameter, calculatedParameter and inout;
* the component implementation ``ScheduledExecution``; ``sourceBase`` on parameter bindings and
  mappings; ``MetaData`` and ``Signature`` elements; array values (``Value`` children) in an SSV.

The checks follow the standard's element tree (the required elements and attributes, the
allowed children of every element this master reads, the values of enumerated attributes and
the numbers of numeric ones) and report each problem with the element's path, as an XSD
validation would; elements in other namespaces (annotations' content, a tool's own) are left
alone. They are this project's reading of the standard (docs/exchange.md), not its XSD.
"""
from __future__ import annotations

import re
import xml.etree.ElementTree as ET

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
SSM = "http://ssp-standard.org/SSP1/SystemStructureParameterMapping"

FLOAT_TYPES = ("Real", "Float64", "Float32")
INT_TYPES = ("Integer", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64")
#: SSP 2.0's type choice (ssc:GTypeChoice) of a connector; a parameter value has the same but Clock.
TYPES = FLOAT_TYPES + INT_TYPES + ("Boolean", "String", "Enumeration", "Binary", "Clock")
KINDS = ("input", "output", "parameter", "calculatedParameter", "structuralParameter", "constant", "local",
         "inout", "unspecified")
IMPLEMENTATIONS = ("any", "ModelExchange", "CoSimulation", "ScheduledExecution")
TRANSFORMATIONS = ("LinearTransformation", "BooleanMappingTransformation", "IntegerMappingTransformation",
                   "EnumerationMappingTransformation")
_VERSION = re.compile(r"^2\.0$")
_BOOL = ("true", "false", "1", "0")
_META = ("MetaData", "Signature")


def _tag(el: ET.Element) -> tuple[str, str]:
    ns, _, local = el.tag[1:].partition("}") if el.tag.startswith("{") else ("", "", el.tag)
    return ns, local


class _Checker:
    def __init__(self) -> None:
        self.problems: list[str] = []

    def bad(self, path: str, text: str) -> None:
        self.problems.append(f"{path}: {text}")

    def required(self, el: ET.Element, path: str, *names: str) -> None:
        for n in names:
            if not el.get(n, "").strip():
                self.bad(path, f"the attribute {n!r} is required")

    def number(self, el: ET.Element, path: str, name: str, kind: type = float) -> None:
        text = el.get(name)
        if text is None:
            return
        try:
            kind(text.strip())
        except ValueError:
            self.bad(path, f"{name}={text!r} is not {'an integer' if kind is int else 'a number'}")

    def choice(self, el: ET.Element, path: str, name: str, allowed: tuple[str, ...]) -> None:
        text = el.get(name)
        if text is not None and text.strip() not in allowed:
            self.bad(path, f"{name}={text!r}: expected one of {', '.join(allowed)}")

    def children(self, el: ET.Element, path: str, ns: str, allowed: tuple[str, ...]) -> list[ET.Element]:
        """The children of ``el`` in namespace ``ns``, each checked against ``allowed``."""
        out = []
        for child in el:
            cns, local = _tag(child)
            if cns in (SSD, SSC, SSV, SSM) and (cns != ns or local not in allowed) and local not in _META:
                self.bad(path, f"unexpected element {local!r} (allowed here: {', '.join(allowed) or 'none'})")
            elif cns == ns:
                out.append(child)
        return out

    def version(self, root: ET.Element, path: str) -> None:
        v = root.get("version", "")
        if not _VERSION.match(v.strip()):
            self.bad(path, f"version={v!r}: expected 2.0")


def check_ssd(root: ET.Element) -> list[str]:
    """Problems of an SSP 2.0 SystemStructureDescription ([] when it conforms)."""
    c = _Checker()
    if _tag(root) != (SSD, "SystemStructureDescription"):
        return [f"the root element is {root.tag!r}: expected ssd:SystemStructureDescription"]
    path = "SystemStructureDescription"
    c.version(root, path)
    c.required(root, path, "name")
    kids = c.children(root, path, SSD, ("System", "Enumerations", "Units", "DefaultExperiment", "Annotations",
                                        "SSDVariant"))
    systems = [k for k in kids if _tag(k)[1] == "System"]
    if len(systems) != 1:
        c.bad(path, f"expected exactly one System element, got {len(systems)}")
    for k in kids:
        local = _tag(k)[1]
        if local == "System":
            _system(c, k, f"{path}/System")
        elif local == "DefaultExperiment":
            for a in ("startTime", "stopTime"):
                c.number(k, f"{path}/DefaultExperiment", a)
        elif local == "Units":
            _units(c, k, f"{path}/Units")
        elif local == "Enumerations":
            _enumerations(c, k, f"{path}/Enumerations")
    return c.problems


def _system(c: _Checker, el: ET.Element, path: str) -> None:
    c.required(el, path, "name")
    kids = c.children(el, path, SSD, ("Connectors", "ElementGeometry", "ParameterBindings", "Elements",
                                      "Connections", "SignalDictionaries", "SystemGeometry", "GraphicalElements",
                                      "Annotations"))
    for k in kids:
        local = _tag(k)[1]
        if local == "Connectors":
            _connectors(c, k, f"{path}/Connectors")
        elif local == "ParameterBindings":
            _bindings(c, k, f"{path}/ParameterBindings")
        elif local == "Elements":
            for e in c.children(k, f"{path}/Elements", SSD, ("Component", "SignalDictionaryReference", "System")):
                name = e.get("name", "?")
                if _tag(e)[1] == "System":
                    _system(c, e, f"{path}/Elements/System[{name}]")
                elif _tag(e)[1] == "Component":
                    _component(c, e, f"{path}/Elements/Component[{name}]")
        elif local == "Connections":
            for con in c.children(k, f"{path}/Connections", SSD, ("Connection",)):
                _connection(c, con, f"{path}/Connections/Connection")


def _component(c: _Checker, el: ET.Element, path: str) -> None:
    c.required(el, path, "name")
    c.choice(el, path, "implementation", IMPLEMENTATIONS)
    for k in c.children(el, path, SSD, ("Connectors", "ElementGeometry", "ParameterBindings", "Annotations")):
        if _tag(k)[1] == "Connectors":
            _connectors(c, k, f"{path}/Connectors")
        elif _tag(k)[1] == "ParameterBindings":
            _bindings(c, k, f"{path}/ParameterBindings")


def _connectors(c: _Checker, el: ET.Element, path: str) -> None:
    for con in c.children(el, path, SSD, ("Connector",)):
        where = f"{path}/Connector[{con.get('name', '?')}]"
        c.required(con, where, "name", "kind")
        c.choice(con, where, "kind", KINDS)
        types = [t for t in con if _tag(t)[0] == SSC]
        bad = [_tag(t)[1] for t in types if _tag(t)[1] not in TYPES + ("Dimension",)]
        if bad:
            c.bad(where, f"unexpected element {bad[0]!r}: expected a type ({', '.join(TYPES)})")
        if len([t for t in types if _tag(t)[1] in TYPES]) > 1:
            c.bad(where, "expected at most one type element")
        for t in types:
            if _tag(t)[1] == "Enumeration":
                c.required(t, f"{where}/Enumeration", "name")


def _connection(c: _Checker, el: ET.Element, path: str) -> None:
    where = f"{path}[{el.get('startElement', '')}.{el.get('startConnector', '?')} -> " \
            f"{el.get('endElement', '')}.{el.get('endConnector', '?')}]"
    c.required(el, where, "startConnector", "endConnector")
    c.choice(el, where, "suppressUnitConversion", _BOOL)
    trs = [t for t in el if _tag(t)[0] == SSC and _tag(t)[1] in TRANSFORMATIONS]
    if len(trs) > 1:
        c.bad(where, "expected at most one transformation")
    for t in trs:
        transformation(c, t, f"{where}/{_tag(t)[1]}")


def transformation(c: _Checker, el: ET.Element, path: str) -> None:
    """An ssc: transformation (of a connection or a mapping entry)."""
    if _tag(el)[1] == "LinearTransformation":
        c.number(el, path, "factor")
        c.number(el, path, "offset")
        return
    entries = [e for e in el if _tag(e) == (SSC, "MapEntry")]
    if not entries:
        c.bad(path, "expected at least one MapEntry")
    for e in entries:
        c.required(e, f"{path}/MapEntry", "source", "target")
        if _tag(el)[1].startswith("Integer"):
            c.number(e, f"{path}/MapEntry", "source", int)
            c.number(e, f"{path}/MapEntry", "target", int)


def _bindings(c: _Checker, el: ET.Element, path: str) -> None:
    for b in c.children(el, path, SSD, ("ParameterBinding",)):
        where = f"{path}/ParameterBinding"
        c.choice(b, where, "sourceBase", ("SSD", "component"))
        kids = c.children(b, where, SSD, ("ParameterValues", "ParameterMapping", "Annotations"))
        values = [k for k in kids if _tag(k)[1] == "ParameterValues"]
        if values and b.get("source"):
            c.bad(where, "inline ParameterValues and a source attribute: expected one of them")
        for v in values:
            for ps in v:
                if _tag(ps) == (SSV, "ParameterSet"):
                    c.problems += [f"{where}/ParameterValues/{p}" for p in check_ssv(ps, versions=("1.0", "2.0"))]
        for m in (k for k in kids if _tag(k)[1] == "ParameterMapping"):
            c.choice(m, f"{where}/ParameterMapping", "sourceBase", ("SSD", "component"))
            for pm in m:
                if _tag(pm) == (SSM, "ParameterMapping"):
                    c.problems += [f"{where}/ParameterMapping/{p}" for p in check_ssm(pm, versions=("1.0", "2.0"))]


def _units(c: _Checker, el: ET.Element, path: str) -> None:
    for u in c.children(el, path, SSC, ("Unit",)):
        where = f"{path}/Unit[{u.get('name', '?')}]"
        c.required(u, where, "name")
        base = [b for b in u if _tag(b) == (SSC, "BaseUnit")]
        if len(base) != 1:
            c.bad(where, f"expected one BaseUnit, got {len(base)}")
        for b in base:
            for a in ("kg", "m", "s", "A", "K", "mol", "cd", "rad"):
                c.number(b, f"{where}/BaseUnit", a, int)
            for a in ("factor", "offset"):
                c.number(b, f"{where}/BaseUnit", a)


def _enumerations(c: _Checker, el: ET.Element, path: str) -> None:
    for e in c.children(el, path, SSC, ("Enumeration",)):
        where = f"{path}/Enumeration[{e.get('name', '?')}]"
        c.required(e, where, "name")
        items = [i for i in e if _tag(i) == (SSC, "Item")]
        if not items:
            c.bad(where, "expected at least one Item")
        for i in items:
            c.required(i, f"{where}/Item", "name", "value")
            c.number(i, f"{where}/Item", "value", int)


def check_ssv(root: ET.Element, versions: tuple[str, ...] = ("2.0",)) -> list[str]:
    """Problems of an SSP 2.0 ParameterSet (inside an SSD 2.0 also one of version 1.0)."""
    c = _Checker()
    if _tag(root) != (SSV, "ParameterSet"):
        return [f"the root element is {root.tag!r}: expected ssv:ParameterSet"]
    path = f"ParameterSet[{root.get('name', '?')}]"
    if root.get("version", "").strip() not in versions:
        c.bad(path, f"version={root.get('version', '')!r}: expected {' or '.join(versions)}")
    c.required(root, path, "name")
    kids = c.children(root, path, SSV, ("Parameters", "Enumerations", "Units", "Annotations"))
    params = [k for k in kids if _tag(k)[1] == "Parameters"]
    if len(params) != 1:
        c.bad(path, f"expected one Parameters element, got {len(params)}")
    for ps in params:
        for p in c.children(ps, f"{path}/Parameters", SSV, ("Parameter",)):
            where = f"{path}/Parameters/Parameter[{p.get('name', '?')}]"
            c.required(p, where, "name")
            values = [v for v in p if _tag(v)[0] == SSV and _tag(v)[1] in TYPES[:-1]]
            if len(values) != 1:
                c.bad(where, f"expected exactly one value element ({', '.join(TYPES[:-1])}), got {len(values)}")
            for v in values:
                kind = int if _tag(v)[1] in INT_TYPES else float if _tag(v)[1] in FLOAT_TYPES else None
                if kind is not None:
                    c.number(v, f"{where}/{_tag(v)[1]}", "value", kind)
                if _tag(v)[1] == "Boolean":
                    c.choice(v, f"{where}/Boolean", "value", _BOOL)
    return c.problems


def check_ssm(root: ET.Element, versions: tuple[str, ...] = ("2.0",)) -> list[str]:
    """Problems of an SSP 2.0 ParameterMapping (inside an SSD 2.0 also one of version 1.0)."""
    c = _Checker()
    if _tag(root) != (SSM, "ParameterMapping"):
        return [f"the root element is {root.tag!r}: expected ssm:ParameterMapping"]
    path = "ParameterMapping"
    if root.get("version", "").strip() not in versions:
        c.bad(path, f"version={root.get('version', '')!r}: expected {' or '.join(versions)}")
    targets: list[str] = []
    for e in c.children(root, path, SSM, ("MappingEntry", "Annotations")):
        if _tag(e)[1] != "MappingEntry":
            continue
        where = f"{path}/MappingEntry[{e.get('source', '?')} -> {e.get('target', '?')}]"
        c.required(e, where, "source", "target")
        c.choice(e, where, "suppressUnitConversion", _BOOL)
        trs = [t for t in e if _tag(t)[0] == SSC and _tag(t)[1] in TRANSFORMATIONS]
        if len(trs) > 1:
            c.bad(where, "expected at most one transformation")
        for t in trs:
            transformation(c, t, f"{where}/{_tag(t)[1]}")
        targets.append(e.get("target", ""))
    twice = sorted({t for t in targets if targets.count(t) > 1 and t})
    if twice:
        c.bad(path, f"several parameters are mapped to {', '.join(map(repr, twice))} (the standard forbids it)")
    return c.problems
