"""PID controller with derivative filter, output limits, anti-windup, set-point weighting, reset.

Parallel form on a set-point ``r`` and a measurement ``y`` (Astrom and Hagglund's 2-DOF PID):

    P = Kp (b r - y)
    I = xi,             xi' = Ki (r - y) + w
    D = Kd s / (Tf s + 1) (c r - y)
    v = P + I + D,      u = clip(v, u_min, u_max)

The set-point weights ``b`` and ``c`` (0..1) keep a set-point step out of the proportional and
derivative terms (``c = 0``: no derivative kick); the integral always acts on the whole error,
so the steady state is the same for every weighting. Anti-windup (``anti_windup``):

* ``"clamping"`` (conditional integration): while the output is saturated and the error would
  drive it further into the limit, the integral stops;
* ``"back-calculation"``: ``w = Kt (u - v)`` bleeds the integral while saturated;
* ``"none"``: ``w = 0``, the integral winds up.

Discretisation over a held input: the integral by forward Euler (exact for a constant error:
``I = Ki e t``, the ramp the tests check), the derivative filter's state ``x_f`` (``D = Kd (c r -
y - x_f) / Tf``) by its exact zero-order-hold step. The filter state starts at (and a reset puts
it on) the current ``c r - y``, so neither the start nor a reset kicks the output.

``reset`` >= 0.5 holds the integral at ``i0`` and the derivative filter on its input for as long
as it is high; the output at that communication point is already the reset one (``reset`` has
direct feedthrough, as ``r`` and ``y`` have).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import Block, ParameterError, Port, check_finite_number, check_positive, check_unit, param

ANTI_WINDUP = ("clamping", "back-calculation", "none")
_BIG = 1e30


@dataclass(frozen=True)
class PidParams:
    Kp: float = param(1.0, "", "proportional gain (unit of u per unit of the error)", tunable=True)
    Ki: float = param(0.0, "", "integral gain (unit of u per unit of the error and second)", tunable=True)
    Kd: float = param(0.0, "", "derivative gain (unit of u per unit of the error per second)", tunable=True)
    Tf: float = param(0.01, "s", "time constant of the derivative filter Kd s/(Tf s + 1), > 0")
    b: float = param(1.0, "1", "set-point weight of the proportional term (b r - y)", tunable=True)
    c: float = param(1.0, "1", "set-point weight of the derivative term (c r - y); 0: no derivative kick", tunable=True)
    u_min: float = param(-_BIG, "", "lower output limit")
    u_max: float = param(_BIG, "", "upper output limit")
    anti_windup: str = param("clamping", "", "'clamping' (conditional integration), 'back-calculation' or 'none'")
    Kt: float = param(1.0, "1/s", "back-calculation gain: w = Kt (u - v) (anti_windup = 'back-calculation')")
    i0: float = param(0.0, "", "initial integral term (and its value after a reset)")
    unit: str = param("", "", "unit symbol of u and u_i (e.g. 'N.m'); '' = any unit, not checked")
    unit_in: str = param("", "", "unit symbol of r and y (e.g. 'rad'); '' = any unit, not checked")

    def __post_init__(self):
        for name in ("Kp", "Ki", "Kd", "b", "c", "u_min", "u_max", "i0"):
            check_finite_number(name, getattr(self, name))
        check_positive("Tf", self.Tf)
        check_positive("Kt", self.Kt, allow_zero=True)
        if self.u_min > self.u_max:
            raise ParameterError(f"u_min > u_max: expected u_min <= u_max, got {self.u_min!r} > {self.u_max!r}")
        if self.anti_windup not in ANTI_WINDUP:
            raise ParameterError(f"anti_windup: expected one of {', '.join(ANTI_WINDUP)}, got {self.anti_windup!r}")
        check_unit("unit", self.unit)
        check_unit("unit_in", self.unit_in)


class Pid(Block):
    """2-DOF PID with filtered derivative, output limits, anti-windup and a reset input."""

    DESCRIPTION = "PID with derivative filter, output limits, anti-windup (clamping or back-calculation), set-point weights, reset"
    Params = PidParams
    INPUTS = (
        Port("r", "input", "", "set-point", 0.0),
        Port("y", "input", "", "measurement", 0.0),
        Port("reset", "input", "1", "reset: >= 0.5 holds the integral at i0 and the derivative filter on its input", 0.0),
    )
    OUTPUTS = (
        Port("u", "output", "", "control output clip(P + I + D, u_min, u_max)", 0.0, 1, ("r", "y", "reset")),
        Port("u_i", "output", "", "integral term I (state only)", 0.0, 1, ()),
    )
    STATE = ("xi", "xf", "primed")
    UNIT_PARAMS = {"unit": ("u", "u_i"), "unit_in": ("r", "y")}
    OPTIONAL_INPUTS = ("reset",)

    def reset(self):
        self.xi = float(self.p.i0)
        self.xf = 0.0
        self.primed = False     # the filter state is set on its input at the first step
        self._dt = None

    def on_params_changed(self) -> None:
        self._dt = None     # the filter's step factor exp(-dt/Tf) again; the state is kept

    def _terms(self, u) -> tuple[float, float, float, float, bool]:
        """(v, u, integral, filter state in use, reset?) at the held inputs."""
        p = self.p
        r, y = float(u[0]), float(u[1])
        vd = p.c * r - y
        held = float(u[2]) >= 0.5
        xi = p.i0 if held else self.xi
        xf = vd if (held or not self.primed) else self.xf
        v = p.Kp * (p.b * r - y) + xi + p.Kd * (vd - xf) / p.Tf
        return v, min(max(v, p.u_min), p.u_max), xi, xf, held

    def outputs(self, t, u):
        v, out, xi, _xf, _held = self._terms(u)
        return np.array([out, xi])

    def advance(self, t, dt, u):
        p = self.p
        v, out, xi, xf, held = self._terms(u)
        vd = p.c * float(u[0]) - float(u[1])
        if dt != self._dt:
            self._a = math.exp(-dt / p.Tf)
            self._dt = dt
        self.xf = vd + (xf - vd) * self._a
        self.primed = True
        if held:
            self.xi = p.i0
            return
        rate = p.Ki * (float(u[0]) - float(u[1]))
        if p.anti_windup == "back-calculation":
            rate += p.Kt * (out - v)
        elif p.anti_windup == "clamping" and ((v > p.u_max and rate > 0) or (v < p.u_min and rate < 0)):
            rate = 0.0
        self.xi = xi + dt * rate
