"""Open Simulation Platform export: ``export-osp SCENARIO DIR`` writes what libcosim runs.

Into ``DIR``: ``OspSystemStructure.xml``, every FMU the scenario uses (one file per distinct FMU)
and, beside each, its ``<modelName>_OspModelDescription.xml`` (its vector ports as typed groups,
:func:`orchestration.formats.osp_md.port_groups`). The configuration maps the scenario like this:

=============================  =====================================================================
scenario                       OspSystemStructure.xml
=============================  =====================================================================
start, stop, step              ``StartTime``, ``EndTime``, ``BaseStepSize``
algorithm                      ``fixedStep`` (libcosim has no Gauss-Seidel: a Gauss-Seidel scenario
                               runs there as our Jacobi mode does, which the export says)
a component, step_multiple     a ``Simulator``, ``stepSize`` = step_multiple x step
parameters, fixed inputs       ``InitialValues``
a connection                   a ``VariableGroupConnection`` per group pair where a whole vector
                               port feeds a whole vector port whose groups match (a wrench into a
                               wrench: Force and Torque), else a ``VariableConnection`` per element
factor, offset                 per element a ``LinearTransformation`` function (``Functions``) and
                               two ``SignalConnection``: the source into its ``in``, its ``out`` into
                               the destination. libcosim computes ``offset + factor * in`` in the same
                               transfer, so the connection keeps its timing
=============================  =====================================================================

Refused with the reason: delayed connections (``delay = 1``: OSP has no delay) and mapping
transformations (``map``: OSP has no such function).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

from orchestration.formats.osp_md import MD_SUFFIX, interface_groups, write_model_description
from orchestration.exchange.ssp_write import fmu_file_names
from orchestration.files import copy_file, same_file_problem, write_bytes

OSS_NS = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
CONFIG = "OspSystemStructure.xml"


class OspExportError(ValueError):
    """A scenario cannot be written as an OSP configuration (the message says why)."""


def _num(x: float) -> str:
    """A time as decimal text that parses back to the same double and to whole nanoseconds."""
    return format(x, ".15g")


def _typed(var, value: Any) -> tuple[str, str]:
    """(InitialValue child element, value text) of a value of ``var``'s type."""
    t = var.machine_type
    if t == "Boolean":
        return "Boolean", "true" if value else "false"
    if t == "String":
        return "String", str(value)
    if t == "Float64" or t == "Float32":
        return "Real", repr(float(value))
    return "Integer", str(int(value))


def _simulators(root: ET.Element, st, files: dict[str, str]) -> None:
    sims = ET.SubElement(root, "Simulators")
    h = st.scenario.step
    for cs in st.components:
        attrs = {"name": cs.name, "source": files[cs.name]}
        if cs.step_multiple > 1:
            attrs["stepSize"] = _num(cs.step_multiple * h)
        el = ET.SubElement(sims, "Simulator", **attrs)
        values = [(v, x) for v, x in cs.params + cs.start_values]
        values += [(cs.itf.variables[n], s.value) for n, s in cs.inputs.items() if s.kind == "fixed"]
        if values:
            ivs = ET.SubElement(el, "InitialValues")
            for var, x in values:
                iv = ET.SubElement(ivs, "InitialValue", variable=var.name)
                tag, text = _typed(var, x)
                ET.SubElement(iv, tag, value=text)


def _connection_elements(st) -> tuple[list[tuple[str, tuple, tuple]], list[tuple[str, float, float]]]:
    """(connections, functions). Each connection is ("VariableGroupConnection" |
    "VariableConnection" | "SignalConnection", (simulator, name) source, (simulator, name)
    destination), grouped where both ends' groups match; a SignalConnection's ends are
    ("Variable", simulator, name) and ("Signal", function, "in" | "out"). Each function is a
    LinearTransformation (name, factor, offset)."""
    from orchestration.master.scenario import split_ref

    comps = {cs.name: cs for cs in st.components}
    groups = {cs.name: interface_groups(cs.itf) for cs in st.components}
    out: list[tuple[str, tuple, tuple]] = []
    functions: list[tuple[str, float, float]] = []
    for conn in st.scenario.connections:
        where = f"connection {conn.src} -> {conn.dst}"
        if conn.delay:
            raise OspExportError(f"{where}: delay = 1 has no counterpart in an OSP configuration (libcosim's "
                                 f"fixed-step algorithm already takes every input from the previous step)")
        (sc, sv), (dc, dv) = split_ref(conn.src), split_ref(conn.dst)
        if conn.transform:
            if "map" in conn.transform:
                raise OspExportError(f"{where}: a mapping transformation (map = ...) has no counterpart among OSP's "
                                     f"functions (LinearTransformation, Sum, VectorSum); insert a component for it")
            factor, offset = float(conn.transform.get("factor", 1.0)), float(conn.transform.get("offset", 0.0))
            for a, b in zip(comps[sc].itf.port(sv), comps[dc].itf.port(dv)):
                name = f"{dc}.{b.name}"          # an input has one source: one function per destination
                functions.append((name, factor, offset))
                out += [("SignalConnection", ("Variable", sc, a.name), ("Signal", name, "in")),
                        ("SignalConnection", ("Signal", name, "out"), ("Variable", dc, b.name))]
            continue
        ga, gb = groups[sc].get(sv), groups[dc].get(dv)
        if ga and gb and [(g.type, len(g.variables)) for g in ga] == [(g.type, len(g.variables)) for g in gb]:
            out += [("VariableGroupConnection", (sc, a.name), (dc, b.name)) for a, b in zip(ga, gb)]
            continue
        src, dst = comps[sc].itf.port(sv), comps[dc].itf.port(dv)
        out += [("VariableConnection", (sc, a.name), (dc, b.name)) for a, b in zip(src, dst)]
    return out, functions


