"""One PythonFMU base class for every block (the FMU face).

A generated face module is three lines::

    class auv_plant(BlockSlave):
        BLOCK = AuvPlant            # the FMI-free maths
        BUILD_HASH = "..."          # components.source_hash() when the FMU was built

What this class does, and which PythonFMU defect (docs/fmi-notes.md) each part handles:

* registers every port and parameter of the block as FMI scalars (vector ``x`` -> ``x[1]``...),
  with descriptions, causality and variability (fixed / tunable parameters);
* **D**: ``to_xml`` writes ``UnitDefinitions``, a ``unit`` on every Real that has one, output
  ``dependencies`` from the ports' ``depends_on`` and ``InitialUnknowns``;
* builds the maths object lazily, from the parameter values the importer set, at the latest in
  ``exit_initialization_mode`` (so parameters set by the master take effect); an FMU copy of
  ``export-ssp --inline-parameters`` first takes its defaults from ``resources/`` (core.INLINE_DEFAULTS);
* **A**: never lets a Python exception escape into PythonFMU (that returns fmi2Fatal and makes
  later calls crash the process): every method catches, logs through the FMI logger with status
  Error, remembers the failure, and ``do_step`` returns False (fmi2Discard). The master treats an
  Error-status log message or a Discard as a failure of this component;
* **B**: checks at instantiation that the ``components`` package loaded in this process is the
  one the FMU was built from (source hash), and refuses otherwise with a message saying so;
* **E**: ``_get_fmu_state`` / ``_set_fmu_state`` save the whole block state (``Block.STATE``),
  the held inputs and the parameters, not only registered variables.
"""
from __future__ import annotations

import math
import struct
import sys
from typing import Any, ClassVar
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status

import components
from components import provenance
from components.core.block import Block
from components.fmu.core import FaceCore
from components.fmu.units import unit_definition

__all__ = ["BlockSlave"]


def _compensate_findclass_decref(cls: type) -> None:
    """Work around a reference-count bug of PythonFMU 0.7's binary.

    Its ``findClass`` (run at every ``fmi2Instantiate``, before this constructor) re-executes the
    face module and then ``Py_DECREF``s the module's ``__dict__``, a *borrowed* reference. Each
    instantiation so removes one reference the module owns; once the dict is freed, the next
    instantiation segfaults (a face module without functions of its own crashed on the second
    instantiation). Taking back one reference per binary-created instance keeps the count
    balanced. Only instances created by the binary pass ``logger``, so the builder's own
    in-process instantiation does not take part.
    """
    import ctypes
    import pythonfmu

    if not str(getattr(pythonfmu, "__version__", "")).startswith("0.7"):
        return
    mod = sys.modules.get(cls.__module__)
    if mod is not None:
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(mod.__dict__))


_PARAM_ELEMENT, _PARAM, _INPUT, _OUTPUT = range(4)


def _key(vrs):
    """How a kept run remembers its value references: our export library hands the same tuple
    at every call while the importer sends the same references (kept as it is: found by
    identity), PythonFMU's binary a new list (kept as a copy, compared by value)."""
    return vrs if type(vrs) is tuple else list(vrs)


