"""SSP 1.0 (System Structure and Parameterization) export and import.

Export (``python -m orchestration export-ssp SCENARIO OUT.ssp``): a ``.ssp`` zip archive with
``SystemStructure.ssd`` and every FMU under ``resources/``. The SSD holds the components (one
``ssd:Component`` per scenario component, ``source="resources/<file>.fmu"``), their connectors
(connected inputs and every Real output, scalar by scalar, with units), the connections, the
parameter values of the scenario as inline ``ssv:ParameterSet`` bindings (also the fixed values of
unconnected inputs: SSP parameter values set start values of inputs too), the units used
(``ssd:Units`` with SI base exponents) and ``DefaultExperiment`` start/stop. It is validated
against the normative SSP 1.0 XSD before it is written (the schema files FMPy ships in
``fmpy/ssp/schema``, identical to the ones of pyssp-standard).

What SSP 1.0 cannot say is kept in annotations of type ``org.marine-fmu.scenario`` that other
tools ignore: the base step, the algorithm and the recorded outputs (system), a component's
``step_multiple``, a connection's ``delay``/``initial``.

Import (``run``/``check`` accept an ``.ssp`` directly): the archive is extracted with the same
zip-slip checks as an FMU, the SSD validated against the schema, and translated into the same
scenario data a TOML file gives, so every ``check`` rule applies unchanged. Read: components
(``application/x-fmu-sharedlibrary`` inside the archive), connections, parameter bindings on
components and on the system (inline or ``source=`` ``.ssv`` files, with ``prefix``), connector
units (which must equal the FMU's: the master converts no units), ``DefaultExperiment`` and our
annotations. When the step size is not in our annotation (an SSP written by another tool), it is
taken from another tool's annotation with a ``stepSize`` attribute (OMSimulator's
``FixedStepMaster``), else the smallest ``DefaultExperiment stepSize`` of the FMUs. Refused with a message each: nested systems,
connections to the system's own connectors, non-identity transformations on connections,
parameter mappings (``.ssm``), and components that are not FMUs. An input that is neither
connected nor given a value keeps its FMU start value (SSP's meaning of an unconnected input).
"""
from __future__ import annotations

import atexit
import datetime
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path, PurePosixPath
from typing import Any

from .archive import ArchiveError, safe_extract
from .describe import DescribeError, read_fmu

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


# ============================================================================================
# schema
# ============================================================================================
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


# ============================================================================================
# export
# ============================================================================================
def _fmu_units(path: Path) -> dict[str, dict[str, str]]:
    """Unit name -> BaseUnit attributes from an FMU's UnitDefinitions (FMI 2 and 3 alike)."""
    try:
        with zipfile.ZipFile(path) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError):
        return {}
    out = {}
    for u in root.findall("UnitDefinitions/Unit"):
        bu = u.find("BaseUnit")
        out[u.get("name")] = dict(bu.attrib) if bu is not None else None
    return out


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _param(parent: ET.Element, name: str, vtype: str, value: Any, unit: str = "") -> None:
    p = ET.SubElement(parent, _q("ssv", "Parameter"), name=name)
    attrs = {"value": _fmt(float(value) if vtype == "Real" else value)}
    if vtype == "Real" and unit:
        attrs["unit"] = unit
    ET.SubElement(p, _q("ssv", vtype), attrs)


def _annotation(parent: ET.Element, tag: str, **attrs: str) -> None:
    anns = ET.SubElement(parent, _q("ssd", "Annotations"))
    ann = ET.SubElement(anns, _q("ssc", "Annotation"), type=ANNOTATION)
    ET.SubElement(ann, _q("mf", tag), {k: v for k, v in attrs.items() if v is not None})


