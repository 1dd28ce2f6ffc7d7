"""``python -m orchestration export-fmu``: check, plan, build, and optionally rewrite the scenario.

Every problem (the scenario's own, what the container cannot express, the names given on the
command line, where the new scenario would look for the FMU) is reported together before
anything is built.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from orchestration.exchange.fmu_export.subsystem import ExportError, Subsystem, plan
from orchestration.exchange.fmu_export.subsystem_build import build
from orchestration.exchange.fmu_export.subsystem_master import build_master
from orchestration.exchange.fmu_export.subsystem_scenario import write_scenario
from orchestration.files import same_file, same_file_problem
from orchestration.master.api import check_scenario, output_dir_problems

_IDENT = re.compile(r"[^A-Za-z0-9_]")


@dataclass
class Exported:
    fmu: Path
    subsystem: Subsystem
    scenario: Path | None = None


def component_name(out: Path) -> str:
    """The new scenario's name for the subsystem component: the FMU's stem as an identifier."""
    name = _IDENT.sub("_", out.stem) or "subsystem"
    return name if not name[0].isdigit() else f"sub_{name}"


def _inputs(st) -> list[tuple[str, Path]]:
    """What an export of ``st`` reads: the scenario file and every component's FMU."""
    return [("the scenario", Path(st.scenario.source))] + [
        (f"the FMU of component {cs.name}", Path(cs.fmu_path)) for cs in st.components if cs.fmu_path is not None]


def _target_problems(out: Path, write: Path | None, name: str, sub: Subsystem | None, st) -> list[str]:
    problems = []
    inputs = _inputs(st)
    for what, path in (("export-fmu", out), ("--write-scenario", write)):
        same = same_file_problem(path, inputs, what) if path is not None else None
        if same:
            problems.append(same)
    if write is not None and same_file(out, write):
        problems.append(f"--write-scenario {write}: it is the FMU file the export writes; expected another name")
    if out.suffix != ".fmu":
        problems.append(f"export-fmu {out}: expected the name of the .fmu file to write, ending in .fmu")
    if out.is_dir():
        problems.append(f"export-fmu {out}: expected the name of the .fmu file to write, but it is a folder")
    problems += output_dir_problems(out.parent, f"export-fmu {out}: its folder")
    if write is not None:
        if write.is_dir():
            problems.append(f"--write-scenario {write}: expected the name of the .toml file to write, but it is a "
                            f"folder")
        if write.suffix != ".toml":
            problems.append(f"--write-scenario {write}: expected a .toml file name")
        if sub is not None and name in [c.name for c in sub.structure.components if c.name not in sub.members]:
            problems.append(f"--write-scenario: the subsystem's component would be called {name!r} after the "
                            f"FMU, but the scenario already has a component of that name; choose another file name")
        if sub is not None and Path(sub.structure.scenario.source).suffix != ".toml":
            problems.append(f"--write-scenario: the scenario {sub.structure.scenario.source} is not a TOML file")
    return problems


def export_fmu(scenario: str | Path, out: str | Path, members: list[str], *, fmi: int = 2,
               overrides: dict[str, Any] | None = None, outputs: list[str] | None = None,
               parameters: list[str] | None = None, write: str | Path | None = None,
               allow_lag: bool = False, container: str = "auto") -> Exported:
    """Export components ``members`` of ``scenario`` as one co-simulation FMU ``out``, on FMPy's
    Container FMU or this project's master (``container``: see
    :data:`~orchestration.exchange.fmu_export.subsystem.CONTAINERS`; ``sub.container`` says which was built).

    Raises :class:`~orchestration.errors.ScenarioError` (an :class:`ExportError` for the
    subsystem) listing every problem; nothing is written then."""
    out = Path(out)
    write_path = Path(write) if write is not None else None
    st = check_scenario(scenario, overrides=overrides)
    name = component_name(out)
    problems: list[str] = []
    sub = None
    try:
        sub = plan(st, members, outputs, parameters, allow_lag, container)
    except ExportError as exc:
        problems += exc.problems
    if fmi not in (2, 3):
        problems.append(f"--fmi: expected 2 or 3, got {fmi}")
    elif fmi != 2 and sub is not None and sub.container == "master":
        why = f" (chosen by --container auto: {sub.chosen_because})" if sub.chosen_because else ""
        problems.append(f"--fmi {fmi}: the master container{why} is a PythonFMU FMI 2.0 FMU; expected --fmi 2")
    problems += _target_problems(out, write_path, name, sub, st)
    if problems or sub is None:
        raise ExportError(problems, str(scenario))
    if sub.container == "master":
        build_master(sub, out, name, fmi)
    else:
        build(sub, out, fmi=fmi)
    done = Exported(out, sub)
    if write_path is not None:
        done.scenario = write_scenario(sub, out, write_path, name, overrides)
    return done
