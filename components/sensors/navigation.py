"""Navigation sensors: GNSS position, compass and rate gyro, seeded, sampled, quantised.

Each sensor samples its input at t_k = k T_s (the first sample at t = 0; the output is held
between samples, a zero-order hold), and at a sample returns

    y_k = Q(u(t_k) + b_k + v_k),   v_k ~ N(0, sigma^2) white,   Q(x) = q round(x / q) (q = 0: none)

* GNSS (``gnss``, 2 channels north/east): the bias b is a first-order Gauss-Markov process of
  stationary standard deviation sigma_b and time constant T_b (exact discretisation, as the
  current's), starting at ``bias0``; dropouts: a two-state Markov chain per sample (a fix is lost
  with probability ``p_loss``, regained with ``p_recover``) and a scheduled outage
  [t_out_start, t_out_end); while out, the output holds its last value and ``valid`` = 0.
* Compass (``compass``): heading with a random-walk bias b_{k+1} = b_k + sigma_rw sqrt(T_s) w_k,
  the output wrapped to (-pi, pi].
* Gyro (``gyro``): yaw rate with the same random-walk bias.

Draw order per sample, from ``PCG64(seed)``: the noise of each channel, then the bias increment(s),
then (GNSS) the dropout draw, so the same seed and T_s give bit-identical series, independent of
the communication step as long as it divides T_s.

| port | dir | size | unit | meaning |
|---|---|---|---|---|
| pos / psi / r | in | 2 / 1 / 1 | m / rad / rad/s | true value |
| y | out | 2 / 1 / 1 | m / rad / rad/s | measurement |
| valid | out | 1 | 1 | GNSS only: 1 fix, 0 dropout (holding) |
| bias | out | 2 / 1 / 1 | as y | the bias in the latest sample |

The measurement depends on the input (a sample is taken at t). State: ``held``, ``bias``,
``noise`` (drawn ahead for the next sample), ``up``, ``t_next``, ``rng``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import (Block, ParameterError, Port, check_count, check_finite, check_finite_number, param,
                                   time_slack)


def quantise(x: float, q: float) -> float:
    return q * round(x / q) if q > 0 else x


def _check_common(p) -> None:
    for name in ("T_s", "sigma", "resolution"):
        check_finite(name, getattr(p, name))
    if not p.T_s > 0:
        raise ParameterError(f"T_s: expected a sample period > 0 s, got {p.T_s!r}")
    if not np.all(np.asarray(p.sigma, float) >= 0):
        raise ParameterError(f"sigma: expected noise standard deviations >= 0, got {p.sigma!r}")
    if p.resolution < 0:
        raise ParameterError(f"resolution: expected a quantisation step >= 0 (0: none), got {p.resolution!r}")
    check_count("seed", p.seed, 0)


class _Sampled(Block):
    """Sample-and-hold sensor core: subclasses give ``N``, ``_bias_step`` and ``_finish``."""

    N = 1

    def _bias0(self) -> list[float]:  # pragma: no cover - overridden
        raise NotImplementedError

    def _bias_step(self, b: list[float]) -> list[float]:  # pragma: no cover - overridden
        raise NotImplementedError

    def reset(self):
        self.rng = np.random.Generator(np.random.PCG64(self.p.seed))
        self.bias = self._bias0()
        self.held = [float(v) for v in self._start()]
        self.up = True
        self.t_next = 0.0
        self.noise = self._draw_noise()

    def _sigmas(self):
        s = self.p.sigma
        return list(s) if isinstance(s, tuple) else [s] * self.N

    def _draw_noise(self):
        return [sd * float(self.rng.standard_normal()) if sd > 0 else 0.0 for sd in self._sigmas()]

    def _start(self):
        return [0.0] * self.N

    def _sample(self, u):
        q = self.p.resolution
        return [self._finish(quantise(float(u[i]) + self.bias[i] + self.noise[i], q)) for i in range(self.N)]

    def _finish(self, v: float) -> float:
        return v

    def _available(self, t: float) -> bool:
        return True

    def _is_sample(self, t: float) -> bool:
        return t >= self.t_next - time_slack(self.t_next)

    def _current(self, t, u):
        if self._is_sample(t) and self._available(t):
            return self._sample(u), 1.0
        if self._is_sample(t):
            return list(self.held), 0.0
        return list(self.held), (1.0 if self.up else 0.0)

    def advance(self, t, dt, u):
        if not self._is_sample(t):
            return
        y, ok = self._current(t, u)
        self.held = y
        self.up = ok == 1.0
        k = round(self.t_next / self.p.T_s) + 1
        while k * self.p.T_s < t + dt - time_slack(t + dt):   # a step longer than T_s skips samples
            k += 1
        self.t_next = k * self.p.T_s
        self.noise = self._draw_noise()
        self.bias = self._bias_step(self.bias)
        self._after_sample()

    def _after_sample(self) -> None:
        pass


@dataclass(frozen=True)
class GnssParams:
    T_s: float = param(1.0, "s", "sample period (1 Hz receiver)")
    sigma: tuple = param((0.5, 0.5), "m", "white noise standard deviation [north, east]")
    sigma_b: tuple = param((1.0, 1.0), "m", "stationary standard deviation of the Gauss-Markov bias")
    T_b: float = param(600.0, "s", "bias time constant")
    bias0: tuple = param((0.0, 0.0), "m", "initial bias [north, east]")
    p_loss: float = param(0.0, "1", "probability per sample of losing the fix")
    p_recover: float = param(0.2, "1", "probability per sample of regaining it")
    t_out_start: float = param(-1.0, "s", "scheduled outage start (< 0: none)")
    t_out_end: float = param(-1.0, "s", "scheduled outage end")
    resolution: float = param(0.0, "m", "quantisation step (0: none)")
    seed: int = param(1, "1", "seed of the PCG64 generator")

    def __post_init__(self):
        _check_common(self)
        for name in ("sigma", "sigma_b", "bias0"):
            if len(getattr(self, name)) != 2:
                raise ParameterError(f"{name}: expected 2 values (north, east), got {len(getattr(self, name))}")
            check_finite(name, getattr(self, name))
        if not all(v >= 0 for v in self.sigma_b):
            raise ParameterError(f"sigma_b: expected standard deviations >= 0, got {self.sigma_b!r}")
        for name in ("T_b", "p_loss", "p_recover", "t_out_start", "t_out_end"):
            check_finite_number(name, getattr(self, name))
        if not self.T_b > 0:
            raise ParameterError(f"T_b: expected a bias time constant > 0 s, got {self.T_b!r}")
        for name in ("p_loss", "p_recover"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ParameterError(f"{name}: expected a probability in [0, 1], got {getattr(self, name)!r}")
        if self.t_out_start >= 0 and not self.t_out_end > self.t_out_start:
            raise ParameterError(f"t_out_end: expected an outage end > t_out_start = {self.t_out_start!r}, "
                                 f"got {self.t_out_end!r}")


class Gnss(_Sampled):
    """GNSS position: white noise, Gauss-Markov bias, Markov and scheduled dropouts holding the last fix."""

    DESCRIPTION = "GNSS position [north, east]: noise, Gauss-Markov bias, dropouts holding the last fix, seeded"
    Params = GnssParams
    N = 2
    INPUTS = (Port("pos", "input", "m", "true position [north, east]", 0.0, 2),)
    OUTPUTS = (
        Port("y", "output", "m", "measured position [north, east] (held between samples and in dropouts)",
             0.0, 2, ("pos",)),
        Port("valid", "output", "1", "1: a fix at the latest sample, 0: dropout (holding)", 1.0, 1, ()),
        Port("bias", "output", "m", "bias in the latest sample [north, east]", 0.0, 2, ()),
    )
    STATE = ("held", "bias", "noise", "up", "t_next", "rng", "markov_up")

    def reset(self):
        self.markov_up = True
        super().reset()

    def _bias0(self):
        return [float(v) for v in self.p.bias0]

    def _bias_step(self, b):
        a = math.exp(-self.p.T_s / self.p.T_b)
        return [a * b[i] + self.p.sigma_b[i] * math.sqrt(1.0 - a * a) * float(self.rng.standard_normal())
                if self.p.sigma_b[i] > 0 else a * b[i] for i in range(2)]

    def _available(self, t):
        p = self.p
        scheduled = p.t_out_start >= 0 and p.t_out_start - time_slack(t) <= t < p.t_out_end - time_slack(t)
        return self.markov_up and not scheduled

    def _after_sample(self):
        p = self.p
        if p.p_loss > 0 or not self.markov_up:
            draw = float(self.rng.uniform())
            self.markov_up = draw >= p.p_loss if self.markov_up else draw < p.p_recover

    def outputs(self, t, u):
        y, ok = self._current(t, u)
        return np.array([*y, ok, *self.bias])


def _heading_params(unit: str, what: str, sigma_default: float, rw_default: float):
    rw_unit = "rad/s0.5" if unit == "rad" else "rad/s1.5"

    @dataclass(frozen=True)
    class Params:
        T_s: float = param(0.1, "s", "sample period")
        sigma: float = param(sigma_default, unit, "white noise standard deviation")
        sigma_rw: float = param(rw_default, rw_unit, "bias random-walk intensity: the bias's standard deviation "
                                "grows as sigma_rw sqrt(t)")
        bias0: float = param(0.0, unit, "initial bias")
        resolution: float = param(0.0, unit, "quantisation step (0: none)")
        seed: int = param(1, "1", "seed of the PCG64 generator")

        def __post_init__(self):
            _check_common(self)
            for name in ("sigma_rw", "bias0"):
                check_finite_number(name, getattr(self, name))
            if self.sigma_rw < 0:
                raise ParameterError(f"sigma_rw: expected a random-walk intensity >= 0, got {self.sigma_rw!r}")

    Params.__doc__ = f"{what} sensor parameters"
    return Params


class _BiasWalk(_Sampled):
    def _bias0(self):
        return [float(self.p.bias0)]

    def _bias_step(self, b):
        if self.p.sigma_rw == 0:
            return b
        return [b[0] + self.p.sigma_rw * math.sqrt(self.p.T_s) * float(self.rng.standard_normal())]

    def outputs(self, t, u):
        y, _ = self._current(t, u)
        return np.array([y[0], self.bias[0]])


class Compass(_BiasWalk):
    """Compass heading: white noise, random-walk bias, quantisation, wrapped to (-pi, pi]."""

    DESCRIPTION = "Compass heading: noise, random-walk bias, quantisation, sample-and-hold, wrapped, seeded"
    Params = _heading_params("rad", "Compass", 0.002, 1e-5)
    INPUTS = (Port("psi", "input", "rad", "true heading", 0.0),)
    OUTPUTS = (Port("y", "output", "rad", "measured heading in (-pi, pi]", 0.0, 1, ("psi",)),
               Port("bias", "output", "rad", "bias in the latest sample", 0.0, 1, ()))
    STATE = ("held", "bias", "noise", "up", "t_next", "rng")

    def _finish(self, v):
        return math.atan2(math.sin(v), math.cos(v))


class Gyro(_BiasWalk):
    """Rate gyro: white noise, random-walk bias, quantisation."""

    DESCRIPTION = "Rate gyro (yaw rate): noise, random-walk bias, quantisation, sample-and-hold, seeded"
    Params = _heading_params("rad/s", "Gyro", 1e-4, 1e-6)
    INPUTS = (Port("r", "input", "rad/s", "true yaw rate", 0.0),)
    OUTPUTS = (Port("y", "output", "rad/s", "measured yaw rate", 0.0, 1, ("r",)),
               Port("bias", "output", "rad/s", "bias in the latest sample", 0.0, 1, ()))
    STATE = ("held", "bias", "noise", "up", "t_next", "rng")
