"""SSP 1.0 and 2.0 import: ``run`` and ``check`` accept an ``.ssp`` in place of a TOML file.

:func:`load_data` extracts the archive once per process with the zip-slip checks of an FMU,
validates the SSD against the schema of the version it declares (1.0: the normative XSD; 2.0:
:mod:`orchestration.formats.ssp2_schema`) and translates it into the scenario data a TOML file
gives, so every ``check`` rule applies unchanged (the format is in
:mod:`orchestration.formats.ssp_schema`). Besides what the writer puts in, it reads what other
tools write: parameter bindings on the system as well as on components, inline or in ``.ssv``
files named by ``source`` (with ``prefix``), with their parameter mappings, inline or in
``.ssm`` files (:mod:`orchestration.formats.ssp_params`); and when our step annotation is missing, the step of
another tool's annotation element with a ``stepSize`` attribute (OMSimulator's
``FixedStepMaster``), else the smallest ``DefaultExperiment stepSize`` of the FMUs. Connector types
and units must equal the FMU's variables'. An input that is neither connected nor given
a value keeps its FMU start value (SSP's meaning of an unconnected input).

A connection's ``LinearTransformation`` becomes its ``factor``/``offset``, a Boolean, Integer or
Enumeration ``MappingTransformation`` its ``map`` (master/transforms.py); a LinearTransformation
between two different units, or a connection between them without one, gets SSP's unit
conversion in front of it, as a linear transformation (:mod:`orchestration.formats.ssp_units`),
unless the connection says ``suppressUnitConversion="true"``.

Refused, each with its own message: nested systems, signal dictionaries, connections to the
system's own connectors, components that are not FMUs, array parameter values, and sources
outside the archive.
"""
from __future__ import annotations

import atexit
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any

from orchestration.formats.ssp2_schema import TYPES as SSP2_TYPES
from orchestration.formats.ssp_params import inside as _inside, number, parameter_sets as _parameter_sets
from orchestration.formats.ssp_schema import ANNOTATION, FMU_MIME, NS, SSD_NAME, SSP_TYPES, ssp_type, validate
from orchestration.formats.ssp_units import UnitTable, compose, conversion
from orchestration.fmi.archive import ArchiveError, safe_extract
from orchestration.fmi.arrays import sized
from orchestration.fmi.describe import DescribeError, Interface, read_fmu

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
    base, root = _open_ssd(path, problems)
    if root is None:
        return None, None
    system = root.find("ssd:System", NS)
    sname = system.get("name", path.stem)
    data: dict[str, Any] = {"title": system.get("description", "") or f"SSP {path.name} (system {sname})"}
    _refuse_structure(system, path, sname, problems)
    if _duplicate_names(system, path, problems):
        return None, None       # which of two components a connection or a value means is anybody's guess
    de = root.find("ssd:DefaultExperiment", NS)
    ann = _ann(system, "Simulation")
    data["simulation"] = sim = _simulation(de, ann, path, problems)
    out = _output(ann, path, problems)
    if out:
        data["output"] = out
    comps, itfs, fmu_steps = _components(system, base, path, problems)
    _system_parameters(system, base, path, sname, comps, itfs, problems)
    if "step" not in sim:
        step = _step_elsewhere(system, de, fmu_steps, path, problems)
        if step is False:
            sim["step"] = None     # reported: another tool's step that is not a number
        elif step is not None:
            sim["step"] = step
        else:
            sim["step"] = None     # reported here: the scenario parser is not to report it again
            problems.append(f"{path.name}: no step size: expected the annotation <ssc:Annotation type=\"{ANNOTATION}\">"
                            f"<mf:Simulation step=\"...\"/> on the system, an annotation element with a stepSize "
                            f"attribute (OMSimulator's FixedStepMaster), or a DefaultExperiment stepSize in an FMU")
    data["components"] = comps
    fmu_paths = {n: base / c["fmu"] for n, c in comps.items()}
    data["connections"], connected = _connections(system, path, itfs, UnitTable(root, fmu_paths), problems)
    _unconnected_inputs(comps, itfs, connected)
    return data, base