class _Registration:
    """The variables of one face class, numbered as pythonfmu numbers them (parameters, inputs,
    outputs, in registration order), without getters or setters. Per value reference:
    (variable class, its attributes, which of them are dicts, role, a, b), where a and b are
    what its getter and setter take (a parameter's name, its element index and scalar name; an
    input's or output's position; whether an output is settable)."""

    def __init__(self, first: "BlockSlave") -> None:
        cls = first.BLOCK
        self.entries: list[tuple] = []
        self.units: dict[str, str] = {}
        self.deps: dict[str, tuple[str, ...]] = {}
        # String parameters come last (after the outputs), so a block that gains one (a unit) keeps
        # every other value reference: hosts that hard-code them (a C host, an OSP file) go on working.
        for s in first._specs:
            if s.kind != "string":
                self._add_param(s)
        k = 0
        for port in cls.INPUTS:
            for i, (name, unit) in enumerate(zip(port.scalar_names(), port.units())):
                desc = port.description if port.size == 1 else f"{port.description} (element {i + 1})"
                self._add(Real, name, Fmi2Causality.input, Fmi2Variability.continuous, desc, unit, None, _INPUT, k, None)
                k += 1
        k = 0
        for port in cls.OUTPUTS:
            for i, (name, unit) in enumerate(zip(port.scalar_names(), port.units())):
                desc = port.description if port.size == 1 else f"{port.description} (element {i + 1})"
                # the rule of pythonfmu's register_variable for a variable without a setter
                settable = hasattr(first, name.split(".")[-1])
                self._add(Real, name, Fmi2Causality.output, Fmi2Variability.continuous, desc, unit,
                          Fmi2Initial.calculated, _OUTPUT, k, settable)
                self.deps[name] = port.depends_on or ()
                k += 1
        for s in first._specs:
            if s.kind == "string":
                self._add_param(s)
        # value reference -> position among the inputs / the outputs (-1: not one)
        self.in_k = [e[4] if e[3] == _INPUT else -1 for e in self.entries]
        self.out_k = [e[4] if e[3] == _OUTPUT else -1 for e in self.entries]

    def _add_param(self, s) -> None:
        variability = Fmi2Variability.tunable if s.tunable else Fmi2Variability.fixed
        if s.kind == "real" and s.size:
            for i, name in enumerate(s.scalar_names()):
                self._add(Real, name, Fmi2Causality.parameter, variability, f"{s.description} (element {i + 1})",
                          s.unit, None, _PARAM_ELEMENT, s.name, (i, name))
        else:
            kind = {"real": Real, "integer": Integer, "boolean": Boolean, "string": String}[s.kind]
            self._add(kind, s.name, Fmi2Causality.parameter, variability, s.description, s.unit, None,
                      _PARAM, s.name, None)

    def _add(self, kind, name, causality, variability, description, unit, initial, role, a, b) -> None:
        var = kind(name, causality=causality, variability=variability, description=description, initial=initial)
        var.value_reference = len(self.entries)
        fields = dict(var.__dict__)
        self.entries.append((kind, fields, tuple(k for k, v in fields.items() if type(v) is dict), role, a, b))
        if unit and kind is Real:
            self.units[name] = unit


