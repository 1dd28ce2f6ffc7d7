"""SSP 1.0 export: ``python -m orchestration export-ssp SCENARIO OUT.ssp``.

:func:`export_ssp` checks the scenario (TOML or SSP), builds its ``SystemStructure.ssd`` from the
resolved :class:`SystemStructure` (the format is in :mod:`orchestration.exchange.ssp_schema`),
validates it against the SSP 1.0 XSD and writes the archive with every FMU under ``resources/``
(one file per distinct FMU, renamed when two FMUs share a name).
"""
from __future__ import annotations

import datetime
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any

from orchestration.exchange.ssp_schema import ANNOTATION, FMU_MIME, SSD_NAME, SspError, _q, validate_ssd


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
                                                               "implementation": "ModelExchange" if
                                                               cs.interface == "model-exchange" else "CoSimulation"})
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
        # An input of a third-party FMU may be neither connected nor fixed: it keeps its start value.
        fixed = [(v, cs.inputs[v.name].value) for v in cs.itf.of("input")
                 if v.name in cs.inputs and cs.inputs[v.name].kind == "fixed"]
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
    from orchestration.master.api import check_scenario
    from orchestration.master.scenario import FMU_DIR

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


def main_export(scenario: str, out: str, swaps=None, overrides=None) -> Path:
    """CLI helper: export and print what was written."""
    p = export_ssp(scenario, out, swaps=swaps, overrides=overrides)
    with zipfile.ZipFile(p) as z:
        fmus = [n for n in z.namelist() if n.endswith(".fmu")]
    print(f"wrote {p} ({SSD_NAME} + {len(fmus)} FMU{'s' if len(fmus) != 1 else ''}: "
          f"{', '.join(Path(f).name for f in fmus)})")
    return p


__all__ = ["export_ssp", "build_ssd", "main_export"]
