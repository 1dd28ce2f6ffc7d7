"""What the master knows about a component before any of its code runs: its :class:`Interface`.

Read from the FMU's ``modelDescription.xml`` (FMI 2.0 or 3.0, parsed from the raw XML so that an
*absent* ``dependencies`` attribute, "depends on every input", and an *empty* one, "depends on no
input", stay different; FMPy's parser confused the two until 2026, FMPy #839), or built from a
Python block class for the no-FMI mode. The same :class:`Interface` drives ``check`` and both
execution modes, so they cannot disagree about names, units or feedthrough.
"""
from __future__ import annotations

import platform
import re
import sys
import xml.etree.ElementTree as ET
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, get_args

from orchestration.fmi.archive import ArchiveError, check_members
from orchestration.fmi.vartypes import NOT_EXCHANGED, machine_type

if TYPE_CHECKING:
    from components.core.block import Block

_INDEXED = re.compile(r"^(.*)\[([0-9]+)\]$")   # a vector element of FMI 2 / our blocks: x[3]
#: The FMI interface a component runs through (FMI 1.0 and 2.0 name them alike; FMI 3.0 too).
InterfaceKind = Literal["co-simulation", "model-exchange"]
CO_SIMULATION: InterfaceKind = "co-simulation"
MODEL_EXCHANGE: InterfaceKind = "model-exchange"
INTERFACES: tuple[InterfaceKind, ...] = get_args(InterfaceKind)


@dataclass
class Variable:
    name: str
    vr: int
    causality: str          # parameter, calculatedParameter, input, output, local, independent, structuralParameter
    variability: str        # constant, fixed, tunable, discrete, continuous
    type: str               # Real, Integer, Boolean, String, Enumeration (FMI 3: Float64 -> Real, ...)
    unit: str = ""
    start: Any = None
    description: str = ""
    initial: str = ""
    array: bool = False     # an FMI 3 array (<Dimension>) as the model description declares it (see fmi/arrays.py)
    fmi_type: str = ""      # the type as the FMU names it: FMI 2 Real, Integer, ...; FMI 3 Float64, Int16, ...
    declared_type: str = "" # the TypeDefinitions entry it refers to (an Enumeration's items are there)
    min: Any = None         # declared min/max (numbers), None where not declared
    max: Any = None
    dims: tuple[str, ...] = ()   # FMI 3 <Dimension>s: a size ("3") or the structural parameter giving it
    # An element of a sized array (fmi/arrays.py): its array's name, its row-major index, the array's shape.
    parent: str = ""
    elem: int = -1
    shape: tuple[int, ...] = ()

    @property
    def machine_type(self) -> str:
        """What the variable holds, by its FMI 3 name (FMI 2 Real -> Float64, Integer -> Int32)."""
        return machine_type(self.fmi_type or self.type)


