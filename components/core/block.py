"""The FMI-free block contract shared by every plant, controller, observer and source.

A block is a discrete-time system between communication points ``t_k``:

* ``outputs(t, u) -> y`` gives the outputs at ``t`` from the state at ``t`` and, for outputs
  with direct feedthrough, the inputs ``u`` at ``t``. It must not change the state (the master,
  or an FMU importer, may call it several times per communication point).
* ``advance(t, dt, u)`` moves the state from ``t`` to ``t + dt`` with the inputs held (zero-order
  hold) at ``u``. A block integrates its own continuous states internally (RK4 sub-steps, matrix
  exponential, Lie-group step...).
* ``step(t, dt, u)`` is the convenience verb ``y = outputs(t, u); advance(t, dt, u); return y``.
* ``reset()`` puts the state back to its initial value (from the parameters).

``u`` and ``y`` are flat float64 arrays laid out as the port tables ``INPUTS`` and ``OUTPUTS``
say (a port of size n occupies n consecutive slots; in FMI it is the scalars ``name[1]`` ...
``name[n]``). ``slices`` gives each port's slice. Parameters are a frozen dataclass ``Params``
whose fields are declared with :func:`param` (unit and description are mandatory, they become the
FMU's parameter variables). All mutable state lives in the attributes listed in ``STATE`` so that
:meth:`get_state` / :meth:`set_state` are complete (FMI get/set FMU state, PythonFMU defect E (docs/fmi-notes.md)).

A block that cannot go on (a singular transformation, an infeasible QP) raises
:class:`BlockError` with a message saying why; the FMU face turns it into an FMI error status with
that message, the no-FMI master into a ``SimulationError`` naming component and time.

Nothing here imports FMI libraries: the maths is testable in plain Python.
"""
from __future__ import annotations

import copy
import math
import dataclasses
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

__all__ = ["Port", "param", "unit_param", "Block", "BlockError", "ParameterError", "param_specs", "ParamSpec",
           "ParamValues", "name_clashes"]

CAUSALITIES = ("input", "output")


class BlockError(RuntimeError):
    """A block cannot continue (numerical breakdown, singularity, infeasible problem)."""


class ParameterError(ValueError):
    """A parameter value is out of its valid range; the message says which and why."""


@dataclass(frozen=True)
class Port:
    """One input or output port of a block.

    Parameters
    ----------
    name : str
        Port name (PEP 8 style, e.g. ``"tau_c"``). In FMI a vector port of size n is the scalars
        ``name[1]`` ... ``name[n]`` (structured naming, 1-based as FMI prescribes).
    causality : {"input", "output"}
    unit : str or tuple of str
        SI unit symbol as FMI writes it ("m", "rad", "N", "N.m", "m/s", "rad/s", "1"); one string
        for every element, or one per element. "" means dimensionless/unspecified.
    description : str
        What the signal is, its frame and, for vectors, the element layout.
    start : float or tuple of float
        Initial value (inputs: the value used until the master sets one).
    size : int
        Number of scalar elements.
    depends_on : tuple of str or None
        Outputs only: names of the input ports with direct feedthrough to this output. ``()`` means
        the output depends on the state only. ``None`` is not allowed for outputs (declare it).
    """

    name: str
    causality: str
    unit: Any = ""
    description: str = ""
    start: Any = 0.0
    size: int = 1
    depends_on: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if self.causality not in CAUSALITIES:
            raise ValueError(f"port {self.name!r}: causality expected one of {CAUSALITIES}, got {self.causality!r}")
        if not isinstance(self.size, int) or self.size < 1:
            raise ValueError(f"port {self.name!r}: size expected a positive int, got {self.size!r}")
        if not self.description:
            raise ValueError(f"port {self.name!r}: a description is required")
        if self.causality == "output" and self.depends_on is None:
            raise ValueError(f"output port {self.name!r}: declare depends_on (() if state only)")
        for what, value in (("unit", self.unit), ("start", self.start)):
            if isinstance(value, (tuple, list)) and len(value) != self.size:
                raise ValueError(f"port {self.name!r}: {what} has {len(value)} elements, size is {self.size}")

    def units(self) -> tuple[str, ...]:
        if isinstance(self.unit, (tuple, list)):
            return tuple(self.unit)
        return (self.unit,) * self.size

    def starts(self) -> tuple[float, ...]:
        if isinstance(self.start, (tuple, list)):
            return tuple(float(v) for v in self.start)
        return (float(self.start),) * self.size

    def scalar_names(self) -> list[str]:
        if self.size == 1:
            return [self.name]
        return [f"{self.name}[{i + 1}]" for i in range(self.size)]


