"""Scalar integrator, rate limiter, dead band and quantiser.

* ``integrator``: ``y = x``, ``x' = k u``, with ``x`` kept in ``[lower, upper]``. Stepped by
  ``x(t + dt) = clip(x(t) + k u dt, lower, upper)``, exact for the held (constant) input: a
  ramp ``k u t`` at every communication point. ``reset`` >= 0.5 puts ``x`` back to ``x0`` (at
  the next communication point: the output is the state, no feedthrough, so an integrator may
  close a loop).
* ``rate_limiter``: a rate-limited actuator: the output moves towards the input at most at
  ``rising`` (up) or ``falling`` (down) units per second: ``y(t + dt) = y + clip(u - y,
  -falling dt, rising dt)``. The output is the state (no feedthrough): a step into it is the
  ramp of slope ``rising`` exactly.
* ``dead_band``: ``y = 0`` for ``lower <= u <= upper``, ``u - upper`` above, ``u - lower`` below.
* ``quantiser``: ``y = q floor(u / q + 1/2)`` (to the nearest multiple of ``q``, halves up).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import (Block, ParameterError, Port, check_finite_number, check_positive, check_unit,
                                   param, unit_param)

_BIG = 1e30


@dataclass(frozen=True)
class IntegratorParams:
    k: float = param(1.0, "", "gain: x' = k u (unit of y per unit of u and second)")
    x0: float = param(0.0, "", "initial output (and the output after a reset)")
    lower: float = param(-_BIG, "", "lower limit of the output")
    upper: float = param(_BIG, "", "upper limit of the output")
    unit: str = unit_param("y")
    unit_in: str = param("", "", "unit symbol of u (the unit of y per second for k = 1); '' = any unit")

    def __post_init__(self):
        for name in ("k", "x0", "lower", "upper"):
            check_finite_number(name, getattr(self, name))
        if not self.lower <= self.x0 <= self.upper:
            raise ParameterError(f"x0: expected lower <= x0 <= upper, got {self.lower!r} <= {self.x0!r} <= {self.upper!r}")
        check_unit("unit", self.unit)
        check_unit("unit_in", self.unit_in)


class Integrator(Block):
    DESCRIPTION = "Integrator y' = k u with output limits and a reset input (exact for a held input)"
    Params = IntegratorParams
    INPUTS = (Port("u", "input", "", "signal to integrate", 0.0),
              Port("reset", "input", "1", "reset: >= 0.5 puts the output back to x0 at the next point", 0.0))
    OUTPUTS = (Port("y", "output", "", "the integral x (state only)", 0.0, 1, ()),)
    STATE = ("x",)
    UNIT_PARAMS = {"unit": ("y",), "unit_in": ("u",)}
    OPTIONAL_INPUTS = ("reset",)

    def reset(self):
        self.x = float(self.p.x0)

    def outputs(self, t, u):
        return np.array([self.x])

    def advance(self, t, dt, u):
        p = self.p
        if float(u[1]) >= 0.5:
            self.x = float(p.x0)
            return
        self.x = min(max(self.x + p.k * float(u[0]) * dt, p.lower), p.upper)


@dataclass(frozen=True)
class RateLimiterParams:
    rising: float = param(1.0, "", "largest rate up, > 0 (unit of y per second)")
    falling: float = param(1.0, "", "largest rate down, > 0 (unit of y per second, a magnitude)")
    y0: float = param(0.0, "", "initial output")
    unit: str = unit_param("u and y")

    def __post_init__(self):
        check_positive("rising", self.rising)
        check_positive("falling", self.falling)
        check_finite_number("y0", self.y0)
        check_unit("unit", self.unit)


class RateLimiter(Block):
    DESCRIPTION = "Rate limiter: the output follows the input at most at the rising/falling rates (state only)"
    Params = RateLimiterParams
    INPUTS = (Port("u", "input", "", "commanded signal", 0.0),)
    OUTPUTS = (Port("y", "output", "", "rate-limited signal (state only)", 0.0, 1, ()),)
    STATE = ("x",)
    UNIT_PARAMS = {"unit": ("u", "y")}

    def reset(self):
        self.x = float(self.p.y0)

    def outputs(self, t, u):
        return np.array([self.x])

    def advance(self, t, dt, u):
        d = float(u[0]) - self.x
        self.x += min(max(d, -self.p.falling * dt), self.p.rising * dt)


@dataclass(frozen=True)
class DeadBandParams:
    lower: float = param(-1.0, "", "lower edge of the dead band")
    upper: float = param(1.0, "", "upper edge of the dead band")
    unit: str = unit_param("u and y")

    def __post_init__(self):
        check_finite_number("lower", self.lower)
        check_finite_number("upper", self.upper)
        if self.lower > self.upper:
            raise ParameterError(f"lower > upper: expected lower <= upper, got {self.lower!r} > {self.upper!r}")
        check_unit("unit", self.unit)


class DeadBand(Block):
    DESCRIPTION = "Dead band: y = 0 inside [lower, upper], u - upper above, u - lower below"
    Params = DeadBandParams
    INPUTS = (Port("u", "input", "", "input signal", 0.0),)
    OUTPUTS = (Port("y", "output", "", "u outside the band, shifted by its edge; 0 inside", 0.0, 1, ("u",)),)
    UNIT_PARAMS = {"unit": ("u", "y")}

    def reset(self):
        pass

    def outputs(self, t, u):
        x = float(u[0])
        p = self.p
        return np.array([x - p.upper if x > p.upper else (x - p.lower if x < p.lower else 0.0)])

    def advance(self, t, dt, u):
        pass


@dataclass(frozen=True)
class QuantiserParams:
    q: float = param(1.0, "", "quantisation interval q > 0")
    unit: str = unit_param("u and y")

    def __post_init__(self):
        check_positive("q", self.q)
        check_unit("unit", self.unit)


class Quantiser(Block):
    DESCRIPTION = "Quantiser: y = q floor(u/q + 1/2), the nearest multiple of q"
    Params = QuantiserParams
    INPUTS = (Port("u", "input", "", "input signal", 0.0),)
    OUTPUTS = (Port("y", "output", "", "u rounded to the nearest multiple of q", 0.0, 1, ("u",)),)
    UNIT_PARAMS = {"unit": ("u", "y")}

    def reset(self):
        pass

    def outputs(self, t, u):
        q = self.p.q
        return np.array([q * math.floor(float(u[0]) / q + 0.5)])

    def advance(self, t, dt, u):
        pass
