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

It does not import ``face`` (that imports pythonfmu, which an FMI 3 FMU does not bundle), so the
small FMI-agnostic part (parameters -> maths object, output cache) is repeated here in short.
pythonfmu3 0.3.4 never passes the start time to Python (``fmi3EnterInitializationMode`` drops
it), so outputs read before the first step are evaluated at t = 0; the blocks built as FMI 3
(lag, saturation) do not depend on t.
"""
from __future__ import annotations

import math
import traceback
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from pythonfmu3 import Boolean, Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64, Int32
from pythonfmu3.enums import Fmi3Initial, Fmi3Status
from pythonfmu3.unit import Unit

import components
from components.core.block import Block, param_specs
from components.fmu.units import _BASE

__all__ = ["BlockSlave3"]


class BlockSlave3(Fmi3Slave):
    """FMI 3.0 co-simulation face of a :class:`Block` (set ``BLOCK`` and ``BUILD_HASH``)."""

    BLOCK: ClassVar[type[Block]]
    BUILD_HASH: ClassVar[str] = ""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        cls = self.BLOCK
        self.author, self.license, self.version = "marine-fmu contributors", "MIT", components.__version__
        self.description = (cls.DESCRIPTION or cls.__doc__ or cls.__name__).strip().splitlines()[0]
        self._failure: str | None = None
        self._model: Block | None = None
        self._dirty = True                    # parameters changed since the maths object was built
        self._t = 0.0
        self._u = cls.default_inputs()
        self._y = np.zeros(sum(p.size for p in cls.OUTPUTS))
        self._y_valid = False
        self._specs = param_specs(cls.Params)
        self._pvals = {s.name: (list(s.default) if s.size else s.default) for s in self._specs}
        self._deps: dict[str, tuple[str, ...]] = {}
        self._register()
        if self.BUILD_HASH:
            loaded = components.source_hash(Path(components.__file__).resolve().parent)
            if loaded != self.BUILD_HASH:
                self._fail(f"{type(self).__name__}: built from components version {self.BUILD_HASH}, but the "
                           f"components package loaded in this process is version {loaded}: rebuild the FMUs "
                           f"together (make fmus) or run them in separate processes")

    # ---- registration ----------------------------------------------------------------------
    def _unit(self, symbol: str) -> str | None:
        if not symbol:
            return None
        if symbol not in self.units:
            base = dict(_BASE.get(symbol, {}))
            self.register_units([Unit(symbol, **base)])
        return symbol

    def _register(self) -> None:
        for s in self._specs:
            var = Fmi3Variability.tunable if s.tunable else Fmi3Variability.fixed
            if s.kind == "real":
                for i, name in enumerate(s.scalar_names()):
                    get = (lambda n=s.name, i=i: float(self._pvals[n][i])) if s.size else (lambda n=s.name: float(self._pvals[n]))
                    self.register_variable(Float64(
                        name, causality=Fmi3Causality.parameter, variability=var, unit=self._unit(s.unit),
                        description=s.description + (f" (element {i + 1})" if s.size else ""), getter=get,
                        setter=lambda v, n=s.name, i=(i if s.size else None): self._set_param(n, float(v), i)), nested=False)
            else:
                kind, conv = (Int32, int) if s.kind == "integer" else (Boolean, bool)
                self.register_variable(kind(
                    s.name, causality=Fmi3Causality.parameter, variability=var, description=s.description,
                    getter=lambda n=s.name, c=conv: c(self._pvals[n]),
                    setter=lambda v, n=s.name, c=conv: self._set_param(n, c(v))), nested=False)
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
        # FMI 3.0 requires exactly one independent variable; last, so that the other value
        # references equal the FMI 2.0 FMU's.
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous, unit=self._unit("s"),
                                       description="simulation time", getter=lambda: self._t), nested=False)

    # ---- failures: logged with status Error, never raised into pythonfmu3 ----------------------
    def _fail(self, message: str) -> None:
        if self._failure is None:
            self._failure = message
        self.log(message, Fmi3Status.error)

    def _guard(self, what: str, exc: BaseException) -> None:
        self._fail(f"{what} at t = {self._t:.9g} s: {''.join(traceback.format_exception_only(type(exc), exc)).strip()}")

    # ---- parameters, inputs, outputs --------------------------------------------------------
    def _set_param(self, name: str, value: Any, index: int | None = None) -> None:
        if index is None:
            self._pvals[name] = value
        else:
            self._pvals[name][index] = value
        self._dirty = True
        self._y_valid = False

    def _ensure_model(self) -> bool:
        if self._failure is not None:
            return False
        try:
            params = self.BLOCK.Params(**{n: (tuple(v) if isinstance(v, list) else v) for n, v in self._pvals.items()})
            if self._model is None:
                self._model = self.BLOCK(params)
            elif self._dirty:
                self._model.p = params          # tunable parameters changed between steps: state kept
                if hasattr(self._model, "on_params_changed"):
                    self._model.on_params_changed()
            self._dirty = False
            return True
        except Exception as exc:  # noqa: BLE001 - never let it reach pythonfmu3
            self._guard("invalid parameters", exc)
            return False

    def _set_input(self, k: int, value: float) -> None:
        self._u[k] = value
        self._y_valid = False

    def _get_output(self, k: int) -> float:
        if not self._y_valid:
            if (self._model is None or self._dirty) and not self._ensure_model():
                return math.nan
            try:
                self._y[:] = self._model.outputs(self._t, self._u)
                self._y_valid = True
            except Exception as exc:  # noqa: BLE001
                self._guard("outputs failed", exc)
                return math.nan
        return float(self._y[k])

    def get_float64(self, vrs):
        try:
            return super().get_float64(vrs)
        except Exception as exc:  # noqa: BLE001
            self._guard("getFloat64 failed", exc)
            return [math.nan] * len(vrs)

    def set_float64(self, vrs, values):
        try:
            super().set_float64(vrs, values)
        except Exception as exc:  # noqa: BLE001
            self._guard("setFloat64 failed", exc)

    # ---- life cycle ---------------------------------------------------------------------------
    def exit_initialization_mode(self):
        self._ensure_model()

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._failure is not None or not self._ensure_model():
            return False
        try:
            self._model.advance(current_time, step_size, self._u)
        except Exception as exc:  # noqa: BLE001
            self._t = current_time
            self._guard("doStep failed", exc)
            return False
        self._t = current_time + step_size
        self._y_valid = False
        return True

    # ---- state: the whole block, not only the registered variables ------------------------------
    def _get_fmu_state(self) -> dict[str, Any]:
        self._ensure_model()
        return {"model": self._model.get_state() if self._model is not None else None, "u": self._u.tolist(),
                "t": self._t, "params": {n: (list(v) if isinstance(v, list) else v) for n, v in self._pvals.items()}}

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        try:
            self._pvals = {n: (list(v) if isinstance(v, list) else v) for n, v in state["params"].items()}
            self._dirty = True
            self._ensure_model()
            if state["model"] is not None:
                self._model.set_state(state["model"])
            self._u[:] = state["u"]
            self._t = state["t"]
            self._y_valid = False
        except Exception as exc:  # noqa: BLE001
            self._guard("setFMUState failed", exc)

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
