"""SSP export: ``python -m orchestration export-ssp SCENARIO OUT.ssp [--ssp-version 2.0]``.

:func:`export_ssp` checks the scenario (TOML or SSP), builds its ``SystemStructure.ssd`` from the
resolved :class:`SystemStructure` (the format is in :mod:`orchestration.formats.ssp_schema`),
validates it against the schema of the version written and writes the archive with every FMU
under ``resources/`` (one file per distinct FMU, renamed when two FMUs share a name).

SSP 1.0 is the default. SSP 2.0 (same namespaces, ``version="2.0"``) writes each connector's and
parameter's type as the FMU's machine type (ssc:Float64, ssc:Int32, ... where 1.0 can only say
Real and Integer), which a 2.0 reader checks against the FMU exactly.
"""
from __future__ import annotations

import datetime
import warnings
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Callable

from orchestration.errors import ScenarioError
from orchestration.formats.ssp_schema import (ANNOTATION, FMU_MIME, SSD_NAME, SspError, _q, fmu_unit_bases,
                                              ssp_type as _ssp1_type, validate)
from orchestration.files import replacing, same_file_problem


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _ssp_type(v, version: str = "1.0") -> str:
    """The SSP type written for variable ``v``: 1.0's (Real, Integer, ...), 2.0's machine type."""
    t = _ssp1_type(v)
    return v.machine_type if version == "2.0" and t in ("Real", "Integer") else t


def _param(parent: ET.Element, var, value: Any, itf, version: str = "1.0") -> None:
    """One ssv:Parameter of ``var``'s SSP type (an Enumeration by its item's name)."""
    vtype = _ssp_type(var, version)
    p = ET.SubElement(parent, _q("ssv", "Parameter"), name=var.name)
    if vtype == "Enumeration":
        names = [k for k, n in (itf.items(var) or {}).items() if n == value]
        value = names[0] if names else value
    ET.SubElement(p, _q("ssv", vtype), {"value": _fmt(float(value) if vtype in ("Real", "Float64", "Float32") else value)})


def _annotation(parent: ET.Element, tag: str, **attrs: str) -> None:
    anns = ET.SubElement(parent, _q("ssd", "Annotations"))
    ann = ET.SubElement(anns, _q("ssc", "Annotation"), type=ANNOTATION)
    ET.SubElement(ann, _q("mf", tag), {k: v for k, v in attrs.items() if v is not None})


class _Tables:
    """The units and enumerations the connectors use (written once each, at the SSD's root)."""

    def __init__(self):
        self.units: dict[str, dict] = {}
        self.enumerations: dict[str, dict[str, int]] = {}

    def write(self, root: ET.Element) -> None:
        if self.enumerations:
            enums = ET.SubElement(root, _q("ssd", "Enumerations"))
            for ename, items in sorted(self.enumerations.items()):
                e = ET.SubElement(enums, _q("ssc", "Enumeration"), name=ename)
                for iname, value in items.items():
                    ET.SubElement(e, _q("ssc", "Item"), name=iname, value=str(value))
        if self.units:
            units = ET.SubElement(root, _q("ssd", "Units"))
            for uname, base in sorted(self.units.items()):
                u = ET.SubElement(units, _q("ssc", "Unit"), name=uname)
                attrs = {k: (repr(float(v)) if k in ("factor", "offset") else str(v)) for k, v in base.items()}
                ET.SubElement(u, _q("ssc", "BaseUnit"), attrs)


