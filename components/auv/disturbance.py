"""External disturbance wrench, boundary-violation pulse and seeded noise (docs/seeds/auv.md §1.4, §1.5, §5.4).

    tau_d(t) = a * sin(w t + phase) + offset  (element-wise)   + pulse * [t_on <= t < t_off]
               + w_k (noise, when noise_target = 0)

[reconstructed] defaults (docs/seeds/auv.md §1.4), N.m then N:
``[2 sin 0.2t, 2 cos 0.2t, 2 sin 0.3t, 20 sin 0.1t + 10, 20 cos 0.1t, 15 sin 0.2t]``.
Case 2's pulse is ``pulse = [100, -100, 100, 0, 0, 0]`` on ``[15, 15.5)`` s (docs/seeds/auv.md §5.4).

Noise (docs/seeds/auv.md §1.5, Case 1 only): one sample w_k ~ N(0, diag(noise_std^2)) per communication
interval, drawn from a PCG64 generator seeded by ``seed`` in ``reset`` (first interval) and in
``advance`` (the next interval), never in ``outputs``: the same seed gives bit-identical runs.
``noise_target = 0`` adds it to tau_d (N.m, N: the spec's default reading), ``1`` puts it on
``xi_noise`` instead (rad/s, m/s: velocity measurement noise, wire to the plant's xi_noise).
Both outputs depend on time and state only.

State: ``_w`` (the current noise sample, 6 floats), ``_rng`` (numpy Generator).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import Block, ParameterError, Port, check_count, check_finite, check_positive, param

from .model import grid_time

__all__ = ["AuvDisturbance"]

_W = "[torque Mx, My, Mz (N.m); force Fx, Fy, Fz (N)] in body axes"


class AuvDisturbance(Block):
    """Sinusoidal disturbance wrench plus optional pulse and seeded Gaussian noise."""

    DESCRIPTION = "AUV external disturbance wrench (sinusoids + pulse) and seeded white noise (docs/seeds/auv.md §1.4-1.5)"

    @dataclass(frozen=True)
    class Params:
        amplitude: tuple = param((2.0, 2.0, 2.0, 20.0, 20.0, 15.0), "",
                                 "sinusoid amplitudes a_i, " + _W + " [reconstructed]")
        frequency: tuple = param((0.2, 0.2, 0.3, 0.1, 0.1, 0.2), "rad/s", "sinusoid angular frequencies w_i")
        phase: tuple = param((0.0, 1.5707963267948966, 0.0, 0.0, 1.5707963267948966, 0.0), "rad",
                             "sinusoid phases (pi/2 turns sin into cos)")
        offset: tuple = param((0.0, 0.0, 0.0, 10.0, 0.0, 0.0), "", "constant offsets, " + _W)
        pulse: tuple = param((0.0,) * 6, "", "pulse wrench added on [pulse_start, pulse_stop), " + _W
                             + " (Case 2: [100, -100, 100, 0, 0, 0])")
        pulse_start: float = param(15.0, "s", "pulse start time")
        pulse_stop: float = param(15.5, "s", "pulse end time (exclusive)")
        noise_std: tuple = param((0.0,) * 6, "",
                                 "noise standard deviation per channel (Case 1: 1 = unit variance), "
                                 "units of the target channel")
        noise_target: int = param(0, "1", "0: noise added to tau_d (wrench); 1: noise on xi_noise (velocity)")
        seed: int = param(0, "1", "seed of the PCG64 noise generator")

        def __post_init__(self) -> None:
            for name in ("amplitude", "frequency", "phase", "offset", "pulse", "noise_std"):
                v = getattr(self, name)
                if len(v) != 6:
                    raise ParameterError(f"{name}: expected 6 values, got {len(v)}")
                check_finite(name, v)
            check_positive("noise_std", self.noise_std, allow_zero=True)
            check_finite("pulse_start", self.pulse_start)
            check_finite("pulse_stop", self.pulse_stop)
            if self.pulse_stop < self.pulse_start:
                raise ParameterError(f"pulse_stop: expected >= pulse_start = {self.pulse_start}, "
                                     f"got {self.pulse_stop}")
            if self.noise_target not in (0, 1):
                raise ParameterError(f"noise_target: expected 0 (wrench) or 1 (velocity), got {self.noise_target!r}")
            check_count("seed", self.seed, 0)

    INPUTS = ()
    OUTPUTS = (
        Port("tau_d", "output", ("N.m",) * 3 + ("N",) * 3,
             "disturbance wrench acting on the vehicle (incl. noise when noise_target = 0), " + _W, size=6,
             depends_on=()),
        Port("xi_noise", "output", ("rad/s",) * 3 + ("m/s",) * 3,
             "velocity measurement noise [p, q, r (rad/s); u, v, w (m/s)] (0 unless noise_target = 1)",
             size=6, depends_on=()),
    )
    STATE = ("_w", "_rng")

    def reset(self) -> None:
        self._rng = np.random.Generator(np.random.PCG64(self.p.seed))
        self._std = np.asarray(self.p.noise_std, dtype=float)
        self._noisy = bool(np.any(self._std > 0))
        self._w = self._draw()
        self._y = np.zeros(12)

    def _draw(self) -> np.ndarray:
        if not self._noisy:
            return np.zeros(6)
        return self._std * self._rng.standard_normal(6)

    def outputs(self, t: float, u: np.ndarray) -> np.ndarray:
        t = grid_time(t)
        p = self.p
        y = self._y
        a, w, ph, off = p.amplitude, p.frequency, p.phase, p.offset
        for i in range(6):
            y[i] = a[i] * math.sin(w[i] * t + ph[i]) + off[i]
        # half-ns tolerance: k h is not exact in binary, the pulse must cover the [start, stop) samples
        if p.pulse_start - 5e-10 <= t < p.pulse_stop - 5e-10:
            y[0:6] += p.pulse
        if p.noise_target == 0:
            y[0:6] += self._w
            y[6:12] = 0.0
        else:
            y[6:12] = self._w
        return y.copy()

    def advance(self, t: float, dt: float, u: np.ndarray) -> None:
        self._w = self._draw()
