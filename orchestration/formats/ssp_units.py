"""Unit conversion on an imported SSP connection, as SSP 1.0 defines it.

SSP converts a connection's value between the units of its two ends (unless the connection says
``suppressUnitConversion="true"``), *before* any ``LinearTransformation``: with each unit's
BaseUnit (SI value = factor * value + offset, and the same SI exponents kg, m, s, A, K, mol, cd,
rad), the end reads ``(factor_s * x + offset_s - offset_d) / factor_d``. This master converts no
units at run time; an imported connection between two units gets the equivalent linear
transformation instead (master/transforms.py), composed with the connection's own:
``factor = F * f_s / f_d``, ``offset = F * (o_s - o_d) / f_d + O``.

A unit's BaseUnit comes from the SSD's ``ssd:Units``, else the FMU's ``UnitDefinitions``, else
this project's unit table (components/fmu/units.py). Units of different dimensions, or one whose
BaseUnit is unknown, are not converted: the connection is then refused with the reason.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

from orchestration.formats.ssp_schema import NS, fmu_unit_bases

DIMENSIONS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


class UnitTable:
    """The BaseUnits an SSP's connections may need: the SSD's, then each component's FMU's."""

    def __init__(self, root: ET.Element, fmu_paths: dict[str, Path]):
        self.ssd: dict[str, dict[str, str]] = {}
        for u in root.findall("ssd:Units/ssc:Unit", NS):
            bu = u.find("ssc:BaseUnit", NS)
            if bu is not None:
                self.ssd[u.get("name", "")] = dict(bu.attrib)
        self.paths = fmu_paths
        self._fmu: dict[str, dict] = {}

    def base(self, comp: str, unit: str) -> dict[str, float] | None:
        """The BaseUnit of ``unit`` as used by component ``comp`` (numbers), or None if unknown."""
        from components.fmu.units import si_exponents

        attrs: Any = self.ssd.get(unit)
        if attrs is None:
            if comp not in self._fmu:
                self._fmu[comp] = fmu_unit_bases(self.paths.get(comp))
            attrs = self._fmu[comp].get(unit)
        if attrs is None:
            attrs = si_exponents(unit)
        if attrs is None:
            return None
        try:
            return {k: float(v) for k, v in attrs.items()}
        except (TypeError, ValueError):
            return None


def conversion(src_unit: str, src: dict[str, float] | None, dst_unit: str,
               dst: dict[str, float] | None) -> tuple[float, float] | str:
    """(factor, offset) taking a value in ``src_unit`` to ``dst_unit`` (BaseUnits ``src``,
    ``dst``), or why it cannot be done."""
    if src is None or dst is None:
        which = src_unit if src is None else dst_unit
        return f"the BaseUnit of {which!r} is unknown (no ssd:Units entry, no FMU UnitDefinition)"
    if any(src.get(d, 0.0) != dst.get(d, 0.0) for d in DIMENSIONS):
        return f"{src_unit!r} ({_dims(src)}) and {dst_unit!r} ({_dims(dst)}) have different dimensions"
    fs, os_, fd, od = src.get("factor", 1.0), src.get("offset", 0.0), dst.get("factor", 1.0), dst.get("offset", 0.0)
    if fd == 0:
        return f"the BaseUnit of {dst_unit!r} has factor 0"
    return fs / fd, (os_ - od) / fd


def _dims(base: dict[str, float]) -> str:
    return ".".join(f"{d}^{base[d]:g}" for d in DIMENSIONS if base.get(d, 0.0)) or "1"


def compose(unit_factor: float, unit_offset: float, factor: float, offset: float) -> tuple[float, float]:
    """The unit conversion followed by the connection's own transformation, as one."""
    return factor * unit_factor, factor * unit_offset + offset


__all__ = ["UnitTable", "conversion", "compose"]
