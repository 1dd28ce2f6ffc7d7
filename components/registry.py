"""Every block the project builds as an FMU: registry name -> block class.

The name is the FMU file stem (``fmus/<name>.fmu``) and, prefixed, the unique Python module name
of its FMU face (PythonFMU defect B (docs/fmi-notes.md)). Each role package keeps its own ``BLOCKS`` map.
"""
from __future__ import annotations

import importlib

PACKAGES = ("components.generic", "components.auv", "components.helideck", "components.mpc",
            "components.environment", "components.actuators", "components.guidance", "components.sensors")


def block_paths() -> dict[str, str]:
    """Registry name -> "module:Class" for every block, checked for duplicates."""
    out: dict[str, str] = {}
    for pkg in PACKAGES:
        mod = importlib.import_module(pkg)
        for name, path in getattr(mod, "BLOCKS", {}).items():
            if name in out:
                raise ValueError(f"block name {name!r} is registered by {out[name]} and {path}")
            out[name] = path
    return out


def block_class(name: str):
    """The block class registered under ``name``; KeyError lists the available names."""
    paths = block_paths()
    if name not in paths:
        raise KeyError(f"no block named {name!r}; available: {', '.join(sorted(paths))}")
    module, cls = paths[name].split(":")
    return getattr(importlib.import_module(module), cls)