class BlockSlave(FaceCore, Fmi2Slave):
    """FMI 2.0 co-simulation face of a :class:`Block` (set ``BLOCK`` and ``BUILD_HASH``)."""

    BLOCK: ClassVar[type[Block]]
    BUILD_HASH: ClassVar[str] = ""
    FACE_MODULE = provenance.FMI2_FACE
    _STATUS_ERROR = Fmi2Status.error
    author = "marine-fmu contributors"
    license = "MIT"
    version = components.__version__

    # per-step methods that each face class gets a copy of (FaceCore.__init_subclass__)
    _PER_CLASS_CODE = ("get_real", "set_real", "do_step", "_output_list")

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        if "logger" in kwargs:
            _compensate_findclass_decref(type(self))
        self._init_core()
        self._register()
        self._inline_defaults(kwargs.get("resources"))
        self._check_build_hash()

    # ---- registration ----------------------------------------------------------------------
    # What is the same for every instance of a face class (names, causality, variability,
    # descriptions, units, value references, dependencies, the input/output numbering) is worked
    # out once per class, as variables without getters or setters. An instance copies them and
    # gives each copy getters and setters bound to itself: pythonfmu's constructors were most of
    # the 465 registrations' cost in an AUV run's set-up.
    def _register(self) -> None:
        cls = type(self)
        table = cls.__dict__.get("_REGISTRATION")
        if table is None:
            table = _Registration(self)
            cls._REGISTRATION = table
        self._units, self._deps = table.units, table.deps
        self._in_k, self._out_k = table.in_k, table.out_k
        get_param, set_param, set_input, get_output = self._get_param, self._set_param, self._set_input, self._get_output
        new, vars_ = object.__new__, self.vars
        for vr, (vcls, fields, attrs, role, a, b) in enumerate(table.entries):
            var = new(vcls)
            d = var.__dict__
            d.update(fields)
            for key in attrs:           # pythonfmu's attribute dicts: each instance its own
                d[key] = fields[key].copy()
            if role == _PARAM_ELEMENT:
                var.getter = (lambda n=a, i=b[0]: get_param(n, i))
                var.setter = (lambda v, sn=b[1]: set_param(sn, v))
            elif role == _PARAM:
                var.getter = (lambda n=a: get_param(n))
                var.setter = (lambda v, sn=a: set_param(sn, v))
            elif role == _INPUT:
                var.getter = (lambda k=a: float(self._u[k]))
                var.setter = (lambda v, k=a: set_input(k, v))
            else:
                var.getter = (lambda k=a: get_output(k))
                if b:   # pythonfmu gives a settable output an attribute setter (register_variable)
                    var.setter = (lambda v, n=var.local_name: setattr(self, n, v))
            vars_[vr] = var
        self._set_runs: dict[int, tuple] = {}   # first vr -> (vrs, Struct.pack_into, byte offset)
        self._get_runs: dict[int, tuple] = {}   # first vr -> (vrs, whole list?, first, end)

    # Fast paths. An importer sends the same value-reference lists every step (ours: consecutive
    # inputs in one setReal, consecutive outputs in one getReal). A list that is a run (consecutive
    # references of consecutive inputs, or of outputs) is kept under its first reference once
    # classified: a run of inputs is then packed straight into the held-input array, a run of
    # outputs is one slice of the cached output list. Any other list (any order, repeats,
    # parameters among them) is classified again and served reference by reference at every call;
    # the classification is exact, so the fast paths can never reorder values.
    def _run_of(self, vrs, k_of: list[int]) -> tuple[int, int] | None:
        """(first, end) positions in ``k_of``'s numbering if ``vrs`` are consecutive references
        whose positions are consecutive too (all inputs, or all outputs), else None."""
        n, first = len(vrs), vrs[0]
        if list(vrs) != list(range(first, first + n)) or first < 0 or first + n > len(k_of):
            return None
        ks = [k_of[vr] for vr in vrs]
        if ks[0] < 0 or ks != list(range(ks[0], ks[0] + n)):
            return None
        return ks[0], ks[0] + n

    # The per-step methods are the hit of a kept run and nothing else (every bytecode here runs
    # about 20 times per step of a seven-block loop); what is met first, or is no run, goes on to
    # the _listed methods.
    def get_real(self, vrs):
        try:
            y = self._ylist if self._y_valid or not self._ny else self._output_list()
            if y is None:
                return [math.nan] * len(vrs)
            run = self._get_runs.get(vrs[0]) if vrs else None
            if run is not None and (run[0] is vrs or run[0] == vrs):
                return y if run[1] else y[run[2]:run[3]]
            return self._get_listed(vrs, y)
        except Exception as exc:  # noqa: BLE001 - defect A: logged, never raised into PythonFMU
            self._guard("getReal failed", exc)
            return [math.nan] * len(vrs)

    def _get_listed(self, vrs, y: list[float]) -> list[float]:
        """A getReal list not kept as a run: classified (a run is kept), then served."""
        if not vrs:
            return []
        run = self._run_of(vrs, self._out_k)
        if run is not None:
            whole = run == (0, self._ny)
            self._get_runs[vrs[0]] = (_key(vrs), whole, run[0], run[1])
            return y if whole else y[run[0]:run[1]]
        out_k = self._out_k
        return [y[out_k[vr]] if out_k[vr] >= 0 else float(self.vars[vr].getter()) for vr in vrs]

    def set_real(self, vrs, values):
        try:
            run = self._set_runs.get(vrs[0]) if vrs else None
            if run is not None and (run[0] is vrs or run[0] == vrs):
                # struct's "d" stores the same IEEE double a numpy assignment would, without
                # numpy's per-element type discovery of a list (a wrong count raises, and is logged)
                run[1](self._u, run[2], *values)
                self._y_valid = False
            else:
                self._set_listed(vrs, values)
        except Exception as exc:  # noqa: BLE001 - defect A: logged, never raised into PythonFMU
            self._guard("setReal failed", exc)

    def _set_listed(self, vrs, values) -> None:
        """A setReal list not kept as a run: classified (a run is kept), then stored."""
        if not vrs:
            return
        run = self._run_of(vrs, self._in_k)
        if run is not None:
            if len(values) != len(vrs):
                raise ValueError(f"expected {len(vrs)} values, got {len(values)}")
            entry = (_key(vrs), struct.Struct(f"={len(vrs)}d").pack_into, 8 * run[0])
            self._set_runs[vrs[0]] = entry
            entry[1](self._u, entry[2], *values)  # type: ignore[arg-type]  # an ndarray is a writable buffer
            self._y_valid = False
            return
        in_k, u = self._in_k, self._u
        for vr, v in zip(vrs, values):
            k = in_k[vr]
            if k >= 0:
                u[k] = v
            else:
                var = self.vars[vr]
                if var.setter is None:
                    raise TypeError(f"variable {var.name!r} ({var.causality.name}) cannot be set")
                var.setter(v)
        self._y_valid = False

    def set_integer(self, vrs, values):
        try:
            super().set_integer(vrs, values)
        except Exception as exc:  # noqa: BLE001 - defect A: logged, never raised into PythonFMU
            self._guard("setInteger failed", exc)

    def set_boolean(self, vrs, values):
        try:
            super().set_boolean(vrs, values)
        except Exception as exc:  # noqa: BLE001 - defect A: logged, never raised into PythonFMU
            self._guard("setBoolean failed", exc)

    def set_string(self, vrs, values):
        try:
            super().set_string(vrs, values)
        except Exception as exc:  # noqa: BLE001 - defect A: logged, never raised into PythonFMU
            self._guard("setString failed", exc)

    # ---- FMI life cycle ---------------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._t = float(start_time)

    # do_step is the core's _advance itself: one Python call less per step
    do_step = FaceCore._advance

    def terminate(self):
        pass

    # ---- modelDescription.xml (defect D) -------------------------------------------------------
    def to_xml(self, model_options: dict[str, str] = dict()) -> Element:
        root = super().to_xml(model_options)
        names = [v.name for v in self.vars.values()]
        index = {n: i + 1 for i, n in enumerate(names)}
        # Units: one <Unit> per distinct unit, placed where the schema wants it (before LogCategories).
        used = sorted(set(self._units.values()))
        if used:
            unit_defs = Element("UnitDefinitions")
            for u in used:
                unit_defs.append(unit_definition(u))
            pos = list(root).index(root.find("CoSimulation")) + 1
            root.insert(pos, unit_defs)
        for sv in root.find("ModelVariables"):
            unit = self._units.get(sv.get("name"))
            if unit:
                sv.find("Real").set("unit", unit)
        # Output dependencies and InitialUnknowns, from the ports' depends_on.
        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        inputs_of_port: dict[str, list[str]] = {p.name: p.scalar_names() for p in self.BLOCK.INPUTS}
        outs = [n for n in names if n in self._deps]
        if outs:
            outputs = SubElement(structure, "Outputs")
            for name in outs:
                dep_idx = sorted(index[s] for port in self._deps[name] for s in inputs_of_port[port])
                SubElement(outputs, "Unknown", index=str(index[name]), dependencies=" ".join(map(str, dep_idx)))
            initial = SubElement(structure, "InitialUnknowns")
            for name in outs:
                # Omitted dependencies = may depend on every known at initialisation (parameters too).
                SubElement(initial, "Unknown", index=str(index[name]))
        return root