def _open_ssd(path: Path, problems: list[str]) -> tuple[Path | None, ET.Element | None]:
    """(extraction folder, SSD root) of an archive whose SystemStructure.ssd validates; for an
    SSD file beside its FMUs (libcosim's folder layout), its folder and its root."""
    if not zipfile.is_zipfile(path) and path.suffix.lower() != ".ssp":
        base, ssd_path = path.parent, path
    else:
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
    version, invalid = validate(xml, "ssd")     # against the schema of the version it declares
    if invalid:
        more = f" (and {len(invalid) - 5} more)" if len(invalid) > 5 else ""
        against = f"the SSP {version} schema" if version in ("1.0", "2.0") else "a schema this master reads"
        problems.append(f"{path.name}: {SSD_NAME} does not validate against {against}: "
                        + "; ".join(invalid[:5]) + more)
        return None, None
    try:
        return base, ET.fromstring(xml)
    except (ET.ParseError, LookupError, ValueError) as exc:   # an encoding lxml reads and ElementTree does not
        problems.append(f"{path.name}: {SSD_NAME} cannot be read ({exc}): expected UTF-8")
        return None, None


def _refuse_structure(system: ET.Element, path: Path, sname: str, problems: list[str]) -> None:
    """One flat system of FMU components: nested systems and signal dictionaries are refused."""
    if system.find("ssd:Elements/ssd:System", NS) is not None:
        problems.append(f"{path.name}: system {sname!r} contains nested systems: expected one flat system "
                        f"of FMU components (flatten it in the authoring tool)")
    for kind in ("SignalDictionaryReference",):
        if system.find(f"ssd:Elements/ssd:{kind}", NS) is not None:
            problems.append(f"{path.name}: ssd:{kind} elements are not supported")


def _duplicate_names(system: ET.Element, path: Path, problems: list[str]) -> bool:
    """Components (or other elements) of one system sharing a name: each such name reported once."""
    names = [c.get("name") for c in system.findall("ssd:Elements/*", NS)]
    twice = sorted({n for n in names if names.count(n) > 1 and n is not None})
    for n in twice:
        problems.append(f"{path.name}: {names.count(n)} elements of system {system.get('name', '')!r} are named {n!r}: "
                        f"expected unique names (connections and parameter values name components by them)")
    return bool(twice)


def _simulation(de: ET.Element | None, ann: dict[str, str], path: Path, problems: list[str]) -> dict[str, Any]:
    """[simulation]: start and stop from DefaultExperiment, step and algorithm from our annotation."""
    sim: dict[str, Any] = {}
    if de is not None and de.get("startTime") is not None:
        sim["start"] = float(de.get("startTime"))
    if de is not None and de.get("stopTime") is not None:
        sim["stop"] = float(de.get("stopTime"))
    else:
        problems.append(f"{path.name}: no stop time: expected <ssd:DefaultExperiment stopTime=...>")
        sim["stop"] = None     # reported here: the scenario parser is not to report it again
    if "step" in ann:
        sim["step"] = number(ann["step"], float, f"{path.name}: annotation mf:Simulation step", problems)
    if "algorithm" in ann:
        sim["algorithm"] = ann["algorithm"]
    return sim


def _output(ann: dict[str, str], path: Path, problems: list[str]) -> dict[str, Any]:
    """[output] from our annotation on the system ({} when it says nothing)."""
    out: dict[str, Any] = {}
    if ann.get("outputVariables"):
        out["variables"] = ann["outputVariables"].split()
    if "outputInterval" in ann:
        interval = number(ann["outputInterval"], int, f"{path.name}: annotation mf:Simulation outputInterval",
                          problems)
        if interval is not None:
            out["interval"] = interval
    return out


_IMPLEMENTATIONS = {"CoSimulation": "co-simulation", "ModelExchange": "model-exchange"}