def param(default: Any, unit: str, description: str, *, tunable: bool = False, path: bool = False):
    """Declare a ``Params`` dataclass field with its unit and description.

    ``default`` may be a float, an int, a bool, a str (an FMI String parameter: a unit symbol,
    a sign pattern, a coefficient list such as ``"1, 2"``, a file name, a choice by name such as
    a vessel's ``integrator = "euler"``) or a tuple of floats (a vector parameter, FMI scalars
    ``name[1]``...). ``tunable`` parameters may be changed by the master between steps; all others
    are fixed after initialisation. ``path``: a str that names a file, which the master resolves
    against the scenario's folder before setting it.
    """
    meta = {"unit": unit, "description": description, "tunable": tunable, "path": path}
    if isinstance(default, (list, tuple)):
        return field(default=tuple(default), metadata=meta)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class ParamSpec:
    name: str
    kind: str  # "real", "integer", "boolean", "string"
    size: int  # 0 for a scalar, n for a vector of n reals
    default: Any
    unit: str
    description: str
    tunable: bool
    path: bool = False   # a string naming a file (resolved by the master against the scenario's folder)

    def scalar_names(self) -> list[str]:
        if self.size == 0:
            return [self.name]
        return [f"{self.name}[{i + 1}]" for i in range(self.size)]


def param_specs(params_cls: type) -> list[ParamSpec]:
    """The parameter table of a ``Params`` dataclass (fields declared with :func:`param`)."""
    specs = []
    for f in dataclasses.fields(params_cls):
        if "unit" not in f.metadata:
            raise TypeError(f"{params_cls.__name__}.{f.name}: declare the field with param(default, unit, description)")
        d = f.default
        if isinstance(d, bool):
            kind, size = "boolean", 0
        elif isinstance(d, int):
            kind, size = "integer", 0
        elif isinstance(d, float):
            kind, size = "real", 0
        elif isinstance(d, str):
            kind, size = "string", 0
        elif isinstance(d, tuple):
            kind, size = "real", len(d)
        else:
            raise TypeError(f"{params_cls.__name__}.{f.name}: unsupported parameter type {type(d).__name__}")
        specs.append(ParamSpec(f.name, kind, size, d, f.metadata["unit"], f.metadata["description"],
                               bool(f.metadata.get("tunable", False)), bool(f.metadata.get("path", False))))
    return specs


_CONVERT = {"real": float, "integer": int, "boolean": bool, "string": str}


class ParamValues:
    """A block's parameter values as an importer sets them, one scalar at a time, then its ``Params``.

    The one place that turns scalar settings (``"T"``, ``"upper[2]"``, the FMI variable names)
    into a ``Params`` instance: the FMU faces and the master's no-FMI mode both use it, so the
    two paths build the same parameters from the same settings. ``values`` maps each field name
    to its value (a list for a vector, so that one element can be set).
    """

    def __init__(self, params_cls: type) -> None:
        self.params_cls = params_cls
        self.specs = param_specs(params_cls)
        self.values: dict[str, Any] = {s.name: (list(s.default) if s.size else s.default) for s in self.specs}
        self._scalar = {n: (s, k) for s in self.specs for k, n in enumerate(s.scalar_names())}

    def set(self, scalar_name: str, value: Any) -> None:
        """Set one scalar (a vector element as ``"name[i]"``, 1-based), converted to its kind."""
        if scalar_name not in self._scalar:
            raise KeyError(f"no parameter {scalar_name!r}; available: {', '.join(self._scalar)}")
        spec, k = self._scalar[scalar_name]
        if spec.size:
            self.values[spec.name][k] = float(value)
        else:
            self.values[spec.name] = _CONVERT[spec.kind](value)

    def params(self) -> Any:
        """The ``Params`` instance of the current values (validated by its ``__post_init__``)."""
        return self.params_cls(**{n: (tuple(v) if isinstance(v, list) else v) for n, v in self.values.items()})

    def snapshot(self) -> dict[str, Any]:
        """A copy of the values (for a saved state)."""
        return {n: (list(v) if isinstance(v, list) else v) for n, v in self.values.items()}

    def restore(self, snapshot: dict[str, Any]) -> None:
        """Put back the values of :meth:`snapshot`."""
        self.values = {n: (list(v) if isinstance(v, list) else v) for n, v in snapshot.items()}