def _connectors(c: ET.Element, cs, tables: _Tables, version: str = "1.0") -> None:
    """ssd:Connectors of one component: its connected inputs and every output, each with its
    SSP type (ssc:Real with its unit, ssc:Integer, ssc:Boolean, ssc:String, ssc:Enumeration)."""
    from components.fmu.units import _BASE

    fmu_units = fmu_unit_bases(cs.fmu_path)
    connectors = ET.SubElement(c, _q("ssd", "Connectors"))
    connected = [v for v in cs.itf.of("input") if (cs.inputs.get(v.name) is not None and cs.inputs[v.name].kind != "fixed")
                 or v.name in cs.string_inputs]
    outputs = [v for v in cs.itf.of("output") if _ssp1_type(v) in ("Real", "Integer", "Boolean", "String", "Enumeration")]
    for v in connected + outputs:
        con = ET.SubElement(connectors, _q("ssd", "Connector"), name=v.name, kind=v.causality)
        vtype = _ssp_type(v, version)
        el = ET.SubElement(con, _q("ssc", vtype))
        if vtype == "Enumeration":
            items = dict(cs.itf.items(v) or {})
            ename = v.declared_type or f"{cs.name}.{v.name}"
            if tables.enumerations.get(ename, items) != items:   # two FMUs, one type name, other items
                ename = f"{cs.name}.{ename}"
            el.set("name", ename)
            tables.enumerations[ename] = items
        # A unit goes into the SSD only with its SI base exponents (ssc:Unit requires a
        # BaseUnit; writing an empty one would declare it dimensionless).
        base = (fmu_units.get(v.unit) or _BASE.get(v.unit)) if v.unit and _ssp1_type(v) == "Real" else None
        if base is not None:
            el.set("unit", v.unit)
            tables.units.setdefault(v.unit, base)


def _parameter_bindings(c: ET.Element, cs, version: str = "1.0") -> None:
    """An inline ssv:ParameterSet with the component's parameters and fixed input values (an
    input of a third-party FMU may be neither connected nor fixed: it keeps its start value)."""
    fixed = [(v, cs.inputs[v.name].value) for v in cs.itf.of("input")
             if v.name in cs.inputs and cs.inputs[v.name].kind == "fixed"]
    fixed += [(v, value) for v, value in cs.start_values]       # String inputs' fixed values
    if not (cs.params or fixed):
        return
    pbs = ET.SubElement(c, _q("ssd", "ParameterBindings"))
    pb = ET.SubElement(pbs, _q("ssd", "ParameterBinding"))
    pv = ET.SubElement(pb, _q("ssd", "ParameterValues"))
    ps = ET.SubElement(pv, _q("ssv", "ParameterSet"), version=version, name=f"{cs.name}")
    params = ET.SubElement(ps, _q("ssv", "Parameters"))
    for var, value in list(cs.params) + fixed:
        _param(params, var, value, cs.itf, version)


def _transformation(con: ET.Element, tr, src_var, dst_var) -> None:
    """The ssc: transformation element of a transformed connection (SSP writes it first)."""
    if tr.kind == "linear":
        ET.SubElement(con, _q("ssc", "LinearTransformation"), factor=repr(tr.factor), offset=repr(tr.offset))
        if src_var.unit and dst_var.unit and src_var.unit != dst_var.unit:
            # The factor is the whole conversion, as the scenario means it: no unit conversion first.
            con.set("suppressUnitConversion", "true")
        return
    m = ET.SubElement(con, _q("ssc", f"{tr.kind}MappingTransformation"))
    for a, b in tr.labels:
        ET.SubElement(m, _q("ssc", "MapEntry"), source=a, target=b)


def _connections(system: ET.Element, comps) -> None:
    conns = [(di, iname, src) for di, cs in enumerate(comps) for iname, src in cs.inputs.items() if src.kind != "fixed"]
    conns += [(di, iname, SimpleNamespace(comp=si, var=sname, kind="output", transform=None))
              for di, cs in enumerate(comps) for iname, (si, sname) in cs.string_inputs.items()]
    if not conns:
        return
    connections = ET.SubElement(system, _q("ssd", "Connections"))
    for di, iname, src in conns:
        con = ET.SubElement(connections, _q("ssd", "Connection"), {
            "startElement": comps[src.comp].name, "startConnector": src.var,
            "endElement": comps[di].name, "endConnector": iname})
        if src.transform is not None:
            _transformation(con, src.transform, comps[src.comp].itf.variables[src.var],
                            comps[di].itf.variables[iname])
        if src.kind == "delayed":
            _annotation(con, "Connection", delay="1", initial=repr(float(src.value)))