def build_ssd(st, fmu_names: dict[str, str], name: str) -> bytes:
    """The SystemStructure.ssd text of a resolved :class:`SystemStructure`.

    ``fmu_names`` maps each component to its file name under ``resources/``.
    """
    from components.fmu.units import _BASE

    scen = st.scenario
    comps = st.components
    root = ET.Element(_q("ssd", "SystemStructureDescription"), {
        "version": "1.0", "name": name,
        "generationTool": "marine-fmu (python -m orchestration export-ssp)",
        "generationDateAndTime": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    })
    system = ET.SubElement(root, _q("ssd", "System"), name=name)
    if scen.title:
        system.set("description", scen.title)
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    units_used: dict[str, dict] = {}
    for cs in comps:
        c = ET.SubElement(elements, _q("ssd", "Component"), {"name": cs.name, "type": FMU_MIME,
                                                               "source": f"resources/{fmu_names[cs.name]}",
                                                               "implementation": "CoSimulation"})
        fmu_units = _fmu_units(cs.fmu_path)
        connectors = ET.SubElement(c, _q("ssd", "Connectors"))
        connected = [v for v in cs.itf.of("input") if cs.inputs.get(v.name) is not None and cs.inputs[v.name].kind != "fixed"]
        for v in connected + [v for v in cs.itf.of("output") if v.type == "Real"]:
            con = ET.SubElement(connectors, _q("ssd", "Connector"), name=v.name, kind=v.causality)
            real = ET.SubElement(con, _q("ssc", "Real"))
            # A unit goes into the SSD only with its SI base exponents (ssc:Unit requires a
            # BaseUnit; writing an empty one would declare it dimensionless).
            base = (fmu_units.get(v.unit) or _BASE.get(v.unit)) if v.unit else None
            if base is not None:
                real.set("unit", v.unit)
                units_used.setdefault(v.unit, base)
        fixed = [(v, cs.inputs[v.name].value) for v in cs.itf.of("input") if cs.inputs[v.name].kind == "fixed"]
        if cs.params or fixed:
            pbs = ET.SubElement(c, _q("ssd", "ParameterBindings"))
            pb = ET.SubElement(pbs, _q("ssd", "ParameterBinding"))
            pv = ET.SubElement(pb, _q("ssd", "ParameterValues"))
            ps = ET.SubElement(pv, _q("ssv", "ParameterSet"), version="1.0", name=f"{cs.name}")
            params = ET.SubElement(ps, _q("ssv", "Parameters"))
            for var, value in cs.params:
                _param(params, var.name, var.type, value)
            for var, value in fixed:
                _param(params, var.name, "Real", value)
        if cs.step_multiple != 1:
            _annotation(c, "Component", stepMultiple=str(cs.step_multiple))
    conns = [(di, iname, src) for di, cs in enumerate(comps) for iname, src in cs.inputs.items() if src.kind != "fixed"]
    if conns:
        connections = ET.SubElement(system, _q("ssd", "Connections"))
        for di, iname, src in conns:
            con = ET.SubElement(connections, _q("ssd", "Connection"), {
                "startElement": comps[src.comp].name, "startConnector": src.var,
                "endElement": comps[di].name, "endConnector": iname})
            if src.kind == "delayed":
                _annotation(con, "Connection", delay="1", initial=repr(float(src.value)))
    sim = {"step": repr(scen.step), "algorithm": scen.algorithm, "outputInterval": str(scen.output_interval)}
    if scen.output_variables is not None:
        sim["outputVariables"] = " ".join(scen.output_variables)
    _annotation(system, "Simulation", **sim)
    if units_used:
        units = ET.SubElement(root, _q("ssd", "Units"))
        for uname, base in sorted(units_used.items()):
            u = ET.SubElement(units, _q("ssc", "Unit"), name=uname)
            attrs = {k: (repr(float(v)) if k in ("factor", "offset") else str(v)) for k, v in base.items()}
            ET.SubElement(u, _q("ssc", "BaseUnit"), attrs)
    ET.SubElement(root, _q("ssd", "DefaultExperiment"), startTime=repr(scen.start), stopTime=repr(scen.stop))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def export_ssp(scenario: str | Path, out: str | Path, *, swaps: dict[str, str] | None = None,
               overrides: dict[str, Any] | None = None, fmu_dir: Path | None = None) -> Path:
    """Write scenario ``scenario`` (TOML or SSP) as the SSP archive ``out``; returns ``out``.

    Raises ``ScenarioError`` when the scenario does not check, :class:`SspError` when the
    archive cannot be written.
    """
    from .api import check_scenario
    from .scenario import FMU_DIR

    scenario, out = Path(scenario), Path(out)
    if out.suffix.lower() != ".ssp":
        raise SspError(f"{out}: expected an output file name ending in .ssp, got {out.name!r}")
    st = check_scenario(scenario, overrides=overrides, swaps=swaps, fmu_dir=fmu_dir or FMU_DIR)
    names: dict[str, str] = {}
    by_path: dict[Path, str] = {}
    for cs in st.components:
        p = cs.fmu_path.resolve()
        if p not in by_path:
            stem, k = p.stem, 1
            fname = f"{stem}.fmu"
            while fname in by_path.values():
                k += 1
                fname = f"{stem}_{k}.fmu"
            by_path[p] = fname
        names[cs.name] = by_path[p]
    name = scenario.stem
    ssd = build_ssd(st, names, name)
    problems = validate_ssd(ssd)
    if problems:  # a bug here, not the user's: say so plainly
        raise SspError(f"{out.name}: the generated SystemStructure.ssd does not validate against SSP 1.0: "
                       + "; ".join(problems[:5]))
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".part")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr(SSD_NAME, ssd)
        for path, fname in by_path.items():
            z.write(path, f"resources/{fname}")
    tmp.replace(out)
    return out


