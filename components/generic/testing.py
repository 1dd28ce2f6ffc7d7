"""A fault-injection block for testing masters and importers (ours and other tools').

``y = u`` (feedthrough) plus an internal clock ``n_steps``; at the first step starting at or after
``t_fail`` it fails in the chosen way: ``mode = 1`` raises BlockError in ``advance`` (an FMU
returns Discard with the message), ``mode = 2`` makes the output NaN from then on. ``mode = 0``
never fails. ``t_seen`` outputs the last communication point the block was stepped from, so a
test can check the master's t = t0 + k*h exactly.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import Block, BlockError, ParameterError, Port, check_unit, param, unit_param


@dataclass(frozen=True)
class FaultParams:
    t_fail: float = param(1.0, "s", "time from which the block fails")
    mode: int = param(1, "", "0 never fails, 1 raises an error in doStep, 2 outputs NaN")
    unit: str = unit_param("u and y")

    def __post_init__(self):
        check_unit("unit", self.unit)
        if self.mode not in (0, 1, 2):
            raise ParameterError(f"mode: expected 0, 1 or 2, got {self.mode!r}")


class Fault(Block):
    DESCRIPTION = "Fault injection: y = u until t_fail, then an error (mode 1) or NaN (mode 2)"
    Params = FaultParams
    INPUTS = (Port("u", "input", "", "signal passed through", 0.0),)
    OUTPUTS = (
        Port("y", "output", "", "u, or NaN after t_fail in mode 2", 0.0, 1, ("u",)),
        Port("t_seen", "output", "s", "communication point of the last doStep (start of the step)", 0.0, 1, ()),
    )
    STATE = ("broken", "t_last")
    UNIT_PARAMS = {"unit": ("u", "y")}

    def reset(self):
        self.broken = False
        self.t_last = -1.0

    def outputs(self, t, u):
        return np.array([math.nan if self.broken else float(u[0]), self.t_last])

    def advance(self, t, dt, u):
        self.t_last = t
        if self.p.mode and t >= self.p.t_fail:
            if self.p.mode == 1:
                raise BlockError(f"injected failure (t_fail = {self.p.t_fail} s)")
            self.broken = True
