"""Scenario source of the Squid MPC runs (docs/seeds/mpc.md §5): a rectangular pulse (time only).

* pitch set-point: pulse of 0.1 rad from t = 10 s for 100 s (MATLAB scenario "pulse");
* (the unmeasured input disturbance, a step of d_u on dT1 at t = 150 s, uses the generic
  ``step`` source);
* unmeasured output disturbance: pulse of d_y (rad) on the measured theta for 1 s at t = 250 s.

The switching instants compare with a relative tolerance of 1e-12 so that an edge at t = k*h lands on
its tick despite the rounding of t = t0 + k*h. Outputs have no inputs (``depends_on = ()``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from components.core.block import Block, ParameterError, Port, check_finite_number, param, time_slack

_OUT = (Port("y", "output", "", "source value at the communication point (unit of the connected input)",
             0.0, 1, ()),)


@dataclass(frozen=True)
class PulseParams:
    amplitude: float = param(0.1, "", "pulse height added to the offset")
    t_start: float = param(10.0, "s", "pulse start (inclusive)")
    duration: float = param(100.0, "s", "pulse length; the pulse is on for t_start <= t < t_start + duration")
    offset: float = param(0.0, "", "value outside the pulse")

    def __post_init__(self):
        for name in ("amplitude", "t_start", "duration", "offset"):
            check_finite_number(name, getattr(self, name))
        if self.duration <= 0:
            raise ParameterError(f"duration: expected a value > 0, got {self.duration!r}")


class PulseSource(Block):
    """y = offset + amplitude for t_start <= t < t_start + duration, offset otherwise."""

    DESCRIPTION = "Rectangular pulse source (Squid MPC set-point and output-disturbance pulses)"
    INPUTS = ()
    OUTPUTS = _OUT
    Params = PulseParams
    STATE = ()

    def reset(self):
        self._t1 = self.p.t_start + self.p.duration
        self._on = np.array([self.p.offset + self.p.amplitude])
        self._off = np.array([self.p.offset])

    def outputs(self, t, u):
        tol = time_slack(t)
        on = self.p.t_start - tol <= t < self._t1 - tol
        return (self._on if on else self._off).copy()

    def advance(self, t, dt, u):
        pass
