"""``export-fmu --write-scenario``: the original scenario with the subsystem replaced by its FMU.

The members' tables become one component (``fmu`` = the exported file, relative to the new
scenario); connections between members disappear (the container carries them out); a connection
that crosses the subsystem's boundary is rewired to the FMU's variable of the same name
(``ctrl.xi`` -> ``sub.ctrl.xi``), keeping its delay and initial value; recorded and plotted member
outputs are renamed likewise. ``--set`` values of the other components are written into their
tables, so the new scenario runs what the export saw. The comments of the original file are not
carried over (the file is rewritten from its data); a header says where it came from.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from orchestration.exchange.fmu_export.subsystem import Subsystem
from orchestration.files import write_text
from orchestration.master.scenario import names_a_file, read_toml, split_ref
from orchestration.master.toml_write import dump_toml
from orchestration.paths import PROJECT


def _rename(ref: str, members: set[str], name: str) -> str:
    parts = split_ref(ref)
    return f"{name}.{ref.strip()}" if parts and parts[0] in members else ref


def fmu_reference(fmu: Path, new_scenario: Path) -> str:
    """How the new scenario names the FMU: a path relative to its folder where the FMU is in it
    or in the project (the pair moves together), else its absolute path (a scenario may name an
    FMU anywhere: master/fmupath.py)."""
    fmu, folder = fmu.resolve(), new_scenario.resolve().parent
    if not any(r == fmu.parent or r in fmu.parents for r in (folder, PROJECT.resolve())):
        return str(fmu)
    return os.path.relpath(fmu, folder)


def _carry_paths(comps: dict[str, Any], old_dir: Path, new_dir: Path) -> None:
    """A relative ``fmu = "x.fmu"`` path of the original points at the same file from the new folder."""
    for table in comps.values():
        spec = table.get("fmu") if isinstance(table, dict) else None
        if isinstance(spec, str) and names_a_file(spec) and not Path(spec).is_absolute():
            table["fmu"] = os.path.relpath((old_dir / spec).resolve(), new_dir.resolve())


def rewired(data: dict[str, Any], sub: Subsystem, name: str, fmu_ref: str,
            overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """The scenario data with the subsystem replaced by component ``name`` (FMU ``fmu_ref``)."""
    members = set(sub.members)
    exposed = {e.name for e in sub.outputs}
    out = {k: v for k, v in data.items() if k not in ("components", "connections", "output")}
    comps = {k: v for k, v in data.get("components", {}).items() if k not in members}
    for key, value in (overrides or {}).items():
        parts = split_ref(key)
        if parts and parts[0] in comps:
            comps[parts[0]].setdefault("parameters", {})[parts[1]] = value
    comps[name] = {"fmu": fmu_ref}
    out["components"] = comps
    conns = []
    for c in data.get("connections", []):
        src, dst = split_ref(c["from"]), split_ref(c["to"])
        if src[0] in members and dst[0] in members:
            continue
        conns.append({**c, "from": _rename(c["from"], members, name), "to": _rename(c["to"], members, name)})
    out["connections"] = conns
    if "output" in data:
        output = dict(data["output"])
        for key in ("variables", "plot"):
            if key in output:
                output[key] = [_rename(r, members, name) for r in output[key]
                               if split_ref(r)[0] not in members or r.strip() in exposed
                               or any(e.startswith(r.strip() + "[") for e in exposed)]
        out["output"] = output
    return out


def write_scenario(sub: Subsystem, fmu: Path, new_scenario: Path, name: str,
                   overrides: dict[str, Any] | None = None) -> Path:
    """Write ``new_scenario`` (TOML): the original with the subsystem replaced by ``fmu``."""
    source = Path(sub.structure.scenario.source)
    problems: list[str] = []
    data = read_toml(source, problems)
    if data is None:
        raise ValueError(f"{source}: {problems[0] if problems else 'cannot be read'}")
    ref = fmu_reference(fmu, new_scenario)
    _carry_paths(data.get("components", {}), source.parent, new_scenario.parent)
    new = rewired(data, sub, name, ref, overrides)
    head = (f"# Written by `python -m orchestration export-fmu` from {source.name}: components "
            f"{', '.join(sub.members)}\n# are replaced by the subsystem FMU {Path(ref).name} "
            f"(component {name!r}); the connections among them are inside it.\n")
    new_scenario.parent.mkdir(parents=True, exist_ok=True)
    write_text(new_scenario, head + dump_toml(new))
    return new_scenario
