"""Scalar linear blocks: first-order lag, gain, two-input sum.

First-order lag (exact discretisation of T x' = -x + K u over a held input):

    x(t + dt) = x(t) e^{-dt/T} + K u (1 - e^{-dt/T}),   y = x

so its step response is exactly K (1 - e^{-t/T}) at every communication point (the analytic oracle
of the tests). The output depends on the state only (no feedthrough), which makes a lag a legal
place to close a loop.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import Block, ParameterError, Port, check_unit, param, unit_param


@dataclass(frozen=True)
class LagParams:
    T: float = param(1.0, "s", "time constant T > 0")
    K: float = param(1.0, "1", "static gain K")
    x0: float = param(0.0, "", "initial output x(0)")
    unit: str = unit_param("u and y")

    def __post_init__(self):
        check_unit("unit", self.unit)
        if not (self.T > 0 and math.isfinite(self.T)):
            raise ParameterError(f"T: expected a finite time constant > 0 s, got {self.T!r}")
        if not math.isfinite(self.K):
            raise ParameterError(f"K: expected a finite gain, got {self.K!r}")


class Lag(Block):
    """First-order lag T y' = -y + K u (state: ``x``)."""

    DESCRIPTION = "First-order lag T*dy/dt = -y + K*u, exact zero-order-hold discretisation"
    Params = LagParams
    UNIT_PARAMS = {"unit": ("u", "y")}
    INPUTS = (Port("u", "input", "", "input signal", 0.0),)
    OUTPUTS = (Port("y", "output", "", "lag output (state x)", 0.0, 1, ()),)
    STATE = ("x",)

    def reset(self):
        self.x = float(self.p.x0)
        self._dt = None

    def outputs(self, t, u):
        return np.array([self.x])

    def advance(self, t, dt, u):
        if dt != self._dt:
            self._a = math.exp(-dt / self.p.T)
            self._dt = dt
        a = self._a
        self.x = self.x * a + self.p.K * float(u[0]) * (1.0 - a)


@dataclass(frozen=True)
class GainParams:
    k: float = param(1.0, "1", "gain k (y = k*u)", tunable=True)
    unit: str = unit_param("u and y (k is dimensionless: a unit conversion is a connection's linear transformation)")

    def __post_init__(self):
        check_unit("unit", self.unit)


class Gain(Block):
    """Static gain y = k u (direct feedthrough)."""

    DESCRIPTION = "Static gain y = k*u"
    Params = GainParams
    UNIT_PARAMS = {"unit": ("u", "y")}
    INPUTS = (Port("u", "input", "", "input signal", 0.0),)
    OUTPUTS = (Port("y", "output", "", "k*u", 0.0, 1, ("u",)),)

    def reset(self):
        pass

    def outputs(self, t, u):
        return np.array([self.p.k * float(u[0])])

    def advance(self, t, dt, u):
        pass


@dataclass(frozen=True)
class SumParams:
    k1: float = param(1.0, "1", "weight of u1 (y = k1*u1 + k2*u2)")
    k2: float = param(-1.0, "1", "weight of u2 (y = k1*u1 + k2*u2); -1 makes an error signal u1 - u2")
    unit: str = unit_param("u1, u2 and y")

    def __post_init__(self):
        check_unit("unit", self.unit)


class Sum(Block):
    """Weighted two-input sum y = k1 u1 + k2 u2 (direct feedthrough)."""

    DESCRIPTION = "Weighted sum y = k1*u1 + k2*u2"
    Params = SumParams
    UNIT_PARAMS = {"unit": ("u1", "u2", "y")}
    INPUTS = (Port("u1", "input", "", "first input", 0.0), Port("u2", "input", "", "second input", 0.0))
    OUTPUTS = (Port("y", "output", "", "k1*u1 + k2*u2", 0.0, 1, ("u1", "u2")),)

    def reset(self):
        pass

    def outputs(self, t, u):
        return np.array([self.p.k1 * float(u[0]) + self.p.k2 * float(u[1])])

    def advance(self, t, dt, u):
        pass
