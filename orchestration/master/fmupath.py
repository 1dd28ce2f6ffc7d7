"""Where a scenario's FMU files are found: the FMU search path.

A component's ``fmu`` entry that is a file path is found so (docs/scenario-format.md, "Where FMU
files are found"):

* an absolute path is taken as it is (a team library's ``/srv/fmus/Feedthrough.fmu``);
* a relative one is looked for, in this order, in

  1. the scenario file's folder (what a relative path has always meant: a shipped scenario's
     ``../../fmus/x.fmu`` and an FMU beside the scenario are found there first, whatever else is set),
  2. each ``--fmu-path`` folder, in the order given (this command's choice),
  3. each folder of the scenario's top-level ``fmu_path`` list (relative ones to the scenario's folder),
  4. each folder of the ``MARINE_FMU_PATH`` environment variable (``os.pathsep``-separated, as
     ``PATH``; relative ones to the working directory; empty entries and missing folders skipped),
  5. the project's ``fmus/`` (what ``make fmus`` builds, where a third-party FMU may be dropped);

  the first folder holding the file wins. The order goes from the most specific to the most
  general: this scenario's folder, this command, this scenario's declared libraries, the user's
  machine, the project. A name not found anywhere is reported with every folder looked in.

A registered block's name (``fmu = "lag"``) is always the project's ``fmus/lag.fmu``. An SSP
archive's or SSD's FMUs are not searched: their sources must stay inside the archive or the
SSD's folder (``formats/ssp_read.py``, ``fmi/archive.py``), which stays as strict as it was.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from orchestration.errors import closest
from orchestration.paths import FMU_DIR, PROJECT

ENV = "MARINE_FMU_PATH"

SCENARIO_FOLDER = "the scenario's folder"
COMMAND_LINE = "--fmu-path"
SCENARIO_LIST = "fmu_path in the scenario"
PROJECT_FMUS = "the project's fmus/"
WORKING_DIR = "the working directory (--swap)"


@dataclass(frozen=True)
class Root:
    """One folder of the search path and where it comes from (printed by ``check``)."""

    folder: Path
    origin: str

    def label(self) -> str:
        return f"{self.folder} ({self.origin})"


def env_folders(environ: dict[str, str] | None = None) -> list[Path]:
    """The folders of ``MARINE_FMU_PATH``; empty entries are skipped, as ``PATH``'s."""
    text = (os.environ if environ is None else environ).get(ENV, "")
    return [Path(os.path.abspath(os.path.expanduser(p))) for p in text.split(os.pathsep) if p.strip()]


def listed_folders(raw: Any, scen_dir: Path, problems: list[str]) -> list[Path]:
    """The scenario's ``fmu_path = ["lib", "/srv/fmus"]``: a list of folders that exist."""
    if raw is None:
        return []
    if not isinstance(raw, list) or not all(isinstance(p, str) and p for p in raw):
        problems.append(f"fmu_path: expected a list of folder names, got {raw!r}")
        return []
    out = []
    for entry in raw:
        folder = Path(os.path.expanduser(entry))
        folder = folder if folder.is_absolute() else scen_dir / folder
        if "\0" in entry or not folder.is_dir():
            problems.append(f"fmu_path: {entry!r} is not a folder (it resolves to {os.path.abspath(folder)})")
            continue
        out.append(Path(os.path.abspath(folder)))
    return out


def command_line_problems(folders: Sequence[str | Path]) -> list[str]:
    """``--fmu-path DIR``: each must be a folder."""
    return [f"--fmu-path {f}: expected a folder of FMUs, but {'it is a file' if Path(f).exists() else 'it does not exist'}"
            for f in folders if not Path(f).is_dir()]


def search_roots(scen_dir: Path, command_line: Sequence[str | Path], listed: Sequence[Path],
                 fmu_dir: Path, environ: dict[str, str] | None = None) -> list[Root]:
    """The search path of one scenario, in its order (see the module's docstring)."""
    roots = [Root(Path(os.path.abspath(scen_dir)), SCENARIO_FOLDER)]
    roots += [Root(Path(os.path.abspath(f)), COMMAND_LINE) for f in command_line if Path(f).is_dir()]
    roots += [Root(f, SCENARIO_LIST) for f in listed]
    roots += [Root(f, ENV) for f in env_folders(environ) if f.is_dir()]
    roots.append(Root(Path(os.path.abspath(fmu_dir)), PROJECT_FMUS))
    return roots


