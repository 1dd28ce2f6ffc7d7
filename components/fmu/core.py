"""The FMI-version-independent part of an FMU face: parameters -> maths object, inputs held,
outputs cached, failures logged instead of raised, the whole state saved.

Shared by the FMI 2.0 face (``face.BlockSlave``, pythonfmu) and the FMI 3.0 face
(``face3.BlockSlave3``, pythonfmu3). It imports neither library, because an FMU bundles only the
one it is built with; a face supplies ``log`` (its library's logger) and ``_STATUS_ERROR``.
"""
from __future__ import annotations

import json
import math
import os
import sys
import traceback
import types
from pathlib import Path
from typing import Any, Callable, ClassVar

import numpy as np

from components.core.block import Block, ParamValues
import components
from components.provenance import PACKAGE_ROOT, block_source_hash, loaded_bundle, user_block_hash


_F64 = np.dtype(float)
#: A file in an FMU's ``resources/`` whose values replace the block's defaults at instantiation
#: (``export-ssp --inline-parameters`` writes it, with the model description's start values to
#: match): ``{"parameters": {scalar name: value}, "inputs": {scalar name: value}}``, so that a
#: host that applies no parameter bindings still runs the scenario's values.
INLINE_DEFAULTS = "marine_fmu_defaults.json"


def _own_copy(fn: types.FunctionType) -> types.FunctionType:
    """A function with ``fn``'s code in a code object of its own (inline caches of its own)."""
    copy = types.FunctionType(fn.__code__.replace(), fn.__globals__, fn.__name__, fn.__defaults__, fn.__closure__)
    copy.__kwdefaults__, copy.__qualname__, copy.__doc__ = fn.__kwdefaults__, fn.__qualname__, fn.__doc__
    copy.__dict__.update(fn.__dict__)
    return copy