@dataclass
class Interface:
    """The interface of one model (FMU or Python block)."""

    model_name: str
    fmi_version: str                     # "2.0", "3.0", "1.0" or "python"
    source: str                          # FMU path or "module:Class"
    variables: dict[str, Variable] = field(default_factory=dict)
    output_deps: dict[str, tuple[str, ...] | None] = field(default_factory=dict)
    model_identifier: str = ""
    guid: str = ""
    co_simulation: bool = True
    model_exchange: bool = False
    me_model_identifier: str = ""        # the <ModelExchange> element's (model_identifier is <CoSimulation>'s)
    can_get_set_state: bool = False
    provides_directional_derivative: bool = False   # co-simulation: fmi2/fmi3GetDirectionalDerivative works
    can_handle_variable_step: bool = True
    binaries: tuple[str, ...] = ()
    description: str = ""
    generation_tool: str = ""
    unsupported: list[str] = field(default_factory=list)   # reasons the master cannot run it
    enumerations: dict[str, dict[str, int]] = field(default_factory=dict)   # type name -> item -> value
    arrays: dict[str, list[str]] = field(default_factory=dict)   # sized array -> its element names (fmi/arrays.py)
    # <LogCategories>: (name, description) of each category the FMU can log (fmi/logs.py)
    log_categories: tuple[tuple[str, str], ...] = ()

    def items(self, v: Variable) -> dict[str, int] | None:
        """An Enumeration variable's items (name -> value), None for any other type."""
        return self.enumerations.get(v.declared_type, {}) if v.machine_type == "Enumeration" else None

    # reasons one interface cannot run ("co-simulation" / "model-exchange" -> reasons)
    interface_problems: dict[str, list[str]] = field(default_factory=dict)

    @property
    def interfaces(self) -> tuple[InterfaceKind, ...]:
        """The FMI interfaces the FMU offers, co-simulation first (the default of a slot)."""
        return tuple(name for name, offered in ((CO_SIMULATION, self.co_simulation),
                                                (MODEL_EXCHANGE, self.model_exchange)) if offered)

    def problems(self, interface: str | None = None) -> list[str]:
        """Why the master cannot run this FMU through ``interface`` (default: the one a slot
        uses when the scenario names none, co-simulation where offered)."""
        if interface is None:
            interface = self.interfaces[0] if self.interfaces else ""
        return self.unsupported + self.interface_problems.get(interface, [])

    # -- names ---------------------------------------------------------------------------------
    def of(self, causality: str) -> list[Variable]:
        return [v for v in self.variables.values() if v.causality == causality]

    def port(self, name: str) -> list[Variable] | None:
        """Scalars of ``name``: the scalar itself, one element ``x[3]`` / ``A[1,2]``, or a vector
        or array ``x`` -> ``x[1]..x[n]`` in index order (row-major). None if there is no such variable."""
        if name in self.variables:
            return [self.variables[name]]
        if name in self.arrays:
            return [self.variables[e] for e in self.arrays[name]]
        elems = []
        for v in self.variables.values():
            m = _INDEXED.match(v.name)
            if m and m.group(1) == name:
                elems.append((int(m.group(2)), v))
        if not elems:
            return None
        elems.sort(key=lambda e: e[0])
        return [v for _, v in elems]

    def port_names(self, causality: str) -> list[str]:
        """Port-level names (vectors collapsed to ``x``) of one causality, in declaration order."""
        out: list[str] = []
        for v in self.variables.values():
            if v.causality != causality:
                continue
            m = _INDEXED.match(v.name)
            n = v.parent or (m.group(1) if m else v.name)
            if n not in out:
                out.append(n)
        return out


def current_platform() -> str:
    """The FMI 2.0 platform folder name of this machine (binaries/<platform>)."""
    bits = "64" if sys.maxsize > 2**32 else "32"
    system = platform.system()
    return {"Linux": f"linux{bits}", "Windows": f"win{bits}", "Darwin": f"darwin{bits}"}.get(system, system.lower())


def current_platform_fmi3() -> str:
    arch = {"x86_64": "x86_64", "AMD64": "x86_64", "aarch64": "aarch64", "arm64": "aarch64"}.get(platform.machine(), platform.machine())
    system = {"Linux": "linux", "Windows": "windows", "Darwin": "darwin"}.get(platform.system(), platform.system().lower())
    return f"{arch}-{system}"


class DescribeError(ValueError):
    """The FMU cannot be read (not a zip, no modelDescription.xml, broken XML)."""


