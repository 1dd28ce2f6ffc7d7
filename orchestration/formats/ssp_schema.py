"""SSP 1.0 (System Structure and Parameterization) as this project writes and reads it: the format,
the names the writer (``ssp_write``) and the reader (``ssp_read``) share, and schema validation.

An ``.ssp`` is a zip archive holding ``SystemStructure.ssd`` and the FMUs under ``resources/``.
The SSD maps a scenario like this:

===================================  ==============================================================
scenario                             SSD
===================================  ==============================================================
a component                          ``ssd:Component`` (type ``application/x-fmu-sharedlibrary``,
                                     ``source="resources/<file>.fmu"``) with its ``ssd:Connectors``
                                     (connected inputs and every output, each with its SSP
                                     type: ssc:Real with its unit, ssc:Integer, ssc:Boolean,
                                     ssc:String, ssc:Enumeration naming an ``ssd:Enumerations`` entry)
its parameters and fixed inputs      an inline ``ssv:ParameterSet`` binding on the component (SSP
                                     parameter values set the start values of inputs too)
a connection                         ``ssd:Connection`` from component to component
its ``factor``/``offset``, ``map``   ``ssc:LinearTransformation`` (with ``suppressUnitConversion``
                                     when the ends' units differ), ``ssc:Boolean-``, ``Integer-``
                                     or ``EnumerationMappingTransformation``
units                                ``ssd:Units``, each with its SI base exponents
start, stop                          ``ssd:DefaultExperiment``
base step, algorithm, outputs,       annotations of type ``org.marine-fmu.scenario``
``step_multiple``, ``delay`` and     (:data:`ANNOTATION`), which other tools ignore: on the system
``initial``                          (``mf:Simulation``), a component (``mf:Component``) or a
                                     connection (``mf:Connection``); SSP 1.0 cannot say these
===================================  ==============================================================

Both directions validate the SSD against the normative SSP 1.0 XSD (the schema files FMPy ships in
``fmpy/ssp/schema``, identical to pyssp-standard's). docs/exchange.md is the user's description.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
    "mf": "urn:marine-fmu:scenario",
}
ANNOTATION = "org.marine-fmu.scenario"
FMU_MIME = "application/x-fmu-sharedlibrary"
SSD_NAME = "SystemStructure.ssd"

for _p, _u in NS.items():
    ET.register_namespace(_p, _u)


class SspError(ValueError):
    """An SSP archive cannot be written or read (the message names the file and the reason)."""


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


#: SSP 1.0's connector and parameter types (ssc:Real ... ssc:Binary).
SSP_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary")


def ssp_type(v) -> str:
    """The SSP 1.0 type of a variable (a describe.Variable): Real for every float type, Integer
    for every integer type (SSP 1.0 has no Float32 or Int8), else the FMI type's own name."""
    from orchestration.fmi.vartypes import FLOATS, INT_RANGES

    mt = v.machine_type
    if mt in FLOATS:
        return "Real"
    if mt in INT_RANGES:
        return "Integer"
    return mt


def fmu_unit_bases(path: Path | None) -> dict[str, dict[str, str] | None]:
    """Unit name -> its BaseUnit attributes (None for a unit known by name only) from an FMU's
    UnitDefinitions (FMI 2 and 3 alike); {} when the FMU cannot be read."""
    import zipfile

    if path is None:
        return {}
    try:
        with zipfile.ZipFile(path) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError, LookupError, ValueError):
        return {}
    out: dict[str, dict[str, str] | None] = {}
    for u in root.findall("UnitDefinitions/Unit"):
        bu = u.find("BaseUnit")
        out[u.get("name")] = dict(bu.attrib) if bu is not None else None
    return out


def schema_dir() -> Path:
    """The folder with the SSP 1.0 XSDs (FMPy ships them in ``fmpy/ssp/schema``)."""
    import fmpy

    d = Path(fmpy.__file__).resolve().parent / "ssp" / "schema"
    if not (d / "SystemStructureDescription.xsd").is_file():  # pragma: no cover - FMPy always has them
        raise SspError(f"expected the SSP 1.0 schema in {d}, got no SystemStructureDescription.xsd")
    return d


def validate_ssd(xml: bytes, schema: Path | None = None) -> list[str]:
    """Problems found validating SSD text against the SSP 1.0 XSD ([] when valid)."""
    from lxml import etree

    xsd = etree.XMLSchema(file=str(schema or schema_dir() / "SystemStructureDescription.xsd"))
    try:
        doc = etree.fromstring(xml)
    except etree.XMLSyntaxError as exc:
        return [f"broken XML: {exc}"]
    if xsd.validate(doc):
        return []
    return [f"line {e.line}: {e.message}" for e in xsd.error_log]




#: The versions of SSP read: 1.0 checked with its normative XSD, 2.0 by ``ssp2_schema``.
VERSIONS = ("1.0", "2.0")
_XSD = {"ssd": "SystemStructureDescription.xsd", "ssv": "SystemStructureParameterValues.xsd",
        "ssm": "SystemStructureParameterMapping.xsd"}


def validate(xml: bytes, kind: str = "ssd") -> tuple[str, list[str]]:
    """(the SSP version a file says it conforms to, the problems checking it against that
    version's schema); ``kind``: "ssd", "ssv" or "ssm". A version other than 1.0 and 2.0 is
    itself the problem."""
    from orchestration.formats import ssp2_schema

    try:
        root = ET.fromstring(xml)
    except (ET.ParseError, LookupError, ValueError) as exc:
        return "", [f"broken XML: {exc}"]
    version = root.get("version", "").strip()
    if version == "1.0":
        return version, validate_ssd(xml, schema_dir() / _XSD[kind])
    if version == "2.0":
        check = {"ssd": ssp2_schema.check_ssd, "ssv": ssp2_schema.check_ssv, "ssm": ssp2_schema.check_ssm}[kind]
        return version, check(root)
    return version, [f"version {version!r}: expected one of {', '.join(VERSIONS)} (the SSP versions read)"]
