"""The FMI 3.0 co-simulation face of a block (pythonfmu3), the counterpart of ``face.BlockSlave``.

A generated face module is as short as the FMI 2 one (``orchestration.build --fmi3``)::

    class lag_fmi3(BlockSlave3, Fmi3Slave):   # pythonfmu3's binary finds the class by this line
        BLOCK = Lag
        BUILD_HASH = "..."

Same interface as the FMI 2.0 FMU of the block: every port and parameter as ``Float64`` scalars
(vector ``x`` -> ``x[1]``...), ``Int32`` / ``Boolean`` parameters, units with their SI base
exponents, output ``dependencies`` from the ports' ``depends_on`` (pythonfmu3 writes none, which
means "depends on every input" and would turn a state-only plant into a false algebraic loop),
exceptions caught and logged with status Error (``do_step`` returns False: fmi3Discard), the
source-hash check, and the whole block state in get/set FMU state.

It does not import ``face`` (that imports pythonfmu, which an FMI 3 FMU does not bundle); the
FMI-agnostic part (parameters -> maths object, output cache, failures, state) is ``core.FaceCore``,
shared with the FMI 2.0 face.
pythonfmu3 0.3.4 never passes the start time to Python (``fmi3EnterInitializationMode`` drops
it), so outputs read before the first step are evaluated at t = 0; the blocks built as FMI 3
(lag, saturation) do not depend on t.
"""
from __future__ import annotations

import math
from typing import Any, ClassVar

from pythonfmu3 import Boolean, Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64, Int32, String
from pythonfmu3.enums import Fmi3Initial, Fmi3Status
from pythonfmu3.unit import Unit

import components
from components import provenance
from components.core.block import Block
from components.fmu.core import FaceCore
from components.fmu.units import si_exponents

__all__ = ["BlockSlave3"]


class BlockSlave3(FaceCore, Fmi3Slave):
    """FMI 3.0 co-simulation face of a :class:`Block` (set ``BLOCK`` and ``BUILD_HASH``)."""

    BLOCK: ClassVar[type[Block]]
    BUILD_HASH: ClassVar[str] = ""
    FACE_MODULE = provenance.FMI3_FACE
    _STATUS_ERROR = Fmi3Status.error
    _PER_CLASS_CODE = ("get_float64", "set_float64", "do_step", "_output_list")   # see FaceCore

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.author, self.license, self.version = "marine-fmu contributors", "MIT", components.__version__
        self._init_core()
        self._register()
        self._check_build_hash()

    # ---- registration ----------------------------------------------------------------------
    def _unit(self, symbol: str) -> str | None:
        if not symbol:
            return None
        if symbol not in self.units:
            base = si_exponents(symbol) or {}
            self.register_units([Unit(symbol, **base)])
        return symbol

    def _register(self) -> None:
        for s in self._specs:
            if s.kind != "string":
                self._register_param(s)
        self._register_ports()
        for s in self._specs:        # String parameters after the ports, as the FMI 2.0 face
            if s.kind == "string":
                self._register_param(s)
        # FMI 3.0 requires exactly one independent variable; last, so that the other value
        # references equal the FMI 2.0 FMU's.
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous, unit=self._unit("s"),
                                       description="simulation time", getter=lambda: self._t), nested=False)

    def _register_param(self, s) -> None:
        var = Fmi3Variability.tunable if s.tunable else Fmi3Variability.fixed
        if s.kind == "real":
            for i, name in enumerate(s.scalar_names()):
                get = lambda n=s.name, i=(i if s.size else None): float(self._get_param(n, i))  # noqa: E731 - as the setter
                self.register_variable(Float64(
                    name, causality=Fmi3Causality.parameter, variability=var, unit=self._unit(s.unit),
                    description=s.description + (f" (element {i + 1})" if s.size else ""), getter=get,
                    setter=lambda v, sn=name: self._set_param(sn, v)), nested=False)
        else:
            kind, conv = {"integer": (Int32, int), "boolean": (Boolean, bool), "string": (String, str)}[s.kind]
            self.register_variable(kind(
                s.name, causality=Fmi3Causality.parameter, variability=var, description=s.description,
                getter=lambda n=s.name, c=conv: c(self._get_param(n)),
                setter=lambda v, sn=s.name: self._set_param(sn, v)), nested=False)

    def _register_ports(self) -> None:
        k = 0
        for port in self.BLOCK.INPUTS:
            for i, (name, unit) in enumerate(zip(port.scalar_names(), port.units())):
                self.register_variable(Float64(
                    name, causality=Fmi3Causality.input, variability=Fmi3Variability.continuous, unit=self._unit(unit),
                    description=port.description if port.size == 1 else f"{port.description} (element {i + 1})",
                    getter=lambda k=k: float(self._u[k]), setter=lambda v, k=k: self._set_input(k, v)), nested=False)
                k += 1
        k = 0
        for port in self.BLOCK.OUTPUTS:
            for i, (name, unit) in enumerate(zip(port.scalar_names(), port.units())):
                self.register_variable(Float64(
                    name, causality=Fmi3Causality.output, variability=Fmi3Variability.continuous, unit=self._unit(unit),
                    initial=Fmi3Initial.calculated,
                    description=port.description if port.size == 1 else f"{port.description} (element {i + 1})",
                    getter=lambda k=k: self._get_output(k)), nested=False)
                self._deps[name] = port.depends_on or ()
                k += 1

    # ---- batch access: failures logged, never raised into pythonfmu3 --------------------------
    def get_float64(self, vrs):
        try:
            return super().get_float64(vrs)
        except Exception as exc:  # noqa: BLE001 - defect A: logged, never raised into pythonfmu3
            self._guard("getFloat64 failed", exc)
            return [math.nan] * len(vrs)

    def set_float64(self, vrs, values):
        try:
            super().set_float64(vrs, values)
        except Exception as exc:  # noqa: BLE001 - defect A: logged, never raised into pythonfmu3
            self._guard("setFloat64 failed", exc)

    def do_step(self, current_time: float, step_size: float) -> bool:
        return self._advance(current_time, step_size)

    # ---- modelDescription.xml: exact output dependencies ----------------------------------------
    def to_xml(self, model_options: dict[str, str] = dict()):
        root = super().to_xml(model_options)
        vr_of = {v.name: v.value_reference for v in self.vars.values()}
        in_scalars = {p.name: p.scalar_names() for p in self.BLOCK.INPUTS}
        by_vr = {v.value_reference: v.name for v in self.vars.values()}
        for out in root.find("ModelStructure").findall("Output"):
            name = by_vr[int(out.get("valueReference"))]
            deps = sorted(vr_of[s] for port in self._deps[name] for s in in_scalars[port])
            out.set("dependencies", " ".join(map(str, deps)))
        return root