# ============================================================================================
# import
# ============================================================================================
_EXTRACTED: dict[tuple, Path] = {}
_ROOT: list[Path] = []


def _extract(path: Path) -> Path:
    """Extract an SSP once per process (keyed by path, size, mtime) with the zip-slip checks."""
    st = path.stat()
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    if key not in _EXTRACTED:
        if not _ROOT:
            root = Path(tempfile.mkdtemp(prefix="marine-ssp-"))
            _ROOT.append(root)
            atexit.register(shutil.rmtree, root, True)
        _EXTRACTED[key] = safe_extract(path, _ROOT[0] / f"{len(_EXTRACTED)}_{path.stem}")
    return _EXTRACTED[key]


def _inside(base: Path, rel: str) -> Path | None:
    p = PurePosixPath(rel)
    if p.is_absolute() or ".." in p.parts or ":" in rel.split("/")[0]:
        return None
    return base / Path(*p.parts)


def _value(el: ET.Element) -> tuple[str, Any] | None:
    for tname in ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary"):
        v = el.find(f"ssv:{tname}", NS)
        if v is not None:
            text = v.get("value", "")
            if tname == "Real":
                return tname, float(text)
            if tname == "Integer":
                return tname, int(text)
            if tname == "Boolean":
                return tname, text.strip() in ("true", "1")
            return tname, text
    return None


def _parameter_sets(element: ET.Element, base: Path, where: str, problems: list[str]) -> list[tuple[str, str, Any]]:
    """(name with the binding's prefix removed, type, value) of every parameter bound to ``element``."""
    out = []
    for b in element.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        prefix = b.get("prefix", "")
        sets = []
        src = b.get("source")
        if b.find("ssd:ParameterMapping", NS) is not None:
            problems.append(f"{where}: parameter mappings (ssd:ParameterMapping / .ssm) are not supported; "
                            f"give the values under their FMU variable names")
        if src is not None:
            p = _inside(base, src)
            if p is None or not p.is_file():
                problems.append(f"{where}: parameter binding source {src!r}: expected a .ssv file inside the archive, got none")
                continue
            try:
                sets.append(ET.parse(p).getroot())
            except ET.ParseError as exc:
                problems.append(f"{where}: {src}: broken XML ({exc})")
                continue
        sets += b.findall("ssd:ParameterValues/ssv:ParameterSet", NS)
        for ps in sets:
            for p in ps.findall("ssv:Parameters/ssv:Parameter", NS):
                name = p.get("name", "")
                if prefix and name.startswith(prefix):
                    name = name[len(prefix):]
                val = _value(p)
                if val is None:
                    problems.append(f"{where}: parameter {name!r} has no value")
                    continue
                out.append((name, val[0], val[1]))
    return out


def _ann(element: ET.Element, tag: str) -> dict[str, str]:
    for a in element.findall("ssd:Annotations/ssc:Annotation", NS):
        if a.get("type") == ANNOTATION:
            child = a.find(f"mf:{tag}", NS)
            if child is not None:
                return dict(child.attrib)
    return {}