def read_fmu(path: str | Path) -> Interface:
    """Interface of an FMU file, from its modelDescription.xml only (no code is loaded)."""
    path = Path(path)
    if path.is_dir():
        raise DescribeError(f"{path.name}: a folder, not an FMU file (expected a .fmu zip archive)")
    try:
        with zipfile.ZipFile(path) as z:
            names = z.namelist()
            try:
                # Refuse an archive that would write outside its extraction folder before anything
                # else, so `check` reports it and the run never starts (zip slip).
                check_members(z, path.name)
            except ArchiveError as exc:
                raise DescribeError(str(exc)) from None
            try:
                xml = z.read("modelDescription.xml")
            except KeyError:
                raise DescribeError(f"{path.name}: not an FMU (no modelDescription.xml in the archive)") from None
            except (zipfile.BadZipFile, zlib.error, EOFError) as exc:   # the archive opens, this member does not
                raise DescribeError(f"{path.name}: the archive's member 'modelDescription.xml' is corrupt ({exc})") from None
    except zipfile.BadZipFile:
        raise DescribeError(f"{path.name}: not an FMU (not a zip archive)") from None
    except OSError as exc:
        raise DescribeError(f"{path.name}: cannot be read ({exc.strerror or exc})") from None
    try:
        root = ET.fromstring(xml)
    except (ET.ParseError, LookupError, ValueError) as exc:   # also an unknown or multi-byte declared encoding
        raise DescribeError(f"{path.name}: broken modelDescription.xml ({exc})") from None
    binaries = tuple(sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2 and n.split("/")[1]}))
    version = root.get("fmiVersion", "")
    if version.startswith("3"):
        itf = _parse_fmi3(root, str(path))
    elif version.startswith("2"):
        itf = _parse_fmi2(root, str(path))
    elif version.startswith("1"):
        itf = _parse_fmi1(root, str(path))
    else:
        itf = Interface(root.get("modelName", path.stem), version or "?", str(path))
        itf.unsupported.append(f"FMI {version or '(no fmiVersion)'} is not supported: this master runs FMI 1.0 "
                               f"(co-simulation), 2.0 and 3.0 FMUs")
        return itf
    itf.binaries = binaries
    _check_runnable(itf, names)
    return itf


def _library_suffix() -> str:
    return {"Windows": ".dll", "Darwin": ".dylib"}.get(platform.system(), ".so")


def _check_runnable(itf: Interface, names: list[str] | None = None) -> None:
    if not itf.co_simulation and not itf.model_exchange and not itf.unsupported:
        itf.unsupported.append("neither co-simulation nor model exchange: the FMU offers no interface this master runs")
    plat = current_platform_fmi3() if itf.fmi_version.startswith("3") else current_platform()
    for interface, identifier in ((CO_SIMULATION, itf.model_identifier), (MODEL_EXCHANGE, itf.me_model_identifier)):
        if interface not in itf.interfaces:
            continue
        # Both interfaces usually share one library; a problem is kept per interface, and the
        # structure reports the one of the interface a slot uses.
        reasons = itf.interface_problems.setdefault(interface, [])
        if plat not in itf.binaries:
            have = ", ".join(itf.binaries) or "none"
            reasons.append(f"no binary for this platform ({plat}); binaries in the FMU: {have}")
        elif names is not None and identifier:
            lib = f"binaries/{plat}/{identifier}{_library_suffix()}"
            if lib not in names:
                found = ", ".join(n for n in names if n.startswith(f"binaries/{plat}/") and not n.endswith("/")) or "nothing"
                reasons.append(f"no {lib} for modelIdentifier {identifier!r} (found: {found})")
    for v in itf.variables.values():
        # Arrays and structural parameters are sized and set by the structure (fmi/arrays.py).
        if v.machine_type == "Clock" and not (v.array and v.causality == "local"):
            itf.unsupported.append(f"variable {v.name!r} is a Clock: {NOT_EXCHANGED['Clock']}")


def _units(root: ET.Element) -> dict[str, str]:
    """Type name -> unit from TypeDefinitions (FMI 2 SimpleType/Real, FMI 3 Float64Type)."""
    out = {}
    td = root.find("TypeDefinitions")
    if td is not None:
        for st in td:
            unit = None
            real = st.find("Real")
            if real is not None:
                unit = real.get("unit")
            elif st.tag.startswith("Float"):
                unit = st.get("unit")
            if unit:
                out[st.get("name")] = unit
    return out


