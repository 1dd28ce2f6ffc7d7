"""``export-fmu``, the build: a planned :class:`~orchestration.exchange.fmu_export.subsystem.Subsystem` -> one FMU.

The FMU is FMPy's Container FMU (``fmpy.container_fmu``, FMPy 0.3.32): a native library, shipped in
FMPy's wheel for Linux, Windows and macOS, that loads the member FMUs from its ``resources/`` and
runs them from ``resources/container.json``. What one of its steps does is in docs/exchange.md
("A subsystem as one FMU"). This module writes the three things the container reads:

- ``modelDescription.xml`` (FMI 2.0 or 3.0), written here rather than by FMPy so that each output
  carries an explicit ``dependencies`` list (empty where it depends on no input) and every unit
  used is defined (copied from the members' ``UnitDefinitions``);
- ``resources/container.json``: the members, the inner connections, and one entry per container
  variable mapping it onto a member's variable; value reference k of the container is entry k - 1
  (0 is time). The baked-in values (parameters, fixed inputs) are entries after the declared
  ones, each with a ``start`` the container sets right after instantiating its members;
- ``resources/<member>/``: each member FMU, extracted (safely, orchestration/fmi/archive.py).
"""
from __future__ import annotations

import json
import math
import re
import shutil
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from orchestration.exchange.fmu_export.subsystem import Exposed, Subsystem
from orchestration.files import replacing
from orchestration.fmi.archive import safe_extract
from orchestration.fmi.describe import Variable

#: The container's library per platform: FMPy's folder, FMI 2 platform, FMI 3 platform tuple.
_PLATFORMS = (
    ("x86_64-linux", "linux64", "container_fmu.so"),
    ("x86_64-windows", "win64", "container_fmu.dll"),
    ("x86_64-darwin", "darwin64", "container_fmu.dylib"),
    ("aarch64-darwin", "darwin64", "container_fmu.dylib"),
)
#: FMPy's name of a container variable's type, by our machine type.
_CONTAINER_TYPE = {"Float64": "Float64", "Float32": "Float32", "Int32": "Int32", "Enumeration": "Int32",
                   "Boolean": "Boolean", "String": "String", "Int8": "Int8", "UInt8": "UInt8", "Int16": "Int16",
                   "UInt16": "UInt16", "UInt32": "UInt32", "Int64": "Int64", "UInt64": "UInt64"}


class ExportBuildError(RuntimeError):
    """The FMU could not be written (a member archive, FMPy's container library)."""