def load_data(path: str | Path, problems: list[str]) -> tuple[dict | None, Path | None]:
    """Scenario data (the dict a TOML file gives) of an SSP archive, and the folder its FMU paths
    are relative to. Appends every problem found to ``problems``."""
    path = Path(path)
    try:
        base = _extract(path)
    except ArchiveError as exc:
        problems.append(str(exc))
        return None, None
    ssd_path = base / SSD_NAME
    if not ssd_path.is_file():
        problems.append(f"{path.name}: not an SSP (no {SSD_NAME} at the top of the archive)")
        return None, None
    xml = ssd_path.read_bytes()
    invalid = validate_ssd(xml)
    if invalid:
        more = f" (and {len(invalid) - 5} more)" if len(invalid) > 5 else ""
        problems.append(f"{path.name}: {SSD_NAME} does not validate against the SSP 1.0 schema: "
                        + "; ".join(invalid[:5]) + more)
        return None, None
    root = ET.fromstring(xml)
    system = root.find("ssd:System", NS)
    sname = system.get("name", path.stem)
    data: dict[str, Any] = {"title": system.get("description", "") or f"SSP {path.name} (system {sname})"}
    if system.find("ssd:Elements/ssd:System", NS) is not None:
        problems.append(f"{path.name}: system {sname!r} contains nested systems: expected one flat system "
                        f"of FMU components (flatten it in the authoring tool)")
    for kind in ("SignalDictionaryReference",):
        if system.find(f"ssd:Elements/ssd:{kind}", NS) is not None:
            problems.append(f"{path.name}: ssd:{kind} elements are not supported")

    # -- simulation settings ----------------------------------------------------------------
    sim: dict[str, Any] = {}
    de = root.find("ssd:DefaultExperiment", NS)
    if de is not None and de.get("startTime") is not None:
        sim["start"] = float(de.get("startTime"))
    if de is not None and de.get("stopTime") is not None:
        sim["stop"] = float(de.get("stopTime"))
    else:
        problems.append(f"{path.name}: no stop time: expected <ssd:DefaultExperiment stopTime=...>")
    ann = _ann(system, "Simulation")
    if "step" in ann:
        sim["step"] = float(ann["step"])
    if "algorithm" in ann:
        sim["algorithm"] = ann["algorithm"]
    data["simulation"] = sim
    out: dict[str, Any] = {}
    if ann.get("outputVariables"):
        out["variables"] = ann["outputVariables"].split()
    if "outputInterval" in ann:
        out["interval"] = int(ann["outputInterval"])
    if out:
        data["output"] = out

    # -- components ---------------------------------------------------------------------------
    comps: dict[str, dict[str, Any]] = {}
    itfs = {}
    fmu_steps = []
    for c in system.findall("ssd:Elements/ssd:Component", NS):
        name = c.get("name")
        where = f"{path.name}: component {name!r}"
        ctype = c.get("type", FMU_MIME)
        if ctype != FMU_MIME:
            problems.append(f"{where}: type {ctype!r}: expected an FMU ({FMU_MIME})")
            continue
        if c.get("implementation", "any") == "ModelExchange":
            problems.append(f"{where}: implementation=\"ModelExchange\": this master runs co-simulation FMUs only")
            continue
        src = c.get("source", "")
        fmu = _inside(base, src)
        if fmu is None:
            problems.append(f"{where}: source {src!r}: expected a path inside the archive (no absolute path, no '..')")
            continue
        entry: dict[str, Any] = {"fmu": str(fmu.relative_to(base))}
        m = _ann(c, "Component").get("stepMultiple")
        if m is not None:
            entry["step_multiple"] = int(m)
        comps[name] = entry
        if fmu.is_file():
            try:
                itfs[name] = itf = read_fmu(fmu)
            except DescribeError:
                continue      # check reports it with the component's name
            step = _fmu_default_step(fmu)
            if step:
                fmu_steps.append(step)
            # Connector units must be the FMU's: SSP would convert, this master does not.
            for con in c.findall("ssd:Connectors/ssd:Connector", NS):
                real = con.find("ssc:Real", NS)
                v = itf.variables.get(con.get("name"))
                if real is not None and v is not None and real.get("unit") and v.unit and real.get("unit") != v.unit:
                    problems.append(f"{where}: connector {con.get('name')!r} declares unit {real.get('unit')!r}, "
                                    f"the FMU's variable has {v.unit!r}: unit conversion is not supported")
        for pname, _t, value in _parameter_sets(c, base, where, problems):
            _bind(entry, itfs.get(name), pname, value)
    for pname, _t, value in _parameter_sets(system, base, f"{path.name}: system {sname!r}", problems):
        cname, _, var = pname.partition(".")
        if cname not in comps or not var:
            problems.append(f"{path.name}: system parameter {pname!r}: expected 'component.variable' with one of "
                            f"the components ({', '.join(comps) or 'none'})")
            continue
        _bind(comps[cname], itfs.get(cname), var, value)
    if "step" not in sim:
        other = _foreign_step(system, de)
        if other is not None:
            sim["step"] = other
        elif fmu_steps:
            sim["step"] = min(fmu_steps)
        else:
            problems.append(f"{path.name}: no step size: expected the annotation <ssc:Annotation type=\"{ANNOTATION}\">"
                            f"<mf:Simulation step=\"...\"/> on the system, an annotation element with a stepSize "
                            f"attribute (OMSimulator's FixedStepMaster), or a DefaultExperiment stepSize in an FMU")
    data["components"] = comps

    # -- connections ----------------------------------------------------------------------------
    conns = []
    connected: set[tuple[str, str]] = set()
    for k, con in enumerate(system.findall("ssd:Connections/ssd:Connection", NS)):
        se, sc, ee, ec = (con.get("startElement"), con.get("startConnector"), con.get("endElement"),
                          con.get("endConnector"))
        where = f"{path.name}: connection {se or '(system)'}.{sc} -> {ee or '(system)'}.{ec}"
        if se is None or ee is None:
            problems.append(f"{where}: connections to the system's own connectors are not supported "
                            f"(connect component to component)")
            continue
        lt = con.find("ssc:LinearTransformation", NS)
        if lt is None:
            lt = con.find("ssd:LinearTransformation", NS)
        if lt is not None and (float(lt.get("factor", 1.0)) != 1.0 or float(lt.get("offset", 0.0)) != 0.0):
            problems.append(f"{where}: LinearTransformation (factor {lt.get('factor', 1.0)}, offset "
                            f"{lt.get('offset', 0.0)}) is not supported: insert a gain component instead")
            continue
        for t in ("BooleanMappingTransformation", "IntegerMappingTransformation", "EnumerationMappingTransformation"):
            if con.find(f"ssc:{t}", NS) is not None:
                problems.append(f"{where}: {t} is not supported (Real connections only)")
        entry = {"from": f"{se}.{sc}", "to": f"{ee}.{ec}"}
        a = _ann(con, "Connection")
        if a.get("delay"):
            entry["delay"] = int(a["delay"])
            if "initial" in a:
                entry["initial"] = float(a["initial"])
        conns.append(entry)
        connected.add((ee, ec))
    data["connections"] = conns

    # -- inputs neither connected nor given: their FMU start value (SSP's unconnected input) -----
    for name, itf in itfs.items():
        entry = comps.get(name)
        if entry is None:
            continue
        given = set(entry.get("inputs", {}))
        for v in itf.of("input"):
            if (name, v.name) not in connected and v.name not in given and v.type == "Real":
                entry.setdefault("inputs", {})[v.name] = float(v.start) if v.start is not None else 0.0
    return data, base