@dataclass(frozen=True)
class _NoParams:
    pass


def name_clashes(cls: type[Block]) -> list[str]:
    """Why the block class ``cls`` cannot be an FMU: each name that two of its variables share (a
    parameter and a port, or two ports). Its FMU would declare two variables of that name (the model
    description is invalid, and a host sets or reads whichever it finds first), and a scenario's
    ``comp.name`` would mean one thing to the master and another to the no-FMI twin."""
    owners: dict[str, list[str]] = {}
    for port in (*cls.INPUTS, *cls.OUTPUTS):
        owners.setdefault(port.name, []).append(f"{port.causality} port")
    for spec in param_specs(cls.Params):
        owners.setdefault(spec.name, []).append("parameter")
    return [f"{name!r} names the {' and the '.join(what)}" for name, what in owners.items() if len(what) > 1]


class Block:
    """Base class of every FMI-free block (see the module docstring for the contract).

    Subclasses set ``INPUTS``, ``OUTPUTS``, ``Params``, ``STATE`` and implement ``reset``,
    ``outputs`` and ``advance``. ``__init__`` stores ``self.p`` (the Params instance) and calls
    ``reset()``.
    """

    INPUTS: ClassVar[tuple[Port, ...]] = ()
    OUTPUTS: ClassVar[tuple[Port, ...]] = ()
    Params: ClassVar[type] = _NoParams
    STATE: ClassVar[tuple[str, ...]] = ()
    #: Short text for the FMU's modelDescription description attribute.
    DESCRIPTION: ClassVar[str] = ""
    #: String parameters that give ports their unit: parameter name -> the ports it sets. Those
    #: ports declare unit "" ("any") in the FMU's modelDescription, which is static; the master
    #: gives them the parameter's value when it loads a scenario (:meth:`port_units`), so that
    #: ``check`` compares the units the scenario gave. "" keeps "any" (docs/fmu-face.md#units).
    UNIT_PARAMS: ClassVar[dict[str, tuple[str, ...]]] = {}
    #: Inputs a scenario may leave unconnected (held at their start value: a reset, a
    #: feed-forward); every other input of a block must be connected or set.
    OPTIONAL_INPUTS: ClassVar[tuple[str, ...]] = ()
    #: The data files the block reads, as paths relative to ``components/`` (a folder stands for
    #: every file in it, e.g. ``"helideck/data"`` with its licence), found at run time through
    #: :func:`components.data_path`. ``make fmus`` bundles these and no other data files into the
    #: block's FMU (tests/core/test_bundle.py checks that each block opens only the files it names).
    DATA_FILES: ClassVar[tuple[str, ...]] = ()

    def __init__(self, params: Any = None, **overrides: Any) -> None:
        if params is None:
            params = self.Params(**overrides)
        elif overrides:
            params = dataclasses.replace(params, **overrides)
        if not isinstance(params, self.Params):
            raise TypeError(f"{type(self).__name__}: params expected {self.Params.__name__}, got {type(params).__name__}")
        # Any: each subclass has its own Params dataclass, which a ClassVar[type] cannot name
        self.p: Any = params
        self.reset()

    # ---- port layout -------------------------------------------------------------------------
    @classmethod
    def n_inputs(cls) -> int:
        return sum(p.size for p in cls.INPUTS)

    @classmethod
    def n_outputs(cls) -> int:
        return sum(p.size for p in cls.OUTPUTS)

    @classmethod
    def slices(cls, which: str = "input") -> dict[str, slice]:
        """Slice of each port in the flat ``u`` (``which="input"``) or ``y`` (``"output"``)."""
        ports = cls.INPUTS if which == "input" else cls.OUTPUTS
        out, i = {}, 0
        for p in ports:
            out[p.name] = slice(i, i + p.size)
            i += p.size
        return out

    @classmethod
    def port_units(cls, params: Any) -> dict[str, str]:
        """Scalar port name -> unit, for the ports whose unit a ``UNIT_PARAMS`` parameter of
        ``params`` sets to a non-empty symbol (the others keep their declared unit)."""
        out: dict[str, str] = {}
        ports = {p.name: p for p in (*cls.INPUTS, *cls.OUTPUTS)}
        for pname, port_names in cls.UNIT_PARAMS.items():
            unit = getattr(params, pname)
            if unit:
                for port in port_names:
                    out.update(dict.fromkeys(ports[port].scalar_names(), unit))
        return out

    @classmethod
    def unused_inputs(cls, params: Any) -> tuple[str, ...]:
        """Input ports that ``params`` leave out of the block's maths (the inputs of a signed sum
        past its signs): the master refuses a connection into one and does not ask for them."""
        return ()

    @classmethod
    def default_inputs(cls) -> np.ndarray:
        return np.array([v for p in cls.INPUTS for v in p.starts()], dtype=float)

    # ---- the verbs -----------------------------------------------------------------------------
    def reset(self) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def outputs(self, t: float, u: np.ndarray) -> np.ndarray:  # pragma: no cover - overridden
        raise NotImplementedError

    def advance(self, t: float, dt: float, u: np.ndarray) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def step(self, t: float, dt: float, u: np.ndarray) -> np.ndarray:
        y = self.outputs(t, u)
        self.advance(t, dt, u)
        return y

    # ---- state save/restore --------------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        """A deep copy of every attribute in ``STATE`` (arrays, floats, RNG generators...)."""
        return {name: copy.deepcopy(getattr(self, name)) for name in self.STATE}

    def set_state(self, state: dict[str, Any]) -> None:
        missing = [n for n in self.STATE if n not in state]
        if missing:
            raise KeyError(f"{type(self).__name__}.set_state: missing {missing}")
        for name in self.STATE:
            setattr(self, name, copy.deepcopy(state[name]))


