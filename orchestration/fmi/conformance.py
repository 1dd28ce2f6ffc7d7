"""Model descriptions that break the standard but leave the FMU usable: a warning, or refused.

Published FMUs do not always conform: an FMI 1.0 export with two variables of one name, an FMI 2.0
variable without the start value its causality requires, units used but never defined. FMPy's
validation (``fmpy.validation.validate_fmu``: the schema and the standard's rules) finds these;
where the master can still run the FMU (its own parser reads the raw XML and checks what it uses:
names, value references, types), ``check`` names the FMU and the problems in a warning note and
the run goes on, while ``--strict`` refuses it. Only FMUs that are not this project's blocks are
validated (the blocks' model descriptions are tested once, in the suite).
"""
from __future__ import annotations

from pathlib import Path

_CACHE: dict[tuple, list[str]] = {}
SHOWN = 5          # problems quoted in the message; the rest are counted


def validation_problems(path: Path) -> list[str]:
    """FMPy's validation problems of an FMU (cached per file version); a validation that cannot
    run at all is reported as one problem."""
    st = path.stat()
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    if key not in _CACHE:
        from fmpy.validation import validate_fmu

        try:
            _CACHE[key] = [str(p) for p in validate_fmu(str(path))]
        except Exception as exc:  # noqa: BLE001 - FMPy raises bare exceptions for unreadable parts
            _CACHE[key] = [f"FMPy's validation could not run: {exc}"]
    return list(_CACHE[key])


def conformance_message(name: str, fmu: Path, problems: list[str]) -> str:
    """One message naming the component, the FMU and its problems."""
    more = f" (and {len(problems) - SHOWN} more)" if len(problems) > SHOWN else ""
    return (f"{name}: {fmu.name}'s model description does not conform to the standard: "
            + "; ".join(problems[:SHOWN]) + more)


__all__ = ["conformance_message", "validation_problems"]
