"""OSP model descriptions (``<modelName>_OspModelDescription.xml``): typed variable groups.

The Open Simulation Platform's interface specification (OSP-IS) puts, beside an FMU, a file that
groups the FMU's variables into typed interfaces: a ``Force`` of three variables, a ``Torque``, a
``LinearVelocity``, or a ``LinearMechanicalPort`` holding a ``Force`` and a ``LinearVelocity``.
A configuration may then connect two groups instead of their variables one by one.

:func:`read_groups` reads the group tree of such a file (its element names are the group types,
namespaces ignored); :func:`find_group` looks a group up by name as libcosim does (a top-level
group first, then the nested ones); :func:`pair_groups` expands a group connection into pairs of
variables with the OSP-IS rules: the same group type on both sides, the same number of nested
groups and of variables, and equal units where both sides declare one.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

MD_SUFFIX = "_OspModelDescription.xml"


class OspModelDescriptionError(ValueError):
    """An OSP model description cannot be read (broken XML, no VariableGroups)."""


@dataclass
class Group:
    """One variable group: its type (the element's name), its name, its variables in order
    (reference, declared unit or ""), and its nested groups in order."""
    type: str
    name: str
    variables: list[tuple[str, str]] = field(default_factory=list)
    groups: list["Group"] = field(default_factory=list)


def local(tag: str) -> str:
    """An element's name without its namespace."""
    return tag.rsplit("}", 1)[-1]


def md_path(fmu: Path, model_name: str, config_dir: Path) -> Path | None:
    """The OSP model description of an FMU: beside the FMU, else beside the configuration
    (libcosim's two places); None when neither exists."""
    for folder in (fmu.parent, config_dir):
        p = folder / f"{model_name}{MD_SUFFIX}"
        if p.is_file():
            return p
    return None


def read_groups(path: Path) -> dict[str, Group]:
    """The top-level groups of an OSP model description, by name."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise OspModelDescriptionError(f"{path.name}: cannot be read as XML ({exc})") from None
    if local(root.tag) != "OspModelDescription":
        raise OspModelDescriptionError(f"{path.name}: expected the root element <OspModelDescription>, "
                                       f"got <{local(root.tag)}>")
    vg = next((el for el in root if local(el.tag) == "VariableGroups"), None)
    if vg is None:
        return {}
    out = {}
    for el in vg:
        g = _group(el)
        out[g.name] = g
    return out


def _group(el: ET.Element) -> Group:
    g = Group(local(el.tag), el.get("name", ""))
    for child in el:
        if local(child.tag) == "Variable":
            g.variables.append((child.get("ref", ""), child.get("unit", "")))
        else:
            g.groups.append(_group(child))
    return g


def find_group(groups: dict[str, Group], name: str) -> Group | None:
    """A group by name: a top-level one, else the first nested one of that name."""
    if name in groups:
        return groups[name]
    for g in groups.values():
        found = find_group({c.name: c for c in g.groups}, name)
        if found is not None:
            return found
    return None


def all_names(groups: dict[str, Group]) -> list[str]:
    """Every group's name, nested ones too (for "available: ..." in messages)."""
    out: list[str] = []
    for g in groups.values():
        out.append(g.name)
        out += all_names({c.name: c for c in g.groups})
    return out


def pair_groups(a: Group, b: Group, where: str, problems: list[str],
                units_a=None, units_b=None) -> list[tuple[str, str]]:
    """Pairs (variable of ``a``, variable of ``b``) of a group connection, nested groups first
    (libcosim's order), or [] with the reasons appended to ``problems``.

    ``units_a``/``units_b`` give a variable's unit where the group does not declare one (the
    FMU's), as a function of the variable's name."""
    if a.type != b.type:
        problems.append(f"{where}: group type mismatch: {a.name!r} is a {a.type}, {b.name!r} is a {b.type} "
                        f"(OSP-IS connects groups of the same type)")
        return []
    if len(a.groups) != len(b.groups):
        problems.append(f"{where}: {a.type} {a.name!r} has {len(a.groups)} nested groups, {b.name!r} has "
                        f"{len(b.groups)}: expected the same number")
        return []
    if len(a.variables) != len(b.variables):
        problems.append(f"{where}: {a.type} {a.name!r} has {len(a.variables)} variables, {b.name!r} has "
                        f"{len(b.variables)}: expected the same number")
        return []
    pairs: list[tuple[str, str]] = []
    for ga, gb in zip(a.groups, b.groups):
        pairs += pair_groups(ga, gb, where, problems, units_a, units_b)
    for (ra, ua), (rb, ub) in zip(a.variables, b.variables):
        ua = ua or (units_a(ra) if units_a else "")
        ub = ub or (units_b(rb) if units_b else "")
        if ua and ub and ua != ub:
            problems.append(f"{where}: unit mismatch in {a.type} {a.name!r}: {ra} [{ua}] -> {rb} [{ub}] "
                            f"(the master converts no units)")
            continue
        pairs.append((ra, rb))
    return pairs


# -- writing -----------------------------------------------------------------------------------
MD_NS = "https://open-simulation-platform.com/OspModelDescription/1.0.0"
#: OSP-IS group type of three elements of one unit, and the suffix its group's name gets when a
#: port of six elements splits into two groups (a wrench into a Force and a Torque).
TYPED = {"N": ("Force", "force"), "N.m": ("Torque", "torque"), "m/s": ("LinearVelocity", "linear"),
         "rad/s": ("AngularVelocity", "angular"), "m": ("LinearDisplacement", "position"),
         "rad": ("AngularDisplacement", "attitude")}


def port_groups(port: str, elements: list[tuple[str, str]]) -> list[Group]:
    """The OSP groups of one vector port (its elements as (name, unit)): three elements of one
    typed unit are that group (a Force of N ...), six elements are two such groups (a wrench:
    Force + Torque; a velocity: LinearVelocity + AngularVelocity; a pose: LinearDisplacement +
    AngularDisplacement), anything else one Generic group."""
    chunks = [elements[i:i + 3] for i in range(0, len(elements), 3)] if len(elements) in (3, 6) else []
    typed: list = []
    for chunk in chunks:
        units = {u for _, u in chunk}
        if len(units) != 1 or next(iter(units)) not in TYPED:
            typed = []
            break
        typed.append(TYPED[next(iter(units))])
    if not typed:
        return [Group("Generic", port, list(elements))]
    if len(typed) == 1:
        return [Group(typed[0][0], port, list(elements))]
    return [Group(t, f"{port}_{suffix}", list(chunk)) for (t, suffix), chunk in zip(typed, chunks)]


def interface_groups(itf) -> dict[str, list[Group]]:
    """Vector port name -> its groups, for every input and output vector port of an Interface."""
    out: dict[str, list[Group]] = {}
    for causality in ("input", "output"):
        for port in itf.port_names(causality):
            scal = itf.port(port)
            if scal is None or len(scal) < 2:
                continue
            out[port] = port_groups(port, [(v.name, v.unit) for v in scal])
    return out


def model_description_xml(itf) -> bytes:
    """An OSP model description of an FMU's Interface: its vector ports as typed groups."""
    root = ET.Element("OspModelDescription", xmlns=MD_NS, version="1.0")
    vg = ET.SubElement(root, "VariableGroups")
    for groups in interface_groups(itf).values():
        for g in groups:
            el = ET.SubElement(vg, g.type, name=g.name)
            for ref, unit in g.variables:
                ET.SubElement(el, "Variable", {"ref": ref, **({"unit": unit} if unit else {})})
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def write_model_description(itf, folder: Path) -> Path:
    """``folder/<modelName>_OspModelDescription.xml`` of an FMU's Interface."""
    p = Path(folder) / f"{itf.model_name}{MD_SUFFIX}"
    p.write_bytes(model_description_xml(itf))
    return p


__all__ = ["Group", "MD_SUFFIX", "interface_groups", "model_description_xml", "port_groups", "write_model_description", "OspModelDescriptionError", "find_group", "md_path", "pair_groups", "read_groups"]