class FaceCore:
    """Mixin placed before the library's slave class: ``class BlockSlave(FaceCore, Fmi2Slave)``."""

    BLOCK: ClassVar[type[Block]]
    BUILD_HASH: ClassVar[str] = ""
    #: The bundle hash of the whole ``components`` tree the FMU was built from (provenance.bundle_hash).
    BUNDLE_HASH: ClassVar[str] = ""
    #: The face module whose files the build hash covers beside the block's (set by each face).
    FACE_MODULE: ClassVar[str] = ""
    _STATUS_ERROR: ClassVar[Any] = None
    log: Callable[..., None]     # the library's logger, supplied by the face's slave class
    #: Methods called at every step, of which each face class gets a copy of its own: Python
    #: specialises an attribute access for the one class it meets at that place in the code, so
    #: the seven faces of an AUV run sharing one copy made every ``self._...`` in them a generic
    #: look-up (55 k of the FMU run's 1 317 k instructions per step). Same code, own inline caches.
    _PER_CLASS_CODE: ClassVar[tuple[str, ...]] = ()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        for name in cls._PER_CLASS_CODE:
            if name not in cls.__dict__:
                setattr(cls, name, _own_copy(getattr(cls, name)))

    def _init_core(self) -> None:
        cls = self.BLOCK
        self.description = (cls.DESCRIPTION or cls.__doc__ or cls.__name__).strip().splitlines()[0]
        self._failure: str | None = None
        self._model: Block | None = None
        self._params_dirty = True
        self._t = 0.0
        self._u = cls.default_inputs()
        self._ylist: list[float] = [float(v) for p in cls.OUTPUTS for v in p.starts()]
        self._ny = len(self._ylist)
        self._y_valid = False
        self._param_values = ParamValues(cls.Params)
        self._specs = self._param_values.specs
        self._deps: dict[str, tuple[str, ...]] = {}

    def _inline_defaults(self, resources: str | None) -> None:
        """The defaults of an FMU copy written by ``export-ssp --inline-parameters`` (INLINE_DEFAULTS
        in ``resources``): parameters and fixed input values, set before the host sets any."""
        if not resources:
            return
        path = os.path.join(resources, INLINE_DEFAULTS)
        if not os.path.isfile(path):
            return
        try:
            with open(path, encoding="utf-8") as fh:
                given = json.load(fh)
            for name, value in given.get("parameters", {}).items():
                self._param_values.set(name, value)
            position = {n: k for k, n in enumerate(n for p in self.BLOCK.INPUTS for n in p.scalar_names())}
            for name, value in given.get("inputs", {}).items():
                self._u[position[name]] = float(value)
        except Exception as exc:  # noqa: BLE001 - defect A: logged, never raised into the library
            self._fail(f"{INLINE_DEFAULTS}: the inlined defaults cannot be applied: {type(exc).__name__}: {exc}")

    def _check_build_hash(self) -> None:
        """PythonFMU defect B (docs/fmi-notes.md): refuse to run next to a different version of this block's code.

        In a host that runs an FMU's copy of ``components`` (the first of ours it loaded, which
        carries a bundle stamp), the copy must come from the same build as this FMU (same
        ``BUNDLE_HASH``); this FMU's own data files then serve every block (components.data_path).
        In a process that runs a checkout, ``BUILD_HASH`` is compared instead: it covers the files
        the block's module and the face import from ``components`` (:mod:`components.provenance`).
        """
        stamp = loaded_bundle()
        if stamp is not None and self.BUNDLE_HASH:
            self._check_bundle(stamp)
            return
        if not self.BUILD_HASH:
            return
        # the package this module was loaded from is the one the process runs (resolved once)
        root = PACKAGE_ROOT
        module = self.BLOCK.__module__
        if module.split(".")[0] != "components":     # a user's block file, bundled beside the face
            loaded = user_block_hash(Path(sys.modules[module].__file__ or ""), self.FACE_MODULE)
        else:
            loaded = block_source_hash(module, self.FACE_MODULE)
        if loaded != self.BUILD_HASH:
            self._fail(
                f"{type(self).__name__}: this FMU was built from components version {self.BUILD_HASH} of the "
                f"files its block {self.BLOCK.__name__} runs, but the components package already loaded in "
                f"this process ({root}) has version {loaded} of them. FMUs built from different versions of "
                f"a block's code cannot share one process (the bundled package is loaded once by name): "
                f"rebuild them (make fmus) or run them in separate processes.")

    def _check_bundle(self, stamp: dict) -> None:
        """The loaded ``components`` copy (whose stamp is ``stamp``) is this FMU's build, or a failure naming both."""
        if stamp["bundle"] == self.BUNDLE_HASH:
            resources = getattr(self, "resources", None)
            if resources:
                components.add_data_root(Path(resources) / "components")
            return
        self._fail(
            f"{type(self).__name__}: this FMU's copy of the components package is from build {self.BUNDLE_HASH}, "
            f"but this process already runs the copy of FMU {stamp.get('fmu', '?')!r} (build {stamp['bundle']}, "
            f"{PACKAGE_ROOT}). A host runs one copy of components for all our FMUs (the first one loaded), so "
            f"FMUs from different builds cannot share a process: rebuild them all from one checkout (make fmus, "
            f"which rebuilds every FMU whose bundle differs from the sources) or run them in separate processes.")

    # ---- failures (defect A): logged with status Error, never raised into the library ---------
    def _fail(self, message: str) -> None:
        if self._failure is None:
            self._failure = message
        self.log(message, self._STATUS_ERROR)

    def _guard(self, what: str, exc: BaseException) -> None:
        detail = "".join(traceback.format_exception_only(type(exc), exc)).strip()
        self._fail(f"{what} at t = {self._t:.9g} s: {detail}")

    # ---- parameters, inputs, outputs ----------------------------------------------------------
    def _get_param(self, name: str, index: int | None = None) -> Any:
        value = self._param_values.values[name]
        return value if index is None else value[index]

    def _set_param(self, scalar_name: str, value: Any) -> None:
        self._param_values.set(scalar_name, value)
        self._params_dirty = True
        self._y_valid = False

    def _params(self):
        return self._param_values.params()

    def _ensure_model(self) -> bool:
        """Build the maths object from the parameters set so far (or update tunable ones)."""
        if self._failure is not None:
            return False
        if self._model is not None and not self._params_dirty:
            return True
        try:
            if self._model is None:
                self._model = self.BLOCK(self._params())
            else:
                # Tunable parameters changed between steps: new Params, state kept.
                self._model.p = self._params()
                if hasattr(self._model, "on_params_changed"):
                    self._model.on_params_changed()
            self._params_dirty = False
            return True
        except Exception as exc:  # noqa: BLE001 - defect A: never let it reach the library
            self._guard("invalid parameters", exc)
            return False

    def _set_input(self, k: int, value: float) -> None:
        self._u[k] = value
        self._y_valid = False

    def _output_list(self) -> list[float] | None:
        """Every output as a Python float, computed once until an input, a parameter or a step
        invalidates them (None if the block failed). A list, because PythonFMU hands the
        values over as one: the getters then slice it without touching numpy again."""
        if self._y_valid:
            return self._ylist
        if (self._model is None or self._params_dirty or self._failure is not None) and not self._ensure_model():
            return None
        try:
            y = self._model.outputs(self._t, self._u)
            if type(y) is not np.ndarray or y.dtype is not _F64 or y.ndim != 1:
                y = np.asarray(y, dtype=float).ravel()
            yl = y.tolist()
            if len(yl) != self._ny:
                raise ValueError(f"outputs() returned {len(yl)} values, expected {self._ny}")
        except Exception as exc:  # noqa: BLE001 - defect A: logged, never raised into the library
            self._guard("outputs failed", exc)
            return None
        self._ylist = yl
        self._y_valid = True
        return yl

    def _get_output(self, k: int) -> float:
        yl = self._output_list()
        return math.nan if yl is None else yl[k]

    # ---- life cycle -----------------------------------------------------------------------------
    def exit_initialization_mode(self):
        self._ensure_model()

    def _advance(self, current_time: float, step_size: float) -> bool:
        """The body of ``do_step``: False (Discard) with the reason logged when the block fails."""
        if (self._model is None or self._params_dirty or self._failure is not None) and not self._ensure_model():
            return False
        try:
            self._model.advance(current_time, step_size, self._u)
        except Exception as exc:  # noqa: BLE001 - defect A: logged, never raised into the library
            self._t = current_time
            self._guard("doStep failed", exc)
            return False
        self._t = current_time + step_size
        self._y_valid = False
        return True

    # ---- state (defect E): the whole block, the held inputs and the parameters ----------------
    def _get_fmu_state(self) -> dict[str, Any]:
        self._ensure_model()
        return {
            "model": self._model.get_state() if self._model is not None else None,
            "u": self._u.tolist(),
            "t": self._t,
            "params": self._param_values.snapshot(),
        }

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        try:
            self._param_values.restore(state["params"])
            self._params_dirty = True
            self._ensure_model()
            if state["model"] is not None:
                self._model.set_state(state["model"])
            self._u[:] = state["u"]
            self._t = state["t"]
            self._y_valid = False
        except Exception as exc:  # noqa: BLE001 - defect A: logged, never raised into the library
            self._guard("setFMUstate failed", exc)