def build_ssd(st, fmu_names: dict[str, str], name: str, stop: float | None = None, version: str = "1.0") -> bytes:
    """The SystemStructure.ssd text of a resolved :class:`SystemStructure`.

    ``fmu_names`` maps each component to its file name under ``resources/``; ``stop``: the
    DefaultExperiment's stop time (default the scenario's stop); ``version``: "1.0" or "2.0".
    """
    scen = st.scenario
    comps = st.components
    root = ET.Element(_q("ssd", "SystemStructureDescription"), {
        "version": version, "name": name,
        "generationTool": "marine-fmu (python -m orchestration export-ssp)",
        "generationDateAndTime": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    })
    system = ET.SubElement(root, _q("ssd", "System"), name=name)
    if scen.title:
        system.set("description", scen.title)
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    tables = _Tables()
    for cs in comps:
        c = ET.SubElement(elements, _q("ssd", "Component"), {"name": cs.name, "type": FMU_MIME,
                                                               "source": f"resources/{fmu_names[cs.name]}",
                                                               "implementation": "ModelExchange" if
                                                               cs.interface == "model-exchange" else "CoSimulation"})
        _connectors(c, cs, tables, version)
        _parameter_bindings(c, cs, version)
        if cs.step_multiple != 1:
            _annotation(c, "Component", stepMultiple=str(cs.step_multiple))
    _connections(system, comps)
    sim = {"step": repr(scen.step), "algorithm": scen.algorithm, "outputInterval": str(scen.output_interval)}
    if scen.output_variables is not None:
        sim["outputVariables"] = " ".join(scen.output_variables)
    _annotation(system, "Simulation", **sim)
    tables.write(root)
    ET.SubElement(root, _q("ssd", "DefaultExperiment"), startTime=repr(scen.start),
                  stopTime=repr(float(scen.stop if stop is None else stop)))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def fmu_file_names(components, own: frozenset[str] = frozenset()) -> dict[str, str]:
    """Component name -> the FMU's file name inside an export (SSP archive, OSP folder): one
    file per distinct FMU path, its own name unless another FMU of that name came first
    (``name_2.fmu``, ``name_3.fmu``, ...); a component in ``own`` gets a file of its own
    (``<fmu>_<component>.fmu``: --inline-parameters' copy with that component's defaults)."""
    names: dict[str, str] = {}
    by_path: dict[Path | str, str] = {}
    for cs in components:
        p = cs.fmu_path.resolve()
        key: Path | str = f"{cs.name}\0{p}" if cs.name in own else p
        if key not in by_path:
            stem, k = (f"{p.stem}_{cs.name}" if cs.name in own else p.stem), 1
            fname = f"{stem}.fmu"
            while fname in by_path.values():
                k += 1
                fname = f"{stem}_{k}.fmu"
            by_path[key] = fname
        names[cs.name] = by_path[key]
    return names