def check_finite(name: str, value: Any) -> None:
    """Raise ParameterError unless every element of ``value`` is finite."""
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name}: expected finite values, got {value!r}")


def check_finite_number(name: str, value: Any) -> None:
    """Raise ParameterError unless ``value`` is one finite number (a scalar parameter)."""
    if not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ParameterError(f"{name}: expected a finite number, got {value!r}")


def time_slack(t: float) -> float:
    """How far before an event time a block's clock ``t`` still counts as reaching it: the
    master computes t = t0 + k*h, so an event at k*h may be missed by a rounding error."""
    return 1e-12 * max(1.0, abs(t))


def check_unit(name: str, value: Any) -> None:
    """Raise ParameterError unless ``value`` is a unit symbol as FMI writes one ("m", "rad/s",
    "N.m") or "" (any unit): text without spaces or control characters."""
    if not isinstance(value, str) or any(c.isspace() or not c.isprintable() for c in value):
        raise ParameterError(f"{name}: expected a unit symbol such as 'rad' or 'm/s' (no spaces), or '' for any "
                             f"unit, got {value!r}")


def unit_param(ports: str) -> Any:
    """The ``unit`` parameter of a block whose ``ports`` carry one signal's unit (default "",
    any unit: the FMU declares none)."""
    return param("", "", f"unit symbol of {ports} (e.g. 'rad', 'm/s'); '' = any unit, not checked")


def check_count(name: str, value: Any, minimum: int = 1) -> None:
    """Raise ParameterError unless ``value`` is an int >= ``minimum`` (sub-steps, horizons,
    grid sizes, seeds); a bool is not a count."""
    if not isinstance(value, int) or isinstance(value, bool) or value < minimum:
        raise ParameterError(f"{name}: expected an integer >= {minimum}, got {value!r}")


def check_positive(name: str, value: Any, *, allow_zero: bool = False) -> None:
    """Raise ParameterError unless every element of ``value`` is > 0 (or >= 0)."""
    arr = np.asarray(value, dtype=float)
    ok = np.all(arr >= 0) if allow_zero else np.all(arr > 0)
    if not ok or not np.all(np.isfinite(arr)):
        rel = ">= 0" if allow_zero else "> 0"
        raise ParameterError(f"{name}: expected finite values {rel}, got {value!r}")
