"""Whether components can run out of process here (``isolation = "process"``), and the key's values.

The channel between the master and a helper process is the optional C module
``orchestration.fmi._fmiiso`` (Linux: memfd, futex, pidfd); the helper runs its calls through the C
tick loop's module ``_fmiplan``. The adapter itself is ``orchestration/master/isolated.py``.
"""
from __future__ import annotations

import os

try:
    from orchestration.fmi import _fmiiso
except ImportError:  # no C compiler at install time, or not Linux: isolation is refused by `check`
    _fmiiso = None
try:
    from orchestration.fmi import _fmiplan
except ImportError:
    _fmiplan = None

ISOLATIONS = ("none", "process")


def module():
    """The optional C module of the channel, or None where it was not compiled."""
    return _fmiiso


def unavailable() -> str | None:
    """Why ``isolation = "process"`` cannot run here (None: it can)."""
    if _fmiiso is None or _fmiplan is None:
        return ("isolation = \"process\" needs the C modules orchestration.fmi._fmiiso and _fmiplan (Linux, "
                "compiled at install), which are not available here")
    if not hasattr(os, "memfd_create") or not hasattr(os, "pidfd_open"):
        return "isolation = \"process\" needs Linux (memfd_create, pidfd_open)"
    return None


def parse_isolation(c: dict, where: str, problems: list[str]) -> str:
    """A scenario component's ``isolation`` ("none" where it is wrong, the problem appended)."""
    value = c.get("isolation", "none")
    if value in ISOLATIONS:
        return value
    problems.append(f"{where}.isolation: expected one of {', '.join(map(repr, ISOLATIONS))} (\"process\": its FMU "
                    f"runs in a helper process of its own), got {value!r}")
    return "none"
