"""Scalar signal sources (time-only outputs, no inputs): constant, step, sine, table.

Table: piecewise-linear interpolation through (t_i, y_i), held constant outside the table; with
4, 8 or 16 breakpoints (``table_4`` ...), shorter tables padded by repeating the last point.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import Block, ParameterError, Port, check_finite_number, check_unit, param, time_slack, unit_param

_OUT = (Port("y", "output", "", "source value at the communication point", 0.0, 1, ()),)


class _Source(Block):
    INPUTS = ()
    OUTPUTS = _OUT
    STATE = ()
    UNIT_PARAMS = {"unit": ("y",)}

    def reset(self):
        pass

    def advance(self, t, dt, u):
        pass


@dataclass(frozen=True)
class ConstantParams:
    value: float = param(0.0, "", "constant output value", tunable=True)
    unit: str = unit_param("y")

    def __post_init__(self):
        check_unit("unit", self.unit)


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
    unit: str = unit_param("y")

    def __post_init__(self):
        check_unit("unit", self.unit)


class Step(_Source):
    DESCRIPTION = "Step source: y = y0 for t < t_step, y1 from t_step on"
    Params = StepParams

    def outputs(self, t, u):
        return np.array([self.p.y1 if t >= self.p.t_step - time_slack(t) else self.p.y0])


@dataclass(frozen=True)
class SineParams:
    amplitude: float = param(1.0, "", "amplitude A")
    frequency: float = param(1.0, "Hz", "frequency f")
    phase: float = param(0.0, "rad", "phase phi")
    offset: float = param(0.0, "", "offset c")
    unit: str = unit_param("y")

    def __post_init__(self):
        check_unit("unit", self.unit)
        for name in ("amplitude", "frequency", "phase", "offset"):
            check_finite_number(name, getattr(self, name))


class Sine(_Source):
    DESCRIPTION = "Sine source y = c + A sin(2 pi f t + phi)"
    Params = SineParams

    def outputs(self, t, u):
        p = self.p
        return np.array([p.offset + p.amplitude * math.sin(2.0 * math.pi * p.frequency * t + p.phase)])


def _make_table(n: int):
    """A piecewise-linear table source with ``n`` breakpoints (an FMU's parameter vectors have a
    fixed size, so the size is part of the block, as for the saturation)."""

    @dataclass(frozen=True)
    class Params:
        times: tuple = param(tuple(float(i) for i in range(n)), "s",
                             f"{n} breakpoint times t_i, non-decreasing (pad by repeating the last breakpoint)")
        values: tuple = param((0.0,) * n, "", f"{n} values y_i at the breakpoints")
        unit: str = unit_param("y")

        def __post_init__(self):
            check_unit("unit", self.unit)
            if len(self.times) != n or len(self.values) != n:
                raise ParameterError(f"times/values: expected {n} values each, got {len(self.times)} and {len(self.values)}")
            if any(b < a for a, b in zip(self.times, self.times[1:])):
                raise ParameterError(f"times: expected non-decreasing breakpoints, got {self.times}")

    class Table(_Source):
        DESCRIPTION = f"Piecewise-linear table source through {n} points (times, values), held outside"

        def reset(self):
            self._t = np.asarray(self.p.times, float)
            self._v = np.asarray(self.p.values, float)

        def outputs(self, t, u):
            return np.array([float(np.interp(t, self._t, self._v))])

    Table.Params = Params
    Table.__name__ = Table.__qualname__ = f"Table{n}"
    Params.__qualname__ = f"Table{n}.Params"
    return Table


Table4 = _make_table(4)
Table8 = _make_table(8)
Table16 = _make_table(16)