def _components(system: ET.Element, base: Path, path: Path,
                problems: list[str]) -> tuple[dict[str, dict[str, Any]], dict[str, Interface], list[float]]:
    """[components.*] entries, the interfaces of the FMUs that could be read, and their
    DefaultExperiment steps (the step of last resort)."""
    comps: dict[str, dict[str, Any]] = {}
    itfs: dict[str, Interface] = {}
    fmu_steps = []
    for c in system.findall("ssd:Elements/ssd:Component", NS):
        name = c.get("name")
        where = f"{path.name}: component {name!r}"
        fmu = _component_fmu(c, base, where, problems)
        if fmu is None:
            continue
        entry: dict[str, Any] = {"fmu": str(fmu.relative_to(base))}
        # SSP's implementation attribute picks the FMU's interface as the scenario key does
        # ("any", the default, leaves the choice to the master: co-simulation where offered).
        interface = _IMPLEMENTATIONS.get(c.get("implementation", "any"))
        if interface is not None:
            entry["interface"] = interface
        m = _ann(c, "Component").get("stepMultiple")
        m = m if m is None else number(m, int, f"{where}: annotation mf:Component stepMultiple", problems)
        if m is not None:
            entry["step_multiple"] = m
        comps[name] = entry
        if fmu.is_file():
            try:
                # an FMI 3 array's connectors and bindings are its elements, y[1], A[1,2] (fmi/arrays.py)
                itfs[name] = itf = sized(read_fmu(fmu))[0]
            except DescribeError:
                continue      # check reports it with the component's name
            step = _fmu_default_step(fmu)
            if step:
                fmu_steps.append(step)
            _check_connector_units(c, itf, where, problems)
        for pname, _t, value in _parameter_sets(c, base, where, problems):
            _bind(entry, itfs.get(name), pname, value)
    return comps, itfs, fmu_steps


def _component_fmu(c: ET.Element, base: Path, where: str, problems: list[str]) -> Path | None:
    """The FMU file a component names: an FMU inside the archive."""
    ctype = c.get("type", FMU_MIME)
    if ctype != FMU_MIME:
        problems.append(f"{where}: type {ctype!r}: expected an FMU ({FMU_MIME})")
        return None
    src = c.get("source", "")
    fmu = _inside(base, src)
    if fmu is None:
        problems.append(f"{where}: source {src!r}: expected a path inside the archive (no absolute path, no '..')")
    return fmu


def _check_connector_units(c: ET.Element, itf: Interface, where: str, problems: list[str]) -> None:
    """Connector types and units must be the FMU's: SSP would convert, this master does not."""
    for con in c.findall("ssd:Connectors/ssd:Connector", NS):
        v = itf.variables.get(con.get("name"))
        if v is None:
            continue
        declared = next((t for t in SSP_TYPES + SSP2_TYPES if con.find(f"ssc:{t}", NS) is not None), None)
        # SSP 1.0 names Real and Integer; SSP 2.0 also the machine types (Float64, Int8, ...)
        if declared is not None and declared not in (ssp_type(v), v.machine_type):
            problems.append(f"{where}: connector {con.get('name')!r} declares type {declared}, the FMU's variable is "
                            f"{v.fmi_type or v.type} (SSP {ssp_type(v)})")
            continue
        real = con.find("ssc:Real", NS)
        if real is not None and real.get("unit") and v.unit and real.get("unit") != v.unit:
            problems.append(f"{where}: connector {con.get('name')!r} declares unit {real.get('unit')!r}, "
                            f"the FMU's variable has {v.unit!r}: unit conversion is not supported")


def _system_parameters(system: ET.Element, base: Path, path: Path, sname: str, comps: dict[str, dict[str, Any]],
                       itfs: dict[str, Interface], problems: list[str]) -> None:
    """Values bound on the system itself, named "component.variable"."""
    for pname, _t, value in _parameter_sets(system, base, f"{path.name}: system {sname!r}", problems):
        cname, _, var = pname.partition(".")
        if cname not in comps or not var:
            problems.append(f"{path.name}: system parameter {pname!r}: expected 'component.variable' with one of "
                            f"the components ({', '.join(comps) or 'none'})")
            continue
        _bind(comps[cname], itfs.get(cname), var, value)


def _step_elsewhere(system: ET.Element, de: ET.Element | None, fmu_steps: list[float], path: Path,
                    problems: list[str]) -> float | None | bool:
    """The base step of an SSP another tool wrote: its own annotation's, else the FMUs' smallest."""
    other = _foreign_step(system, de, path, problems)
    if other is not None:
        return other
    return min(fmu_steps) if fmu_steps else None