def export_ssp(scenario: str | Path, out: str | Path, *, swaps: dict[str, str] | None = None,
               overrides: dict[str, Any] | None = None, fmu_dir: Path | None = None,
               stop: float | None = None, warn: Callable[[str], None] | None = None, version: str = "1.0",
               inline_parameters: bool = False, note: Callable[[str], None] | None = None) -> Path:
    """Write scenario ``scenario`` (TOML or SSP) as the SSP archive ``out``; returns ``out``.

    ``stop``: the stop time written (checked as ``run --stop`` checks it, but it may be later than
    the scenario's; an OSP configuration without ``EndTime`` needs it); ``version``: the SSP
    version written, "1.0" (the default) or "2.0". ``warn`` receives each :func:`delay_warnings`
    message once the archive is written (default: :func:`warnings.warn`); ``note`` each paragraph
    of the note on what other tools run of it (exchange/ssp_other_tools.py; also in the archive as
    NOTE_NAME). ``inline_parameters``: every component with bound values gets an FMU copy whose
    defaults are those values (refused, with each reason, where that cannot make FMPy run the same
    model). Raises ``ScenarioError`` when the scenario does not check, :class:`SspError` when the
    archive cannot be written.
    """
    from orchestration.exchange.ssp_other_tools import (NOTE_NAME, inline_fmu, inline_problems, inline_values,
                                                        other_tools_note)
    from orchestration.master.api import check_scenario, stop_problems
    from orchestration.paths import FMU_DIR

    scenario, out = Path(scenario), Path(out)
    if version not in ("1.0", "2.0"):
        raise SspError(f"{out}: SSP version {version!r}: expected 1.0 or 2.0")
    if out.suffix.lower() != ".ssp":
        raise SspError(f"{out}: expected an output file name ending in .ssp, got {out.name!r}")
    st = check_scenario(scenario, overrides=overrides, swaps=swaps, fmu_dir=fmu_dir or FMU_DIR, stop=stop)
    stop_refused = stop_problems(st, stop, later=True) if stop is not None else []
    if stop_refused:
        raise ScenarioError(stop_refused, str(scenario))
    same = same_file_problem(out, [("the scenario", Path(scenario))] + [
        (f"the FMU of component {cs.name}", Path(cs.fmu_path)) for cs in st.components], "export-ssp")
    if same:
        raise SspError(same)
    if inline_parameters:
        refused = inline_problems(st)
        if refused:
            raise SspError(f"export-ssp --inline-parameters {out.name}: " + "; ".join(refused))
    inlined = frozenset(cs.name for cs in st.components if inline_parameters and inline_values(cs))
    names = fmu_file_names(st.components, inlined)
    name = scenario.stem
    ssd = build_ssd(st, names, name, stop, version)
    _, problems = validate(ssd, "ssd")
    if problems:  # a bug here, not the user's: say so plainly
        raise SspError(f"{out.name}: the generated SystemStructure.ssd does not validate against SSP {version}: "
                       + "; ".join(problems[:5]))
    notes = other_tools_note(st, bool(inlined))
    out.parent.mkdir(parents=True, exist_ok=True)
    with replacing(out) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr(SSD_NAME, ssd)
        for cs in st.components:
            fname = f"resources/{names[cs.name]}"
            if fname in z.namelist():
                continue
            if cs.name in inlined:
                z.writestr(fname, inline_fmu(cs))
            else:
                z.write(cs.fmu_path.resolve(), fname)
        z.writestr(NOTE_NAME, "What other tools run of this archive (marine-fmu export-ssp)\n\n"
                   + "\n\n".join(notes) + "\n")
    for paragraph in notes:
        if note is not None:
            note(paragraph)
    for message in delay_warnings(st, out.name):
        (warn or (lambda text: warnings.warn(text, stacklevel=3)))(message)
    return out


def delay_warnings(st, out_name: str) -> list[str]:
    """One warning per delayed connection of the resolved scenario ``st``: SSP 1.0 has no delay,
    so the archive keeps it only in our annotation, and any other tool runs another model."""
    return [f"warning: connection {c.src} -> {c.dst} has delay = {c.delay}, which SSP 1.0 cannot express: "
            f"{out_name} keeps it only in a marine-fmu annotation, which other tools ignore, so they will run "
            f"this connection without the delay, i.e. another model (libcosim does, measured on the MPC cases); "
            f"only this project's master reads it back as written"
            for c in st.scenario.connections if c.delay]


def main_export(scenario: str, out: str, swaps=None, overrides=None, stop=None, version: str = "1.0",
                inline_parameters=False) -> Path:
    """CLI helper: export, print what was written and what other tools will run of it (the note
    the archive holds), and warn (stderr) about what they will not run as written."""
    import sys

    from orchestration.exchange.ssp_other_tools import NOTE_NAME

    warned: list[str] = []
    notes: list[str] = []
    p = export_ssp(scenario, out, swaps=swaps, overrides=overrides, stop=stop, warn=warned.append, version=version,
                   inline_parameters=inline_parameters, note=notes.append)
    with zipfile.ZipFile(p) as z:
        fmus = [n for n in z.namelist() if n.endswith(".fmu")]
    print(f"wrote {p} (SSP {version}: {SSD_NAME} + {len(fmus)} FMU{'s' if len(fmus) != 1 else ''}: "
          f"{', '.join(Path(f).name for f in fmus)}; {NOTE_NAME}: what other tools run of it)")
    for paragraph in notes:
        print(f"  note: {paragraph}")
    for warning in warned:
        print(warning, file=sys.stderr)
    return p


__all__ = ["export_ssp", "build_ssd", "delay_warnings", "main_export"]
