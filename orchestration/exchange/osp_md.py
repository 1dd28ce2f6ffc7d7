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


__all__ = ["Group", "MD_SUFFIX", "OspModelDescriptionError", "find_group", "md_path", "pair_groups", "read_groups"]