def _enumerations(root: ET.Element) -> dict[str, dict[str, int]]:
    """Enumeration type name -> item name -> value (FMI 2 SimpleType/Enumeration, FMI 3 EnumerationType)."""
    out: dict[str, dict[str, int]] = {}
    td = root.find("TypeDefinitions")
    for st in (td if td is not None else []):
        body = st.find("Enumeration") if st.tag == "SimpleType" else st if st.tag == "EnumerationType" else None
        if body is None:
            continue
        items = {}
        for it in body.findall("Item"):
            try:
                items[it.get("name", "")] = int(it.get("value", ""))
            except ValueError:
                continue   # a broken item is left out; a value given for it is then refused by name
        out[st.get("name", "")] = items
    return out


def _bound(text: str | None, tname: str) -> Any:
    """A declared min or max as a number (None where absent, unreadable or not numeric)."""
    if text is None or tname not in ("Real", "Integer"):
        return None
    return _num(text, tname)


def _header(root: ET.Element, source: str, version: str, guid_attr: str, state_attr: str) -> Interface:
    """The model-level attributes both FMI versions share (they differ only in two names)."""
    cs = root.find("CoSimulation")
    itf = Interface(root.get("modelName", ""), root.get("fmiVersion", version), source,
                    guid=root.get(guid_attr, ""), description=root.get("description", ""),
                    generation_tool=root.get("generationTool", ""))
    me = root.find("ModelExchange")
    itf.co_simulation = cs is not None
    itf.model_exchange = me is not None
    if me is not None:
        itf.me_model_identifier = me.get("modelIdentifier", "")
    if cs is not None:
        itf.model_identifier = cs.get("modelIdentifier", "")
        itf.can_get_set_state = cs.get(state_attr, "false") == "true"
        itf.provides_directional_derivative = "true" in (cs.get("providesDirectionalDerivative"),
                                                         cs.get("providesDirectionalDerivatives"))
        itf.can_handle_variable_step = cs.get("canHandleVariableCommunicationStepSize", "false") == "true"
    itf.log_categories = tuple((c.get("name", ""), c.get("description", "")) for c in root.findall("LogCategories/Category")
                               if c.get("name"))
    return itf


def _parse_fmi2(root: ET.Element, source: str) -> Interface:
    itf = _header(root, source, "2.0", "guid", "canGetAndSetFMUstate")
    types = _units(root)
    itf.enumerations = _enumerations(root)
    ordered: list[Variable] = []
    mv = root.find("ModelVariables")
    for sv in (mv if mv is not None else []):
        child = next(iter(sv), None)
        tname = child.tag if child is not None else "Real"
        unit = (child.get("unit") if child is not None else None) or types.get(child.get("declaredType", "") if child is not None else "", "")
        start = child.get("start") if child is not None else None
        attr = child.get if child is not None else (lambda key, default=None: default)
        v = Variable(sv.get("name"), int(sv.get("valueReference", "0")), sv.get("causality", "local"),
                     sv.get("variability", "continuous"), tname, unit or "", _num(start, tname),
                     sv.get("description", ""), sv.get("initial", ""), fmi_type=tname,
                     declared_type=attr("declaredType", ""), min=_bound(attr("min"), tname), max=_bound(attr("max"), tname))
        ordered.append(v)
        itf.variables[v.name] = v
    outs = root.find("ModelStructure/Outputs")
    _output_deps(itf, outs if outs is not None else [], "index", {i + 1: v.name for i, v in enumerate(ordered)})
    return itf


def _output_deps(itf: Interface, outputs, key: str, names: dict[int, str]) -> None:
    """``itf.output_deps`` from the ModelStructure's output elements: the inputs each output
    depends on directly, None when the FMU does not say (an output not listed, or listed without
    ``dependencies``). ``key`` is the attribute naming an output and its dependencies (FMI 2: the
    1-based ``index`` into ModelVariables; FMI 3: the ``valueReference``), ``names`` maps it to
    the variable's name."""
    listed = set()
    for u in outputs:
        name = names.get(int(u.get(key)))
        if name is None:
            continue
        listed.add(name)
        deps = u.get("dependencies")
        if deps is None:
            itf.output_deps[name] = None
        else:
            found = [names.get(int(d)) for d in deps.split()]
            itf.output_deps[name] = tuple(n for n in found if n is not None and itf.variables[n].causality == "input")
    for v in itf.variables.values():
        if v.causality == "output" and v.name not in listed:
            itf.output_deps[v.name] = None