def _connections(system: ET.Element, path: Path, itfs: dict[str, Interface], units: UnitTable,
                 problems: list[str]) -> tuple[list[dict], set[tuple[str, str]]]:
    """[[connections]], and the (component, input) ends they connect."""
    conns = []
    connected: set[tuple[str, str]] = set()
    for con in system.findall("ssd:Connections/ssd:Connection", NS):
        entry = _connection(con, path, itfs, units, problems)
        if entry is not None:
            conns.append(entry)
            connected.add((con.get("endElement"), con.get("endConnector")))
    return conns, connected


def _connection(con: ET.Element, path: Path, itfs: dict[str, Interface], units: UnitTable,
                problems: list[str]) -> dict | None:
    """One component-to-component connection, with its transformation, or None (refused)."""
    se, sc, ee, ec = (con.get("startElement"), con.get("startConnector"), con.get("endElement"),
                      con.get("endConnector"))
    where = f"{path.name}: connection {se or '(system)'}.{sc} -> {ee or '(system)'}.{ec}"
    if se is None or ee is None:
        problems.append(f"{where}: connections to the system's own connectors are not supported "
                        f"(connect component to component)")
        return None
    entry: dict[str, Any] = {"from": f"{se}.{sc}", "to": f"{ee}.{ec}"}
    transform = _transformation(con, where, problems)
    if transform is False:
        return None
    transform = _with_unit_conversion(con, transform, itfs, units, (se, sc, ee, ec), where, problems)
    if transform is False:
        return None
    if transform:
        entry.update(transform)
    a = _ann(con, "Connection")
    if a.get("delay"):
        for key, kind in (("delay", int), ("initial", float)):
            value = number(a[key], kind, f"{where}: annotation mf:Connection {key}", problems) if key in a else None
            if value is not None:
                entry[key] = value
    return entry


_MAPPINGS = ("BooleanMappingTransformation", "IntegerMappingTransformation", "EnumerationMappingTransformation")


def _transformation(con: ET.Element, where: str, problems: list[str]) -> dict[str, Any] | None | bool:
    """A connection's transformation as scenario keys ({"factor", "offset"} or {"map"}), None
    for none (an identity LinearTransformation is none), False when it is refused (reported)."""
    lt = con.find("ssc:LinearTransformation", NS)
    if lt is None:
        lt = con.find("ssd:LinearTransformation", NS)    # an older draft's namespace
    if lt is not None:
        try:
            factor, offset = float(lt.get("factor", 1.0)), float(lt.get("offset", 0.0))
        except ValueError:
            problems.append(f"{where}: LinearTransformation: expected numbers as factor and offset, got "
                            f"{lt.get('factor')!r} and {lt.get('offset')!r}")
            return False
        return None if (factor, offset) == (1.0, 0.0) else {"factor": factor, "offset": offset}
    for tag in _MAPPINGS:
        m = con.find(f"ssc:{tag}", NS)
        if m is None:
            continue
        entries = {}
        for e in m.findall("ssc:MapEntry", NS):
            target: Any = e.get("target", "")
            if tag.startswith("Boolean"):
                target = target.strip() in ("true", "1")
            elif tag.startswith("Integer"):
                target = number(target, int, f"{where}: {tag} MapEntry target", problems)
                if target is None:
                    return False
            entries[e.get("source", "").strip()] = target
        if tag.startswith("Boolean"):   # xs:boolean may write 1/0
            entries = {("true" if k in ("true", "1") else "false"): v for k, v in entries.items()}
        return {"map": entries}
    return None