def _literal(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf" if value < 0 else "nan")
    return str(value)


#: The oldest FMPy whose Container FMU runs what this module writes (pyproject.toml's bound). FMPy
#: 0.3.28 is the first with ``fmpy.container_fmu`` (0.3.27 has only the older ``fmpy.fmucontainer``),
#: but the container library of 0.3.28 to 0.3.31 fails doStep once the container has inputs and
#: cannot instantiate an FMI 3.0 member (tests/exchange/test_subsystem.py, run with each of them).
CONTAINER_FMPY = "0.3.32"


def _release(version: str) -> tuple[int, ...]:
    """"0.3.32" -> (0, 3, 32); a suffix such as ".dev1" or "rc1" is ignored."""
    return tuple(int(part) for part in re.findall(r"[0-9]+", version)[:3])


def _container_library_dir() -> Path:
    import fmpy

    installed = getattr(fmpy, "__version__", "0")
    if _release(installed) < _release(CONTAINER_FMPY):
        raise ExportBuildError(f"FMPy's Container FMU: expected FMPy >= {CONTAINER_FMPY} (the container library "
                               f"of older releases fails with inputs and with FMI 3.0 members), got FMPy {installed}; "
                               f"upgrade FMPy or use --container master")
    try:
        import fmpy.container_fmu as cf
    except ImportError as exc:
        raise ExportBuildError(f"FMPy's Container FMU (fmpy.container_fmu) is not installed: {exc}") from None
    return Path(cf.__file__).parent / "binaries"


def _container_version() -> str:
    import fmpy.container_fmu as cf
    return cf.__version__


def _member_platforms(sub: Subsystem) -> list[tuple[str, str, str]]:
    """The container platforms every member has a binary for (a member without it cannot load)."""
    out = []
    for row in _PLATFORMS:
        tuple_, fmi2 = row[0], row[1]
        if all((fmi2 if sub.component(m).itf.fmi_version.startswith("2") else tuple_) in sub.component(m).itf.binaries
               for m in sub.members):
            out.append(row)
    return out


class Layout:
    """Value references: 0 time (the container's), then inputs, outputs and parameters, then the
    hidden baked values."""

    def __init__(self, sub: Subsystem) -> None:
        self.declared: list[Exposed] = sub.inputs + sub.outputs + sub.parameters
        self.vr = {e.name: k + 1 for k, e in enumerate(self.declared)}

    def config_variables(self, sub: Subsystem, index: dict[str, int]) -> list[dict[str, Any]]:
        out = []
        for e in self.declared:
            entry = _mapping(index[e.member], e.var)
            if e.causality != "output" and e.start is not None:
                entry["start"] = [_literal(e.start)]
            out.append(entry)
        for member, var, value in sub.baked:
            entry = _mapping(index[member], var)
            entry["start"] = [_literal(value)]
            out.append(entry)
        return out


def _mapping(component: int, var: Variable) -> dict[str, Any]:
    return {"variableType": _CONTAINER_TYPE[var.machine_type],
            "mappings": [[component, var.vr]]}


def _configuration(sub: Subsystem, layout: Layout, token: str) -> dict[str, Any]:
    index = {m: i for i, m in enumerate(sub.members)}
    components = []
    for m in sub.members:
        itf = sub.component(m).itf
        components.append({"fmiMajorVersion": itf.fmi_version[0], "name": m, "instantiationToken": itf.guid,
                           "modelIdentifier": itf.model_identifier, "path": m})
    connections = [{"variableType": "Float64", "srcComponent": index[k.src], "dstComponent": index[k.dst],
                    "srcValueReferences": [k.src_var.vr], "dstValueReferences": [k.dst_var.vr], "size": 1}
                   for k in sub.links]
    return {"containerVersion": _container_version(), "instantiationToken": token, "fixedStepSize": sub.step,
            "parallelDoStep": False, "components": components, "variables": layout.config_variables(sub, index),
            "connections": connections}


def _member_units(sub: Subsystem) -> list[ET.Element]:
    """Every <Unit> the members define, once by name (the first definition wins)."""
    units: dict[str, ET.Element] = {}
    for m in sub.members:
        path = sub.component(m).fmu_path
        with zipfile.ZipFile(path) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
        for u in root.findall("UnitDefinitions/Unit"):
            units.setdefault(u.get("name", ""), u)
    return list(units.values())


def _needs_execution_tool(sub: Subsystem) -> bool:
    for m in sub.members:
        with zipfile.ZipFile(sub.component(m).fmu_path) as z:
            cs = ET.fromstring(z.read("modelDescription.xml")).find("CoSimulation")
        if cs is not None and cs.get("needsExecutionTool") == "true":
            return True
    return False


def _header(sub: Subsystem, name: str, fmi: int, token: str, identifier: str) -> ET.Element:
    master = sub.container == "master"
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": f"{fmi}.0", "modelName": name,
        ("guid" if fmi == 2 else "instantiationToken"): token,
        "description": f"Subsystem {', '.join(sub.members)} of {Path(sub.structure.scenario.source).name}, "
                       + ("run by marine-fmu's master in a PythonFMU FMU" if master else "in FMPy's Container FMU"),
        "generationTool": "marine-fmu export-fmu " + ("--container master (PythonFMU)" if master else
                                                       f"(FMPy container_fmu {_container_version()})"),
        "generationDateAndTime": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "variableNamingConvention": "structured"})
    cs = {"modelIdentifier": identifier, "canHandleVariableCommunicationStepSize": "false",
          "canGetAndSetFMUstate": "false", "canBeInstantiatedOnlyOncePerProcess": "false"}
    if master or _needs_execution_tool(sub):
        cs["needsExecutionTool"] = "true"
    if fmi == 3:
        cs["fixedInternalStepSize"] = repr(sub.step)
    ET.SubElement(root, "CoSimulation", cs)
    units = _member_units(sub)
    if units:
        ET.SubElement(root, "UnitDefinitions").extend(units)
    scen = sub.structure.scenario
    ET.SubElement(root, "DefaultExperiment", {"startTime": repr(scen.start), "stopTime": repr(scen.stop),
                                              "stepSize": repr(sub.step)})
    return root


def _variability(e: Exposed, master: bool) -> str:
    if e.causality == "parameter" and master:
        return "fixed"   # the inner master takes parameters when it starts, at exitInitializationMode
    if e.causality == "parameter":
        return e.var.variability if e.var.variability in ("fixed", "tunable") else "fixed"
    return e.var.variability if e.var.variability in ("continuous", "discrete") else "continuous"