def find(spec: str, roots: Sequence[Root]) -> tuple[Path, Root | None]:
    """(path, the root it was found in) of a relative ``fmu`` entry; where it is found nowhere,
    (the path under the first root, None)."""
    rel = Path(spec)
    for root in roots:
        candidate = root.folder / rel
        if candidate.exists():   # a folder of that name is read_fmu's to name ("a folder, not an FMU file")
            return candidate, root
    return roots[0].folder / rel, None


def looked_in(roots: Sequence[Root]) -> str:
    """Every folder of the search path, for a "not found" message (each one once)."""
    seen: list[str] = []
    for r in roots:
        if r.label() not in seen:
            seen.append(r.label())
    return "; ".join(seen)


def _inside(path: Path, roots: list[Path]) -> bool:
    rp = path.resolve()
    return any(rp == r or r in rp.parents for r in roots)


def names_a_file(spec: str) -> bool:
    """Whether a component's ``fmu`` entry is a file path (``.fmu`` in any case, or a folder in it)
    rather than a registered block name."""
    return spec.lower().endswith(".fmu") or "/" in spec


def resolve_fmu(spec: str, scenario_dir: Path, fmu_dir: Path = FMU_DIR,
                trusted: frozenset[str] = frozenset(),
                roots: Sequence[Root] | None = None) -> tuple[Path | None, str | None, str | None]:
    """Resolve a component's ``fmu`` entry -> (path, registry name, problem).

    With ``roots`` (a TOML scenario's search path, master/fmupath.py) an absolute path is taken as
    it is and a relative one is found on the search path. Without (an SSP's or OSP's FMUs,
    relative to ``scenario_dir``), the path must stay inside the project or ``scenario_dir``,
    except ``trusted`` absolute paths (given on the command line with ``--swap``)."""
    from components.registry import block_paths  # registry names only; no block code is imported

    if not isinstance(spec, str) or not spec:
        return None, None, f"expected a registry name or a .fmu path, got {spec!r}"
    names = block_paths()
    if not names_a_file(spec):
        if spec in names:
            return fmu_dir / f"{spec}.fmu", spec, None
        close = closest(spec, names)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        return None, None, (f"unknown block {spec!r}{hint}; available blocks: {', '.join(sorted(names))}; "
                            f"or give a path ending in .fmu")
    if "\0" in spec:
        return None, None, f"expected a path without NUL characters, got {spec!r}"
    path = Path(spec)
    if roots is not None:
        return _searched(spec, path, roots, fmu_dir, names)
    if not path.is_absolute():
        path = (scenario_dir / path)
    try:
        if spec not in trusted and not _inside(path, [PROJECT.resolve(), scenario_dir.resolve()]):
            return None, None, f"path {spec!r} resolves to {path.resolve()}, outside the project and the scenario's folder"
        stem = path.stem
        reg = stem if (stem in names and path.resolve().parent == fmu_dir.resolve()) else None
    except OSError as exc:   # a name too long, a loop of links
        return None, None, f"path {spec!r} cannot be resolved: {exc.strerror or exc}"
    return path, reg, None


def _searched(spec: str, path: Path, roots: Sequence[Root], fmu_dir: Path,
              names: Any) -> tuple[Path | None, str | None, str | None]:
    """A TOML scenario's FMU file: absolute as it is, relative on the search path."""
    try:
        if not path.is_absolute():
            path, _root = find(spec, roots)
        reg = path.stem if (path.stem in names and path.resolve().parent == fmu_dir.resolve()) else None
    except OSError as exc:   # a name too long, a loop of links
        return None, None, f"path {spec!r} cannot be resolved: {exc.strerror or exc}"
    return path, reg, None


def found_where(spec: str, path: Path | None, roots: Sequence[Root]) -> tuple[str, str]:
    """(where the FMU file was found, where it was looked for when it was not) for ``check``."""
    if path is None or not names_a_file(spec):
        return "", ""
    if Path(spec).is_absolute():
        return ("an absolute path", "") if path.exists() else ("", "")
    _p, root = find(spec, roots)
    return (root.origin, "") if root is not None else ("", looked_in(roots))


__all__ = ["ENV", "Root", "command_line_problems", "env_folders", "find", "found_where", "listed_folders",
           "looked_in", "names_a_file", "resolve_fmu", "search_roots"]