def _foreign_step(system: ET.Element, de: ET.Element | None) -> float | None:
    """A fixed step another tool annotated, e.g. OMSimulator's
    ``<oms:SimulationInformation><oms:FixedStepMaster stepSize="..."/>`` (any annotation element
    with a ``stepSize`` attribute, on the system or the DefaultExperiment)."""
    for owner in (system, de):
        if owner is None:
            continue
        for a in owner.findall("ssd:Annotations/ssc:Annotation", NS):
            for el in a.iter():
                if el.get("stepSize"):
                    try:
                        return float(el.get("stepSize"))
                    except ValueError:
                        return None
    return None


def _bind(entry: dict[str, Any], itf, name: str, value: Any) -> None:
    """A bound value goes to ``inputs`` when it names an FMU input, else to ``parameters``."""
    v = itf.variables.get(name) if itf is not None else None
    table = "inputs" if v is not None and v.causality == "input" else "parameters"
    entry.setdefault(table, {})[name] = value


def _fmu_default_step(path: Path) -> float | None:
    try:
        with zipfile.ZipFile(path) as z:
            de = ET.fromstring(z.read("modelDescription.xml")).find("DefaultExperiment")
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError):
        return None
    try:
        return float(de.get("stepSize")) if de is not None and de.get("stepSize") else None
    except ValueError:
        return None


def main_export(scenario: str, out: str, swaps=None, overrides=None) -> Path:
    """CLI helper: export and print what was written."""
    p = export_ssp(scenario, out, swaps=swaps, overrides=overrides)
    with zipfile.ZipFile(p) as z:
        fmus = [n for n in z.namelist() if n.endswith(".fmu")]
    print(f"wrote {p} ({SSD_NAME} + {len(fmus)} FMU{'s' if len(fmus) != 1 else ''}: "
          f"{', '.join(Path(f).name for f in fmus)})")
    return p


__all__ = ["export_ssp", "load_data", "validate_ssd", "build_ssd", "SspError"]