def model_description(sub: Subsystem, name: str, fmi: int, token: str, identifier: str = "container_fmu") -> bytes:
    """The subsystem FMU's modelDescription.xml (FMI 2.0 or 3.0), for either kind of container."""
    layout = Layout(sub)
    root = _header(sub, name, fmi, token, identifier)
    mv = ET.SubElement(root, "ModelVariables")
    if fmi == 3:
        # FMI 3 requires the independent variable; FMI 2 makes it optional, and FMI Library (libcosim)
        # wrongly asks a start value of an FMI 2 one, so it is left out there.
        ET.SubElement(mv, "Float64", name="time", valueReference="0", causality="independent",
                      variability="continuous", description="simulation time", unit="s")
    for e in layout.declared:
        attrs = {"name": e.name, "valueReference": str(layout.vr[e.name]), "causality": e.causality,
                 "variability": _variability(e, sub.container == "master")}
        if e.var.description:
            attrs["description"] = e.var.description
        typed = {"unit": e.var.unit} if e.var.unit else {}
        if e.causality != "output":
            typed["start"] = _literal(float(e.start))
        if fmi == 2:
            sv = ET.SubElement(mv, "ScalarVariable", attrs)
            ET.SubElement(sv, "Real", typed)
        else:
            ET.SubElement(mv, "Float64", {**attrs, **typed})
    _model_structure(root, layout, fmi)
    if fmi == 3:
        _ensure_second_unit(root)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _ensure_second_unit(root: ET.Element) -> None:
    """FMI 3's ``time`` is in seconds: define "s" if no member did."""
    units = root.find("UnitDefinitions")
    if units is None:
        units = ET.Element("UnitDefinitions")
        root.insert(list(root).index(root.find("DefaultExperiment")), units)
    if not any(u.get("name") == "s" for u in units):
        ET.SubElement(ET.SubElement(units, "Unit", name="s"), "BaseUnit", s="1")


def _model_structure(root: ET.Element, layout: Layout, fmi: int) -> None:
    outputs = [e for e in layout.declared if e.causality == "output"]
    ms = ET.SubElement(root, "ModelStructure")
    if fmi == 2:
        # FMI 2: an <Unknown>'s index and dependencies are 1-based positions in ModelVariables,
        # which lists value references 1, 2, ... in order: position k is value reference k.
        for tag in ("Outputs", "InitialUnknowns"):
            section = ET.SubElement(ms, tag)
            for e in outputs:
                ET.SubElement(section, "Unknown", index=str(layout.vr[e.name]),
                              dependencies=" ".join(str(layout.vr[d]) for d in e.deps or ()))
        return
    for tag in ("Output", "InitialUnknown"):
        for e in outputs:
            ET.SubElement(ms, tag, valueReference=str(layout.vr[e.name]),
                          dependencies=" ".join(str(layout.vr[d]) for d in e.deps or ()))


def build(sub: Subsystem, out: str | Path, fmi: int = 2, name: str | None = None) -> Path:
    """Write the subsystem FMU to ``out``; returns its path."""
    out = Path(out)
    name = name or out.stem
    if fmi not in (2, 3):
        raise ValueError(f"--fmi: expected 2 or 3, got {fmi!r}")
    binaries = _container_library_dir()
    platforms = _member_platforms(sub)
    if not platforms:
        raise ExportBuildError("the members have no platform in common with FMPy's container library "
                               f"({', '.join(p[0] for p in _PLATFORMS)})")
    token = "{" + str(uuid.uuid4()) + "}"
    with tempfile.TemporaryDirectory(prefix="export-fmu-") as tmp:
        root = Path(tmp) / "fmu"
        (root / "resources").mkdir(parents=True)
        for m in sub.members:
            safe_extract(sub.component(m).fmu_path, root / "resources" / m)
        (root / "modelDescription.xml").write_bytes(model_description(sub, name, fmi, token))
        config = _configuration(sub, Layout(sub), token)
        (root / "resources" / "container.json").write_text(json.dumps(config, indent=2), encoding="utf-8")
        for folder, fmi2_platform, library in platforms:
            dest = root / "binaries" / (fmi2_platform if fmi == 2 else folder)
            if (dest / library).exists():
                continue   # FMI 2 has one darwin64 folder for both Mac processors: the first one's library
            dest.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(binaries / folder / library, dest / library)
        write_archive(root, out)
    return out


def write_archive(root: Path, out: Path) -> None:
    """Zip folder ``root`` into ``out``, replacing it only once the archive is complete."""
    out.parent.mkdir(parents=True, exist_ok=True)
    with replacing(out) as tmp_out, zipfile.ZipFile(tmp_out, "w", zipfile.ZIP_DEFLATED) as z:
        for p in sorted(root.rglob("*")):
            if p.is_file():
                z.write(p, p.relative_to(root).as_posix())
