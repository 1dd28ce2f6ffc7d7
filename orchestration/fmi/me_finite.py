"""The NaN/Inf guard of a model-exchange FMU (orchestration/fmi/model_exchange.py): every
derivative and event indicator the solver is given is checked, and a NaN or Inf is named by its
variable, element by element for an FMI 3 array, at the sizes its structural parameters give."""
from __future__ import annotations

import math
from typing import Any

from orchestration.errors import SimulationError
from orchestration.fmi.arrays import element_names


class NonFinite(SimulationError):
    """A derivative or event indicator is NaN or Inf (``time``: where the solver evaluated it)."""


class _Finite:
    """The NaN/Inf check of a model's derivatives and event indicators, naming the variable: the
    derivative and its state from the model description's ``<Derivatives>``; an event indicator by
    its variable (FMI 3) or its number (FMI 2 gives them no names). Without it CVode reports a NaN
    derivative as "mxstep steps taken" or an error-test failure, naming nothing.

    An FMI 3 array derivative (or indicator) is one variable for all its elements: each element
    is named ``der(x)[2]`` (of the state ``x[2]``), with the array's sizes from its dimensions, a
    structural parameter's at the value set (:meth:`resize`). Where the elements do not add up to
    the FMU's count, the states and indicators are named by number only, never by a neighbour's name."""

    def __init__(self, md, name: str) -> None:
        self.name = name
        self._ders = []
        for d in getattr(md, "derivatives", None) or []:
            var = getattr(d, "variable", d)
            state = getattr(var, "derivative", None)
            self._ders.append((var.name, getattr(state, "name", None), _dims(var)))
        self._zs = [(getattr(var, "name", None), _dims(var))
                    for var in (getattr(z, "variable", z) for z in (getattr(md, "eventIndicators", None) or []))]
        self._starts = {v.valueReference: v.start for v in getattr(md, "modelVariables", None) or []}
        self.resize(int(md.numberOfContinuousStates), int(md.numberOfEventIndicators))

    def resize(self, nx: int, nz: int, sizes: dict[int, Any] | None = None) -> None:
        """Check ``nx`` derivatives and ``nz`` indicators: the counts the FMU gives once its
        structural parameters are set (``sizes``: their values by value reference), where the model
        description's are for their start values (checking more read past the solver's buffer,
        and found NaN there now and then)."""
        self.nx, self.nz = int(nx), int(nz)
        known = {**self._starts, **(sizes or {})}
        ders = _elements([(dname, dims) for dname, _s, dims in self._ders], known, self.nx)
        states = _elements([(sname, dims) for _d, sname, dims in self._ders], known, self.nx)
        self.ders = list(zip(ders, states)) if ders else []
        self.zs = _elements(self._zs, known, self.nz)

    def derivatives(self, t: float, values) -> None:
        for i in range(self.nx):
            v = values[i]
            if not math.isfinite(v):
                dname, state = self.ders[i] if i < len(self.ders) else (None, None)
                what = f"the derivative {dname}" + (f" (of the state {state})" if state else "") if dname \
                    else f"the derivative of continuous state {i + 1} of {self.nx}"
                raise NonFinite(self.name, float(t), f"{what} is {v} (NaN/Inf)", dname)

    def indicators(self, t: float, values) -> None:
        for i in range(self.nz):
            v = values[i]
            if not math.isfinite(v):
                zname = self.zs[i] if i < len(self.zs) else None
                what = f"the event indicator {zname}" if zname else f"event indicator {i + 1} of {self.nz}"
                raise NonFinite(self.name, float(t), f"{what} is {v} (NaN/Inf)", zname)

    def indicator_name(self, i: int) -> str:
        z = self.zs[i] if i < len(self.zs) else None
        return f"the event indicator {z}" if z else f"event indicator {i + 1} of {self.nz}"


def _dims(var) -> list[tuple[int | None, int | None]]:
    """A variable's dimensions as FMPy reads them: (fixed size, or the value reference of the
    variable that gives it)."""
    return [(getattr(d, "start", None), getattr(d, "valueReference", None)) for d in getattr(var, "dimensions", None) or []]


def _elements(specs: list, known: dict[int, Any], count: int) -> list:
    """The names of the scalars of ``specs`` ((name, dimensions) in order; a None name stays None
    for each of its elements), or [] where their sizes cannot be had or do not add up to ``count``."""
    out: list = []
    for name, dims in specs:
        shape = []
        for start, vr in dims:
            size = start if start is not None else known.get(vr)
            if isinstance(size, str) and size.strip().isdigit():    # FMPy keeps start values as text
                size = int(size)
            if isinstance(size, bool) or not isinstance(size, int) or size < 0:
                return []
            shape.append(size)
        out += [name] if not shape else [None if name is None else e for e in element_names(name, tuple(shape))]
    return out if len(out) == count else []