def build_config(st, files: dict[str, str], stop: float | None = None) -> bytes:
    """OspSystemStructure.xml of a checked structure; ``files``: component -> FMU file name;
    ``stop``: the EndTime (default the scenario's stop)."""
    scen = st.scenario
    root = ET.Element("OspSystemStructure", xmlns=OSS_NS, version="0.1")
    ET.SubElement(root, "StartTime").text = _num(scen.start)
    ET.SubElement(root, "EndTime").text = _num(scen.stop if stop is None else stop)
    ET.SubElement(root, "BaseStepSize").text = _num(scen.step)
    ET.SubElement(root, "Algorithm").text = "fixedStep"
    _simulators(root, st, files)
    conns, functions = _connection_elements(st)
    if functions:
        fel = ET.SubElement(root, "Functions")
        for name, factor, offset in functions:
            ET.SubElement(fel, "LinearTransformation", name=name, factor=repr(factor), offset=repr(offset))
    if conns:
        cel = ET.SubElement(root, "Connections")
        for kind, a, b in conns:
            c = ET.SubElement(cel, kind)
            if kind == "SignalConnection":    # a <Variable simulator name/> and a <Signal function name/>
                for tag, owner, name in (a, b):
                    ET.SubElement(c, tag, {"simulator" if tag == "Variable" else "function": owner, "name": name})
                continue
            end = "VariableGroup" if kind == "VariableGroupConnection" else "Variable"
            for sim, name in (a, b):
                ET.SubElement(c, end, simulator=sim, name=name)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def export_osp(scenario: str | Path, out_dir: str | Path, *, swaps: dict[str, str] | None = None,
               overrides: dict[str, Any] | None = None, stop: float | None = None) -> Path:
    """Write ``scenario`` as an OSP configuration into folder ``out_dir``; returns the path of its
    OspSystemStructure.xml. Raises ``ScenarioError`` when the scenario does not check and
    :class:`OspExportError` when it cannot be expressed."""
    from orchestration.master.api import check_scenario

    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise OspExportError(f"export-osp {out_dir}: expected a folder to write into, but it is a file")
    from orchestration.errors import ScenarioError
    from orchestration.master.api import stop_problems

    st = check_scenario(scenario, overrides=overrides, swaps=swaps, stop=stop)
    problems = stop_problems(st, stop, later=True) if stop is not None else []
    if problems:
        raise ScenarioError(problems, str(scenario))
    files = fmu_file_names(st.components)   # the same file names as an SSP export
    written = [out_dir / CONFIG] + [out_dir / f"{cs.itf.model_name}{MD_SUFFIX}" for cs in st.components]
    inputs = [("the scenario", Path(scenario))] + [(f"the FMU of component {cs.name}", cs.fmu_path)
                                                   for cs in st.components]
    for target in written:
        same = same_file_problem(target, inputs, "export-osp: the export writes")
        if same:
            raise OspExportError(same)
    config = build_config(st, files, stop)        # before anything is written: a refusal leaves no half export
    out_dir.mkdir(parents=True, exist_ok=True)
    written_md = set()
    for cs in st.components:
        target = out_dir / files[cs.name]
        if not target.exists() or target.resolve() != cs.fmu_path.resolve():
            copy_file(cs.fmu_path, target)
        if cs.itf.model_name not in written_md:
            write_model_description(cs.itf, out_dir)
            written_md.add(cs.itf.model_name)
    path = out_dir / CONFIG
    write_bytes(path, config)
    return path


def main_export(scenario: str, out_dir: str, swaps=None, overrides=None, stop=None) -> Path:
    """CLI helper: export and print what was written (and what libcosim will run)."""
    p = export_osp(scenario, out_dir, swaps=swaps, overrides=overrides, stop=stop)
    n = len(list(p.parent.glob("*.fmu")))
    print(f"wrote {p} ({n} FMU{'s' if n != 1 else ''} and their OSP model descriptions beside it)")
    print("  libcosim runs it with its fixed-step algorithm: compare with `run SCENARIO --algorithm jacobi`")
    return p


__all__ = ["OspExportError", "build_config", "export_osp", "main_export"]
