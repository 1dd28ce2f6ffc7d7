"""Every block the project builds as an FMU: registry name -> block class.

The name is the FMU file stem (``fmus/<name>.fmu``) and, prefixed, the unique Python module name
of its FMU face (PythonFMU defect B (docs/fmi-notes.md)). Each role package keeps its own ``BLOCKS`` map.

Blocks from outside the project (docs/user-blocks.md) join the same table, without a fork:

* a Python file with one block class, registered by :func:`load_user_block` (what a scenario's
  ``blocks = ["path"]`` and ``python -m orchestration build path.py`` do), after
  :func:`convention_problems` found nothing wrong with it;
* an installed distribution's entry points in the group ``marine_fmu.blocks``
  (``name = "module:Class"``).

A user block may not take the name of a shipped block.
"""
from __future__ import annotations

import importlib
import importlib.util
import re
import sys
from pathlib import Path
from typing import Any

PACKAGES = ("components.generic", "components.auv", "components.helideck", "components.mpc", "components.control",
            "components.vessels", "components.dp", "components.environment", "components.actuators",
            "components.guidance", "components.sensors")
ENTRY_POINT_GROUP = "marine_fmu.blocks"
#: The module name a user block's file is loaded (and bundled in its FMU) as: ``userblock_<stem>``.
USER_MODULE_PREFIX = "userblock_"
_USER: dict[str, tuple[str, str]] = {}     # name -> ("module:Class", file) of the loaded user blocks
_NAME = re.compile(r"^[a-z_][a-z0-9_]*$")


class UserBlockError(ValueError):
    """A user's block file cannot be a block: the message says which file and why."""


def shipped_paths() -> dict[str, str]:
    """Registry name -> "module:Class" for every block of the project's role packages."""
    out: dict[str, str] = {}
    for pkg in PACKAGES:
        mod = importlib.import_module(pkg)
        for name, path in getattr(mod, "BLOCKS", {}).items():
            if name in out:
                raise ValueError(f"block name {name!r} is registered by {out[name]} and {path}")
            out[name] = path
    return out


_EP_CACHE: dict[tuple[str, ...], dict[str, str]] = {}


def _entry_points() -> dict[str, str]:
    """The group's entry points, scanned once per ``sys.path`` (a scan of the installed
    distributions costs milliseconds, and the registry is asked once per component)."""
    from importlib.metadata import entry_points

    key = tuple(sys.path)
    if key not in _EP_CACHE:
        _EP_CACHE[key] = {ep.name: ep.value for ep in entry_points(group=ENTRY_POINT_GROUP)}
    return _EP_CACHE[key]


def block_paths() -> dict[str, str]:
    """Registry name -> "module:Class" for every block: shipped, entry points, loaded user files."""
    out = shipped_paths()
    for name, path in _entry_points().items():
        if name in out:
            raise ValueError(f"block name {name!r} of the entry point {path} ({ENTRY_POINT_GROUP}) is already "
                             f"the shipped block {out[name]}; rename the entry point")
        out[name] = path
    for name, (path, _file) in _USER.items():
        out.setdefault(name, path)
    return out


def user_block_file(name: str) -> str | None:
    """The file a loaded user block came from (None for a shipped or entry-point block)."""
    entry = _USER.get(name)
    return entry[1] if entry else None


def block_class(name: str):
    """The block class registered under ``name``; KeyError lists the available names."""
    paths = block_paths()
    if name not in paths:
        raise KeyError(f"no block named {name!r}; available: {', '.join(sorted(paths))}")
    module, cls = paths[name].split(":")
    if module not in sys.modules and name in _USER:
        _import_file(Path(_USER[name][1]), module)
    return getattr(importlib.import_module(module), cls)


def _import_file(path: Path, module: str):
    spec = importlib.util.spec_from_file_location(module, path)
    if spec is None or spec.loader is None:
        raise UserBlockError(f"{path}: cannot be imported as a Python module")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[module] = mod
    try:
        spec.loader.exec_module(mod)
    except Exception as exc:
        del sys.modules[module]
        raise UserBlockError(f"{path}: importing it failed: {type(exc).__name__}: {exc}") from exc
    return mod