def _with_unit_conversion(con: ET.Element, transform, itfs: dict[str, Interface], units: UnitTable,
                          ends: tuple[str, str, str, str], where: str, problems: list[str]):
    """The connection's transformation with SSP's unit conversion put in front of it (see
    ssp_units): unchanged when the units agree, are unspecified, or the conversion is suppressed;
    False (reported) when the units differ and cannot be converted."""
    se, sc, ee, ec = ends
    sv = itfs[se].variables.get(sc) if se in itfs else None
    dv = itfs[ee].variables.get(ec) if ee in itfs else None
    suppressed = con.get("suppressUnitConversion", "false").strip() in ("true", "1")
    if suppressed or sv is None or dv is None or not (sv.unit and dv.unit) or sv.unit == dv.unit:
        return transform
    if transform and "map" in transform:
        return transform           # a mapping of discrete values: the structure's unit check decides
    conv = conversion(sv.unit, units.base(se, sv.unit), dv.unit, units.base(ee, dv.unit))
    if isinstance(conv, str):
        problems.append(f"{where}: SSP converts between the units of the two ends, and here it cannot: {conv}; "
                        f"give the conversion as a LinearTransformation with suppressUnitConversion=\"true\"")
        return False
    factor, offset = compose(*conv, (transform or {}).get("factor", 1.0), (transform or {}).get("offset", 0.0))
    return {"factor": factor, "offset": offset}


def _unconnected_inputs(comps: dict[str, dict[str, Any]], itfs: dict[str, Interface],
                        connected: set[tuple[str, str]]) -> None:
    """Inputs neither connected nor given keep their FMU start value (SSP's unconnected input)."""
    for name, itf in itfs.items():
        entry = comps.get(name)
        if entry is None:
            continue
        given = set(entry.get("inputs", {}))
        for v in itf.of("input"):
            # an FMI 3 array (connected by element) keeps its start values in the structure (master/shapes.py)
            if (name, v.name) not in connected and v.name not in given and v.type == "Real" and not v.dims:
                entry.setdefault("inputs", {})[v.name] = float(v.start) if v.start is not None else 0.0


def recognise_blocks(scen) -> None:
    """Mark the components of an imported SSP whose FMU is one of this project's blocks, built
    from this checkout's code, with their registry name: ``--no-fmi`` then runs their Python
    classes, and ``check`` treats them as it treats ``fmus/`` (block parameters built in-process,
    every input connected or given). An FMU of a block built from other code is left an FMU, and
    the reason is kept for ``--no-fmi``'s message."""
    for c in scen.components.values():
        if c.registry_name is None and c.path is not None and c.path.is_file():
            c.registry_name, c.block_hint = _own_block(c.path)


def _own_block(path: Path) -> tuple[str | None, str]:
    """(registry name, "") when the FMU's face is the one ``make fmus`` writes for a block from
    the current code; (None, why not) when it is a block's face from other code; (None, "") else."""
    from components.provenance import FMI2_FACE, block_source_hash
    from components.registry import block_paths
    from orchestration.faces import face_bundle, face_source, read_face

    found = read_face(path)
    if found is None or found[0] != "mfmu":
        return None, ""
    _, name, text = found
    paths = block_paths()
    if name not in paths:
        return None, ""
    code = block_source_hash(paths[name].split(":")[0], FMI2_FACE)
    if text != face_source(name, paths[name], code, face_bundle(text) or ""):   # its block's code, any build
        return None, (f"its FMU is block {name!r} built from other code than this checkout's (another "
                      f"BUILD_HASH); export the SSP again after `make fmus`")
    return name, ""


def _foreign_step(system: ET.Element, de: ET.Element | None, path: Path, problems: list[str]) -> float | None | bool:
    """A fixed step another tool annotated, e.g. OMSimulator's
    ``<oms:SimulationInformation><oms:FixedStepMaster stepSize="..."/>`` (any annotation element
    with a ``stepSize`` attribute, on the system or the DefaultExperiment)."""
    for owner in (system, de):
        if owner is None:
            continue
        for a in owner.findall("ssd:Annotations/ssc:Annotation", NS):
            for el in a.iter():
                if el.get("stepSize"):
                    step = number(el.get("stepSize"), float, f"{path.name}: annotation {a.get('type')!r}: "
                                  f"{el.tag.rpartition('}')[2]} stepSize", problems)
                    return False if step is None else step   # False: reported, not to be guessed instead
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
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError, LookupError, ValueError):
        return None
    try:
        return float(de.get("stepSize")) if de is not None and de.get("stepSize") else None
    except ValueError:
        return None


__all__ = ["load_data", "recognise_blocks"]
