"""Checks of a resolved scenario that go beyond the interfaces: what the run would otherwise fail on.

* This project's blocks validate their parameters when built (``Params.__post_init__``); the
  maths is FMI-free, so ``check`` builds each one's ``Params`` in-process and refuses a value the
  block would refuse at t = 0, with the block's own message.
* The run keeps every recorded row in memory until it ends; a record larger than the memory
  available is refused before anything runs.
"""
from __future__ import annotations

import os
from typing import Any

from orchestration.fmi.describe import Variable


def block_params(cls: type, values: list[tuple[Variable, Any]]):
    """A block's ``Params`` from its defaults and the scenario's scalar values.

    ``values`` are (variable, value) pairs as resolved (vector elements named ``p[i]``); the
    dataclass's ``__post_init__`` then checks them, with the same message the FMU gives."""
    from components.core.block import param_specs

    specs = param_specs(cls.Params)
    fields: dict[str, Any] = {s.name: list(s.default) if s.size else s.default for s in specs}
    by_scalar = {n: (s, k) for s in specs for k, n in enumerate(s.scalar_names())}
    for var, v in values:
        if var.name not in by_scalar:
            continue   # not one of this block's parameters (a stale FMU): its interface was checked
        s, k = by_scalar[var.name]
        if s.size:
            fields[s.name][k] = float(v)
        else:
            fields[s.name] = {"real": float, "integer": int, "boolean": bool}[s.kind](v)
    return cls.Params(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in fields.items()})


def block_parameter_problems(comps: list) -> list[str]:
    """Build the ``Params`` of each of this project's blocks now (FMI-free, in-process), so that
    ``check`` refuses what the run would fail on at t = 0, with the block's own message.

    ``comps`` is the structure's CompStructure list (the type is not imported: structure imports
    this module). Third-party FMUs are not checked this way: their maths is not ours to import."""
    from components.registry import block_class

    out = []
    for cs in comps:
        if cs.registry_name is None:
            continue
        try:
            block_params(block_class(cs.registry_name), cs.params)
        except (ValueError, TypeError) as exc:   # the dataclasses' own "expected X, got Y"
            out.append(f"[components.{cs.name}.parameters]: {cs.name} ({cs.registry_name}): invalid parameters: {exc}")
    return out


def record_size_problems(n_recorded: int, n_steps: int, interval: int, where: str = "[output]") -> list[str]:
    """Refuses a record that would not fit in memory: the run keeps every recorded row (time and
    the recorded variables, 8 bytes each) until it ends."""
    avail = available_memory()
    rows = n_steps // interval + 1
    need = (n_recorded + 1) * rows * 8
    if avail is None or need <= avail:
        return []
    return [f"{where}: the record needs {n_recorded + 1} columns x {rows} rows x 8 bytes = {need / 1e9:.3g} GB, "
            f"more than the {avail / 1e9:.3g} GB of memory available; expected fewer variables, a larger "
            f"[output].interval or a shorter run"]


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation (Linux's MemAvailable), or None if unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None
