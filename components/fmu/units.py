"""SI unit definitions for modelDescription.xml (FMI 2.0 ``UnitDefinitions``).

Each unit symbol the blocks use maps to its SI base-unit exponents, so importers (Modelica tools,
Simulink, OMSimulator) can check and convert units. A symbol not in the table is still declared,
without a BaseUnit (allowed by FMI 2.0): "unit known by name only".
"""
from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement

# symbol -> (exponents of kg, m, s, A, K, mol, cd, rad, factor)
_BASE: dict[str, dict[str, float]] = {
    "1": {}, "m": {"m": 1}, "s": {"s": 1}, "kg": {"kg": 1}, "rad": {"rad": 1}, "Hz": {"s": -1},
    "N": {"kg": 1, "m": 1, "s": -2}, "N.m": {"kg": 1, "m": 2, "s": -2}, "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2}, "rad/s": {"rad": 1, "s": -1}, "rad/s2": {"rad": 1, "s": -2},
    "kg.m2": {"kg": 1, "m": 2}, "N.s/m": {"kg": 1, "s": -1}, "N.s2/m2": {"kg": 1, "m": -1},
    "N.m.s": {"kg": 1, "m": 2, "s": -1}, "N.m.s2": {"kg": 1, "m": 2}, "N/m": {"kg": 1, "s": -2},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1}, "m2": {"m": 2}, "m3": {"m": 3},
    "kg/m3": {"kg": 1, "m": -3}, "m/s3": {"m": 1, "s": -3}, "rad/s3": {"rad": 1, "s": -3},
    "1/s": {"s": -1}, "1/s2": {"s": -2}, "W": {"kg": 1, "m": 2, "s": -3}, "deg": {"rad": 1, "factor": 0.017453292519943295},
    "kg/m": {"kg": 1, "m": -1}, "kg.m": {"kg": 1, "m": 1}, "1/N": {"kg": -1, "m": -1, "s": 2},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1}, "N.s": {"kg": 1, "m": 1, "s": -1},
}


def si_exponents(symbol: str) -> dict[str, float] | None:
    """The SI base exponents (and ``factor``) of ``symbol``; None for a unit known by name only."""
    base = _BASE.get(symbol)
    return None if base is None else dict(base)


def unit_definition(symbol: str) -> Element:
    """The ``<Unit name=...><BaseUnit .../></Unit>`` element for ``symbol``."""
    unit = Element("Unit", name=symbol)
    base = si_exponents(symbol)
    if base is not None:
        attrs = {k: (repr(float(v)) if k == "factor" else str(v)) for k, v in base.items()}
        SubElement(unit, "BaseUnit", attrs)
    return unit
