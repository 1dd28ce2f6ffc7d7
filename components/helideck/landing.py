"""Helicopter landing load on the helideck (paper §4, docs/seeds/helideck.md §10).

    d_L = 1 / (a2 s^2 + a1 s + 1) * dbar_L                     (a2 = 0.4 s^2, a1 = 0.5 s)
    dbar_L(t) = sum_j s_j * W * tanh(r (t - t_j)) * 1[t >= t_j]     (W = 4900 N, r = 10 1/s)

W = 500 kg (AR-500B maximum take-off weight, paper Table 4) x 9.8 m/s2. The paper prints a single
landing at t_L = 25 s but its text has the helicopter landing at 6 s; the spec [reconstructed]
parameterises an event list (s_j = +1 landing, -1 take-off). An FMU's interface is fixed at build
time, so the list has four slots; a slot with sign 0 is unused.

d_L is positive down (NED heave axis), the helicopter's weight pressing on the deck.

| port | dir | size | unit | meaning |
|---|---|---|---|---|
| d_l | out | 1 | N | filtered landing load d_L (state only) |
| d_l_bar | out | 1 | N | unfiltered demand dbar_L(t) (time only) |

State ``x`` = [d_L, d_L'] (zero initial); RK4 with dbar_L evaluated at the stage times.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import Block, ParameterError, Port, check_count, param

N_EVENTS = 4


@dataclass(frozen=True)
class HelideckLandingLoadParams:
    weight: float = param(4900.0, "N", "helicopter weight W on the deck after landing (500 kg x 9.8)")
    rate: float = param(10.0, "1/s", "tanh rate r of the touchdown demand")
    a2: float = param(0.4, "s2", "second-order coefficient of the load filter 1/(a2 s^2 + a1 s + 1)")
    a1: float = param(0.5, "s", "first-order coefficient of the load filter")
    event_times: tuple = param((6.0, 50.0, 100.0, 150.0), "s",
                               f"times t_j of up to {N_EVENTS} landing/take-off events")
    event_signs: tuple = param((1.0, 0.0, 0.0, 0.0), "1",
                               "sign s_j of each event: +1 landing, -1 take-off, 0 unused slot")
    n_sub: int = param(1, "1", "RK4 sub-steps per communication step")

    def __post_init__(self):
        for name in ("weight", "rate", "a2", "a1"):
            v = getattr(self, name)
            ok = (v >= 0) if name == "weight" else (v > 0)
            if not (ok and math.isfinite(v)):
                raise ParameterError(f"{name}: expected a finite value {'>= 0' if name == 'weight' else '> 0'}, "
                                     f"got {v!r}")
        if len(self.event_times) != N_EVENTS or len(self.event_signs) != N_EVENTS:
            raise ParameterError(f"event_times/event_signs: expected {N_EVENTS} values each, got "
                                 f"{len(self.event_times)} and {len(self.event_signs)}")
        for s in self.event_signs:
            if s not in (-1.0, 0.0, 1.0):
                raise ParameterError(f"event_signs: expected -1, 0 or +1, got {self.event_signs!r}")
        if not all(math.isfinite(float(t)) for t in self.event_times):
            raise ParameterError(f"event_times: expected finite times, got {self.event_times!r}")
        check_count("n_sub", self.n_sub)


class HelideckLandingLoad(Block):
    """Helicopter landing/take-off load d_L through the paper's second-order filter (state ``x``)."""

    DESCRIPTION = "Helicopter landing load d_L = 1/(0.4 s^2 + 0.5 s + 1) of a tanh touchdown demand (N, +down)"
    Params = HelideckLandingLoadParams
    INPUTS = ()
    OUTPUTS = (
        Port("d_l", "output", "N", "filtered landing load d_L on the heave axis (N, positive down)", 0.0, 1, ()),
        Port("d_l_bar", "output", "N", "unfiltered touchdown demand dbar_L(t) (N, positive down)", 0.0, 1, ()),
    )
    STATE = ("x",)

    def reset(self):
        p = self.p
        self.x = [0.0, 0.0]
        self._events = tuple((float(t), float(s) * p.weight)
                             for t, s in zip(p.event_times, p.event_signs) if s != 0.0)

    def demand(self, t: float) -> float:
        """dbar_L(t) (N)."""
        r = self.p.rate
        d = 0.0
        for tj, wj in self._events:
            if t >= tj:
                d += wj * math.tanh(r * (t - tj))
        return d

    def outputs(self, t, u):
        return np.array((self.x[0], self.demand(t)))

    def advance(self, t, dt, u):
        p = self.p
        inv_a2 = 1.0 / p.a2
        a1 = p.a1
        d, v = self.x
        n = p.n_sub
        h = dt / n
        for i in range(n):
            ts = t + i * h
            w0 = self.demand(ts)
            wm = self.demand(ts + 0.5 * h)
            w1 = self.demand(ts + h)
            # RK4 on d'' = (dbar - a1 d' - d) / a2
            k1d, k1v = v, (w0 - a1 * v - d) * inv_a2
            d2, v2 = d + 0.5 * h * k1d, v + 0.5 * h * k1v
            k2d, k2v = v2, (wm - a1 * v2 - d2) * inv_a2
            d3, v3 = d + 0.5 * h * k2d, v + 0.5 * h * k2v
            k3d, k3v = v3, (wm - a1 * v3 - d3) * inv_a2
            d4, v4 = d + h * k3d, v + h * k3v
            k4d, k4v = v4, (w1 - a1 * v4 - d4) * inv_a2
            d += h / 6.0 * (k1d + 2.0 * k2d + 2.0 * k3d + k4d)
            v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        self.x = [d, v]