#: FMI 1.0 causality and variability -> FMI 2.0's (a parameter is an internal variable of
#: variability "parameter" in FMI 1.0; "none" is FMI 1.0's name for a variable nobody exchanges).
_FMI1_CAUSALITY = {"input": "input", "output": "output", "internal": "local", "none": "local"}


def _parse_fmi1(root: ET.Element, source: str) -> Interface:
    """An FMI 1.0 model description. Only co-simulation (``<Implementation>``) is run; FMI 1.0
    declares no output dependencies, so every output depends on every input (``output_deps``
    None) unless the scenario says otherwise (``feedthrough``)."""
    itf = Interface(root.get("modelName", ""), root.get("fmiVersion", "1.0"), source, guid=root.get("guid", ""),
                    description=root.get("description", ""), generation_tool=root.get("generationTool", ""),
                    model_identifier=root.get("modelIdentifier", ""))
    impl = root.find("Implementation")
    cs = None if impl is None else next((e for e in impl if e.tag.startswith("CoSimulation")), None)
    itf.co_simulation, itf.model_exchange = impl is not None, False
    if impl is None:
        itf.unsupported.append("an FMI 1.0 model-exchange FMU: this master runs FMI 1.0 co-simulation FMUs only")
    elif impl.find("CoSimulation_Tool") is not None:
        itf.unsupported.append("an FMI 1.0 tool-coupling FMU (CoSimulation_Tool) needs its tool: not supported")
    caps = cs.find("Capabilities") if cs is not None else None
    itf.can_handle_variable_step = caps is not None and caps.get("canHandleVariableCommunicationStepSize") == "true"
    types: dict[str, str] = {}
    for t in root.findall("TypeDefinitions/Type"):
        real = t.find("RealType")
        if real is not None and real.get("unit"):
            types[t.get("name", "")] = real.get("unit")
    for sv in root.findall("ModelVariables/ScalarVariable"):
        child = next(iter(sv), None)
        tname = child.tag if child is not None else "Real"
        attr = child.get if child is not None else (lambda key, default=None: default)
        variability = sv.get("variability", "continuous")
        causality = _FMI1_CAUSALITY.get(sv.get("causality", "internal"), "local")
        if variability == "parameter" and causality == "local":
            causality, variability = "parameter", "fixed"
        unit = attr("unit") or types.get(attr("declaredType", ""), "")
        v = Variable(sv.get("name"), int(sv.get("valueReference", "0")), causality, variability, tname, unit or "",
                     _num(attr("start"), tname), sv.get("description", ""), fmi_type=tname,
                     declared_type=attr("declaredType", ""), min=_bound(attr("min"), tname),
                     max=_bound(attr("max"), tname))
        itf.variables[v.name] = v
        if causality == "output":
            itf.output_deps[v.name] = None
    return itf


_FMI3_TYPES = {"Float64": "Real", "Float32": "Real", "Int32": "Integer", "Int64": "Integer", "Int8": "Integer",
               "Int16": "Integer", "UInt8": "Integer", "UInt16": "Integer", "UInt32": "Integer", "UInt64": "Integer",
               "Boolean": "Boolean", "String": "String", "Binary": "Binary", "Enumeration": "Enumeration",
               "Clock": "Clock"}


