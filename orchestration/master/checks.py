"""Checks of a resolved scenario that go beyond the interfaces: what the run would otherwise fail on.

* This project's blocks validate their parameters when built (``Params.__post_init__``); the
  maths is FMI-free, so ``check`` builds each one's ``Params`` in-process and refuses a value the
  block would refuse at t = 0, with the block's own message.
* The run keeps every recorded row in memory until it ends; a record larger than the memory
  available is refused before anything runs.
"""
from __future__ import annotations

import os


def block_parameter_problems(comps: list) -> list[str]:
    """Build the ``Params`` of each of this project's blocks now (FMI-free, in-process), so that
    ``check`` refuses what the run would fail on at t = 0, with the block's own message.

    ``comps`` is the structure's CompStructure list (the type is not imported: structure imports
    this module). Third-party FMUs are not checked this way: their maths is not ours to import."""
    from components.core.block import ParamValues
    from components.registry import block_class

    out = []
    for cs in comps:
        if cs.registry_name is None:
            continue
        values = ParamValues(block_class(cs.registry_name).Params)   # the assembly the FMU face and no-FMI use
        for var, v in cs.params:
            try:
                values.set(var.name, v)
            except KeyError:   # not a field of the block (a stale FMU): its interface was checked already
                pass
        try:
            values.params()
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