def load_user_block(path: str | Path) -> str:
    """Load the one block class of the Python file ``path``, check it, register it; its name.

    The name is the class's ``NAME`` attribute, else the file's stem."""
    from components.core.block import Block

    path = Path(path).resolve()
    if path.suffix != ".py" or not path.is_file():
        raise UserBlockError(f"{path}: expected an existing Python file (.py) with a block class")
    stem = path.stem.lower()
    if not _NAME.match(stem):
        raise UserBlockError(f"{path}: expected a file name that is a Python identifier (letters, digits, _)")
    module = USER_MODULE_PREFIX + stem
    loaded = _USER.get(stem)
    if loaded is not None and loaded[1] == str(path) and module in sys.modules:
        return stem
    mod = _import_file(path, module)
    classes = [c for c in vars(mod).values() if isinstance(c, type) and issubclass(c, Block)
               and c.__module__ == module and not c.__name__.startswith("_")]
    if not classes:
        raise UserBlockError(f"{path}: no block class in it: expected one class derived from "
                             f"components.core.block.Block (docs/user-blocks.md)")
    if len(classes) > 1:
        raise UserBlockError(f"{path}: {len(classes)} block classes ({', '.join(c.__name__ for c in classes)}); "
                             f"expected one per file (prefix helpers' names with _)")
    cls = classes[0]
    name = getattr(cls, "NAME", stem)
    problems = convention_problems(cls)
    if not isinstance(name, str) or not _NAME.match(name):
        problems.insert(0, f"NAME: expected a lower-case identifier, got {name!r}")
    if problems:
        raise UserBlockError(f"{path}: {cls.__name__} breaks the block conventions (docs/user-blocks.md):\n  - "
                             + "\n  - ".join(problems))
    shipped = {**shipped_paths(), **_entry_points()}
    if name in shipped:
        raise UserBlockError(f"{path}: block name {name!r} is already the shipped block {shipped[name]}; "
                             f"rename the file or set NAME = \"...\" on {cls.__name__}")
    _USER[name] = (f"{module}:{cls.__name__}", str(path))
    return name


def convention_problems(cls: Any) -> list[str]:
    """What keeps ``cls`` from being built as a block (components/core/block.py's contract)."""
    import dataclasses

    import numpy as np

    from components.core.block import Block, Port, name_clashes, param_specs

    out: list[str] = []
    for verb in ("reset", "outputs", "advance"):
        if getattr(cls, verb) is getattr(Block, verb):
            out.append(f"{verb}(): not implemented")
    for what in ("INPUTS", "OUTPUTS"):
        ports = getattr(cls, what)
        if not isinstance(ports, tuple) or not all(isinstance(p, Port) for p in ports):
            out.append(f"{what}: expected a tuple of Port(...)")
    if not cls.OUTPUTS:
        out.append("OUTPUTS: expected at least one output port")
    if not (cls.DESCRIPTION or "").strip():
        out.append("DESCRIPTION: expected a one-line description (the FMU's)")
    if not (isinstance(cls.Params, type) and dataclasses.is_dataclass(cls.Params)):
        out.append("Params: expected a frozen dataclass whose fields are declared with param(...)")
        return out
    try:
        specs = {s.name: s for s in param_specs(cls.Params)}
    except TypeError as exc:
        out.append(f"Params: {exc}")
        return out
    if not out:
        out.extend(f"{clash}: rename one of them" for clash in name_clashes(cls))
    ports = {p.name: p for p in (*cls.INPUTS, *cls.OUTPUTS)} if not out else {}
    for pname, port_names in getattr(cls, "UNIT_PARAMS", {}).items():
        if pname not in specs or specs[pname].kind != "string":
            out.append(f"UNIT_PARAMS: {pname!r} is not a String parameter of Params")
        for port in port_names:
            if ports and (port not in ports or any(ports[port].units())):
                out.append(f"UNIT_PARAMS: port {port!r} must exist and declare unit \"\" (the parameter gives it)")
    if out:
        return out
    try:
        block = cls()
        y = np.asarray(block.outputs(0.0, cls.default_inputs()), dtype=float)
    except Exception as exc:  # noqa: BLE001 - any failure of the user's code is reported, not raised
        return [f"the block with its default parameters fails: {type(exc).__name__}: {exc}"]
    if y.shape != (cls.n_outputs(),):
        out.append(f"outputs(): returned {y.size} values, expected {cls.n_outputs()} (the OUTPUTS' sizes)")
    missing = [n for n in cls.STATE if not hasattr(block, n)]
    if missing:
        out.append(f"STATE: {', '.join(missing)} not set by reset()")
    return out