def _parse_fmi3(root: ET.Element, source: str) -> Interface:
    itf = _header(root, source, "3.0", "instantiationToken", "canGetAndSetFMUState")
    types = _units(root)
    itf.enumerations = _enumerations(root)
    by_vr: dict[int, str] = {}
    mv = root.find("ModelVariables")
    for el in (mv if mv is not None else []):
        tname = _FMI3_TYPES.get(el.tag, el.tag)
        unit = el.get("unit") or types.get(el.get("declaredType", ""), "")
        start = el.get("start")
        if start is None and el.find("Start") is not None:   # FMI 3 String and Binary: <Start value=".."/>
            start = el.find("Start").get("value")
        dims = tuple(d.get("start") or _name_of_vr(mv, d.get("valueReference")) for d in el.findall("Dimension"))
        v = Variable(el.get("name"), int(el.get("valueReference", "0")), el.get("causality", "local"),
                     el.get("variability", "continuous" if tname == "Real" else "discrete"), tname, unit or "",
                     _nums(start, tname) if dims else _num(start, tname), el.get("description", ""), el.get("initial", ""),
                     array=bool(dims), fmi_type=el.tag, declared_type=el.get("declaredType", ""),
                     min=_bound(el.get("min"), tname), max=_bound(el.get("max"), tname), dims=dims)
        itf.variables[v.name] = v
        by_vr[v.vr] = v.name
    _output_deps(itf, root.findall("ModelStructure/Output"), "valueReference", by_vr)
    return itf


def _name_of_vr(mv: ET.Element, vr: str | None) -> str:
    """The name of the variable with value reference ``vr`` (a Dimension's structural parameter)."""
    for el in mv:
        if el.get("valueReference") == vr:
            return el.get("name", "?")
    return f"vr {vr}"


def _nums(text: str | None, tname: str) -> list[Any] | None:
    """An array's start values (blank-separated, row-major), None where absent or unreadable."""
    if text is None or tname in ("String", "Binary"):
        return None
    values = [_num(t, tname) for t in text.split()]
    return None if not values or any(x is None for x in values) else values


def _num(text: str | None, tname: str) -> Any:
    if text is None:
        return None
    try:
        if tname == "Real":
            return float(text.split()[0])
        if tname == "Integer" or tname == "Enumeration":
            return int(text.split()[0])
        if tname == "Boolean":
            return text.strip() in ("true", "1")
    except (ValueError, IndexError):
        return None
    return text


def from_block(block_cls: type[Block], source: str = "") -> Interface:
    """Interface of a Python block class, laid out exactly as its generated FMU would be."""
    from components.core.block import param_specs

    itf = Interface(source.split(":")[-1] or block_cls.__name__, "python", source or block_cls.__name__,
                    can_get_set_state=True, description=getattr(block_cls, "DESCRIPTION", ""))
    specs = param_specs(block_cls.Params)
    vr = 0

    def add_params(strings: bool) -> None:
        nonlocal vr
        for s in specs:
            if (s.kind == "string") != strings:
                continue
            tname = {"real": "Real", "integer": "Integer", "boolean": "Boolean", "string": "String"}[s.kind]
            defaults = list(s.default) if s.size else [s.default]
            for name, d in zip(s.scalar_names(), defaults):
                itf.variables[name] = Variable(name, vr, "parameter", "tunable" if s.tunable else "fixed", tname,
                                               s.unit if tname == "Real" else "", d, s.description)
                vr += 1

    add_params(False)
    for causality, ports in (("input", block_cls.INPUTS), ("output", block_cls.OUTPUTS)):
        for p in ports:
            for name, unit, start in zip(p.scalar_names(), p.units(), p.starts()):
                itf.variables[name] = Variable(name, vr, causality, "continuous", "Real", unit,
                                               start if causality == "input" else None, p.description)
                vr += 1
    add_params(True)     # String parameters last, as the faces register them
    in_scalars = {p.name: p.scalar_names() for p in block_cls.INPUTS}
    for p in block_cls.OUTPUTS:
        deps = tuple(s for port in (p.depends_on or ()) for s in in_scalars[port])
        for name in p.scalar_names():
            itf.output_deps[name] = deps
    return itf
