"""Scalar signal sources (time-only outputs, no inputs): constant, step, sine, table.

Table: piecewise-linear interpolation through (t_i, y_i), held constant outside the table.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import Block, ParameterError, Port, param

_OUT = (Port("y", "output", "", "source value at the communication point", 0.0, 1, ()),)


class _Source(Block):
    INPUTS = ()
    OUTPUTS = _OUT
    STATE = ()

    def reset(self):
        pass

    def advance(self, t, dt, u):
        pass


@dataclass(frozen=True)
class ConstantParams:
    value: float = param(0.0, "", "constant output value", tunable=True)


class Constant(_Source):
    DESCRIPTION = "Constant source y = value"
    Params = ConstantParams

    def outputs(self, t, u):
        return np.array([self.p.value])


@dataclass(frozen=True)
class StepParams:
    t_step: float = param(1.0, "s", "time of the step")
    y0: float = param(0.0, "", "value before t_step")
    y1: float = param(1.0, "", "value from t_step on")


class Step(_Source):
    DESCRIPTION = "Step source: y = y0 for t < t_step, y1 from t_step on"
    Params = StepParams

    def outputs(self, t, u):
        # A small tolerance so that t_step = k*h lands on the tick despite t = t0 + k*h rounding.
        return np.array([self.p.y1 if t >= self.p.t_step - 1e-12 * max(1.0, abs(t)) else self.p.y0])


@dataclass(frozen=True)
class SineParams:
    amplitude: float = param(1.0, "", "amplitude A")
    frequency: float = param(1.0, "Hz", "frequency f")
    phase: float = param(0.0, "rad", "phase phi")
    offset: float = param(0.0, "", "offset c")

    def __post_init__(self):
        for name in ("amplitude", "frequency", "phase", "offset"):
            if not math.isfinite(getattr(self, name)):
                raise ParameterError(f"{name}: expected a finite number, got {getattr(self, name)!r}")


class Sine(_Source):
    DESCRIPTION = "Sine source y = c + A sin(2 pi f t + phi)"
    Params = SineParams

    def outputs(self, t, u):
        p = self.p
        return np.array([p.offset + p.amplitude * math.sin(2.0 * math.pi * p.frequency * t + p.phase)])


@dataclass(frozen=True)
class TableParams:
    times: tuple = param((0.0, 1.0), "s", "breakpoint times t_i, strictly increasing")
    values: tuple = param((0.0, 1.0), "", "values y_i at the breakpoints")

    def __post_init__(self):
        if len(self.times) != len(self.values) or len(self.times) < 1:
            raise ParameterError(f"times/values: expected equal non-zero lengths, got {len(self.times)} and {len(self.values)}")
        if any(b <= a for a, b in zip(self.times, self.times[1:])):
            raise ParameterError(f"times: expected strictly increasing breakpoints, got {self.times}")


class Table(_Source):
    DESCRIPTION = "Piecewise-linear table source through (times, values), held outside"
    Params = TableParams

    def reset(self):
        self._t = np.asarray(self.p.times, float)
        self._v = np.asarray(self.p.values, float)

    def outputs(self, t, u):
        return np.array([float(np.interp(t, self._t, self._v))])
