"""Transport delay y(t) = u(t - T) of a zero-order-held input (1 or 3 channels).

The master holds each input over its communication step, so u(t - T) is the input set at the
latest communication point t_i <= t - T (exactly: when T is a multiple m of the step, y_k =
u_{k-m}, the tests' oracle), and ``y0`` before the first one. T > 0, so the output depends on past
inputs only: a delay is a legal place to close a loop. The history kept is what t - T can still
reach (older points are dropped as time passes).

| port | dir | size | unit | meaning |
|---|---|---|---|---|
| u | in | 1 / 3 | (any) | input |
| y | out | 1 / 3 | (as u) | u(t - T) |

State: ``times``, ``values`` (the history).
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np

from components.core.block import Block, ParameterError, Port, check_finite, param, time_slack


def _delay(n: int):
    @dataclass(frozen=True)
    class Params:
        T: float = param(1.0, "s", "delay T > 0")
        y0: tuple = param((0.0,) * n, "", f"output before t = T ({n} values)")

        def __post_init__(self):
            check_finite("T", self.T)
            if not self.T > 0:
                raise ParameterError(f"T: expected a delay > 0 s, got {self.T!r}")
            if len(self.y0) != n:
                raise ParameterError(f"y0: expected {n} values, got {len(self.y0)}")
            check_finite("y0", self.y0)

    class Delay(Block):
        DESCRIPTION = f"Transport delay y(t) = u(t - T) of a zero-order-held input ({n} channel{'s' * (n > 1)})"
        INPUTS = (Port("u", "input", "", "input", 0.0, n),)
        OUTPUTS = (Port("y", "output", "", "u(t - T)", 0.0, n, ()),)
        STATE = ("times", "values")

        def reset(self):
            self.times: list[float] = []
            self.values: list[list[float]] = []

        def outputs(self, t, u):
            target = t - self.p.T
            i = bisect.bisect_right(self.times, target + time_slack(target)) - 1
            return np.array(self.values[i] if i >= 0 else self.p.y0, dtype=float)

        def advance(self, t, dt, u):
            self.times.append(float(t))
            self.values.append([float(v) for v in u])
            # keep the latest point at or before the earliest time still reachable, t + dt - T
            reach = t + dt - self.p.T
            i = bisect.bisect_right(self.times, reach + time_slack(reach)) - 1
            if i > 0:
                del self.times[:i]
                del self.values[:i]

    Delay.Params = Params
    Params.__qualname__ = f"TransportDelay{n if n > 1 else ''}.Params"
    return Delay


TransportDelay = _delay(1)
TransportDelay.__name__ = TransportDelay.__qualname__ = "TransportDelay"
TransportDelay3 = _delay(3)
TransportDelay3.__name__ = TransportDelay3.__qualname__ = "TransportDelay3"
