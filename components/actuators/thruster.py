"""Thrusters: first-order shaft dynamics with rate and magnitude limits, thrust K n|n|, azimuth.

Shaft (the first-order propeller-speed model of Fossen 2021, with the limits of a real drive):

    T_n n' = sat_n(n_c) - n,   |n'| <= n_dot_max,   sat_n = clip to [-n_max, n_max]

integrated *exactly* over a step with the command held: the error e = r - n (r = sat_n(n_c))
first closes at the rate limit, n' = sign(e) n_dot_max, while |e| > T_n n_dot_max, and then decays
as e(t) = e_1 exp(-t / T_n) (:func:`rate_limited_lag`). Thrust F = K n|n| [N] (the quadratic
open-water law at zero advance speed; K > 0 in N/(rad/s)^2 for n in rad/s).

The thruster sits at (l_x, l_y) in body axes (forward, starboard) and pushes along the angle
alpha from the x axis (fixed for a ``thruster``: 0 main propeller, pi/2 tunnel thruster), so
its load on the vessel is

    tau = F [cos alpha, sin alpha, l_x sin alpha - l_y cos alpha]   ([X N, Y N, N N.m])

The ``azimuth_thruster`` turns alpha towards the command alpha_c by the same rate-limited lag
(time constant T_alpha, rate alpha_dot_max) on the wrapped error, so it turns the short way.

| port | dir | size | unit | meaning |
|---|---|---|---|---|
| n_c | in | 1 | rad/s | shaft speed command |
| alpha_c | in | 1 | rad | azimuth angle command (azimuth_thruster only) |
| n | out | 1 | rad/s | shaft speed |
| thrust | out | 1 | N | thrust F = K n abs(n) |
| alpha | out | 1 | rad | azimuth angle in (-pi, pi] (azimuth_thruster only) |
| tau | out | 3 | N, N, N.m | load on the vessel [X, Y, N] |

All outputs depend on the state only. State: ``n`` (and ``alpha``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import Block, ParameterError, Port, check_finite_number, param

_TAU = ("N", "N", "N.m")


def rate_limited_lag(x: float, r: float, T: float, rate: float, dt: float) -> float:
    """Exact value after ``dt`` of T x' = r - x with |x'| <= rate (``r`` held; T = 0: a pure rate limit)."""
    e = r - x
    if e == 0.0:
        return x
    sgn = 1.0 if e > 0 else -1.0
    band = T * rate                       # beyond it, the lag would ask for more than the rate
    t_lin = max(0.0, (abs(e) - band) / rate) if math.isfinite(rate) else 0.0
    if t_lin >= dt:
        return x + sgn * rate * dt
    e1 = e - sgn * rate * t_lin
    if T == 0.0:
        return r
    return r - e1 * math.exp(-(dt - t_lin) / T)


def wrap(a: float) -> float:
    """Angle in (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a)) if not (-math.pi < a <= math.pi) else a


def _check_limits(p) -> None:
    for name in ("K", "T_n", "n_max", "n_dot_max", "l_x", "l_y"):
        check_finite_number(name, getattr(p, name))
    if not p.K > 0:
        raise ParameterError(f"K: expected a thrust coefficient > 0 N.s2/rad2, got {p.K!r}")
    if p.T_n < 0:
        raise ParameterError(f"T_n: expected a time constant >= 0 s, got {p.T_n!r}")
    for name in ("n_max", "n_dot_max"):
        if not getattr(p, name) > 0:
            raise ParameterError(f"{name}: expected a limit > 0, got {getattr(p, name)!r}")
    if abs(p.n0) > p.n_max:
        raise ParameterError(f"n0: expected |n0| <= n_max = {p.n_max!r}, got {p.n0!r}")


@dataclass(frozen=True)
class ThrusterParams:
    K: float = param(1.0, "N.s2/rad2", "thrust coefficient K in F = K n|n| (n in rad/s)")
    T_n: float = param(1.0, "s", "shaft time constant T_n >= 0 (0: rate limit only)")
    n_max: float = param(20.0, "rad/s", "shaft speed limit |n| <= n_max")
    n_dot_max: float = param(10.0, "rad/s2", "shaft acceleration limit |n'| <= n_dot_max")
    alpha: float = param(0.0, "rad", "thrust direction from the body x axis (0 main propeller, pi/2 tunnel)")
    l_x: float = param(0.0, "m", "position forward of the origin")
    l_y: float = param(0.0, "m", "position to starboard of the origin")
    n0: float = param(0.0, "rad/s", "initial shaft speed")

    def __post_init__(self):
        _check_limits(self)
        check_finite_number("alpha", self.alpha)


class _ThrusterCore(Block):
    """Shaft and load shared by both thrusters; subclasses give the ports and the angle."""

    n: float

    def reset(self):
        self.n = float(self.p.n0)

    def _angle(self) -> float:  # pragma: no cover - overridden
        raise NotImplementedError

    def _load(self):
        p = self.p
        f = p.K * self.n * abs(self.n)
        a = self._angle()
        c, s = math.cos(a), math.sin(a)
        return f, [f * c, f * s, f * (p.l_x * s - p.l_y * c)]

    def _shaft(self, dt, n_c):
        p = self.p
        r = min(p.n_max, max(-p.n_max, float(n_c)))
        self.n = rate_limited_lag(self.n, r, p.T_n, p.n_dot_max, dt)


class Thruster(_ThrusterCore):
    """Fixed-direction thruster: rate- and magnitude-limited first-order shaft, F = K n|n| (state: ``n``)."""

    DESCRIPTION = "Thruster: first-order shaft T n' = sat(n_c) - n with rate/magnitude limits, F = K n|n|, tau"
    Params = ThrusterParams
    INPUTS = (Port("n_c", "input", "rad/s", "shaft speed command", 0.0),)
    OUTPUTS = (
        Port("n", "output", "rad/s", "shaft speed", 0.0, 1, ()),
        Port("thrust", "output", "N", "thrust F = K n abs(n)", 0.0, 1, ()),
        Port("tau", "output", _TAU, "load on the vessel in body axes [X, Y, N]", 0.0, 3, ()),
    )
    STATE = ("n",)

    def _angle(self) -> float:
        return self.p.alpha

    def outputs(self, t, u):
        f, tau = self._load()
        return np.array([self.n, f, *tau])

    def advance(self, t, dt, u):
        self._shaft(dt, u[0])


@dataclass(frozen=True)
class AzimuthThrusterParams:
    K: float = param(1.0, "N.s2/rad2", "thrust coefficient K in F = K n|n| (n in rad/s)")
    T_n: float = param(1.0, "s", "shaft time constant T_n >= 0 (0: rate limit only)")
    n_max: float = param(20.0, "rad/s", "shaft speed limit |n| <= n_max")
    n_dot_max: float = param(10.0, "rad/s2", "shaft acceleration limit |n'| <= n_dot_max")
    T_alpha: float = param(0.5, "s", "azimuth servo time constant T_alpha >= 0 (0: rate limit only)")
    alpha_dot_max: float = param(math.radians(12.0), "rad/s", "azimuth turning rate limit (12 deg/s = 2 rpm)")
    l_x: float = param(0.0, "m", "position forward of the origin")
    l_y: float = param(0.0, "m", "position to starboard of the origin")
    n0: float = param(0.0, "rad/s", "initial shaft speed")
    alpha0: float = param(0.0, "rad", "initial azimuth angle")

    def __post_init__(self):
        _check_limits(self)
        for name in ("T_alpha", "alpha_dot_max", "alpha0"):
            check_finite_number(name, getattr(self, name))
        if self.T_alpha < 0:
            raise ParameterError(f"T_alpha: expected a time constant >= 0 s, got {self.T_alpha!r}")
        if not self.alpha_dot_max > 0:
            raise ParameterError(f"alpha_dot_max: expected a turning rate > 0 rad/s, got {self.alpha_dot_max!r}")


class AzimuthThruster(_ThrusterCore):
    """Azimuth thruster: the thruster's shaft plus a rate-limited angle servo (state: ``n``, ``alpha``)."""

    DESCRIPTION = "Azimuth thruster: limited first-order shaft, F = K n|n|, rate-limited angle servo, tau"
    Params = AzimuthThrusterParams
    INPUTS = (Port("n_c", "input", "rad/s", "shaft speed command", 0.0),
              Port("alpha_c", "input", "rad", "azimuth angle command (turns the short way)", 0.0))
    OUTPUTS = (
        Port("n", "output", "rad/s", "shaft speed", 0.0, 1, ()),
        Port("thrust", "output", "N", "thrust F = K n abs(n)", 0.0, 1, ()),
        Port("alpha", "output", "rad", "azimuth angle in (-pi, pi]", 0.0, 1, ()),
        Port("tau", "output", _TAU, "load on the vessel in body axes [X, Y, N]", 0.0, 3, ()),
    )
    STATE = ("n", "alpha")

    def reset(self):
        self.n = float(self.p.n0)
        self.alpha = wrap(float(self.p.alpha0))

    def _angle(self) -> float:
        return self.alpha

    def outputs(self, t, u):
        f, tau = self._load()
        return np.array([self.n, f, self.alpha, *tau])

    def advance(self, t, dt, u):
        self._shaft(dt, u[0])
        target = self.alpha + wrap(float(u[1]) - self.alpha)
        self.alpha = wrap(rate_limited_lag(self.alpha, target, self.p.T_alpha, self.p.alpha_dot_max, dt))


N_BANK = 6


@dataclass(frozen=True)
class ThrusterBankParams:
    kind: tuple = param((1.0, 1.0, 2.0, 2.0, 0.0, 0.0), "1", "per slot: 0 unused, 1 fixed direction, 2 azimuth "
                        "(the layout of allocation_qp)")
    l_x: tuple = param((30.0, 25.0, -30.0, -30.0, 0.0, 0.0), "m", "per slot: position forward of the origin")
    l_y: tuple = param((0.0, 0.0, -5.0, 5.0, 0.0, 0.0), "m", "per slot: position to starboard of the origin")
    alpha0: tuple = param((math.pi / 2, math.pi / 2, 0.0, 0.0, 0.0, 0.0), "rad",
                          "per slot: thrust direction of a fixed thruster; initial angle of an azimuth "
                          "(allocation_qp's alpha)")
    K: tuple = param((1e3,) * N_BANK, "N.s2/rad2", "per slot: thrust coefficient K in F = K n|n|")
    T_n: tuple = param((1.0,) * N_BANK, "s", "per slot: shaft time constant >= 0")
    n_max: tuple = param((20.0,) * N_BANK, "rad/s", "per slot: shaft speed limit")
    n_dot_max: tuple = param((10.0,) * N_BANK, "rad/s2", "per slot: shaft acceleration limit")
    T_alpha: float = param(0.5, "s", "azimuth servo time constant >= 0 (every azimuth)")
    alpha_dot_max: float = param(math.radians(12.0), "rad/s", "azimuth turning rate limit (every azimuth)")

    def __post_init__(self):
        for name in ("kind", "l_x", "l_y", "alpha0", "K", "T_n", "n_max", "n_dot_max"):
            v = getattr(self, name)
            if len(v) != N_BANK:
                raise ParameterError(f"{name}: expected {N_BANK} values (one per slot), got {len(v)}")
            if not all(math.isfinite(float(x)) for x in v):
                raise ParameterError(f"{name}: expected finite values, got {v!r}")
        if any(k not in (0.0, 1.0, 2.0) for k in self.kind):
            raise ParameterError(f"kind: expected 0 (unused), 1 (fixed) or 2 (azimuth) per slot, got {self.kind!r}")
        for i, k in enumerate(self.kind):
            if k and not (self.K[i] > 0 and self.T_n[i] >= 0 and self.n_max[i] > 0 and self.n_dot_max[i] > 0):
                raise ParameterError(f"K, T_n, n_max, n_dot_max: expected K > 0, T_n >= 0, n_max > 0, n_dot_max > 0 "
                                     f"for slot {i + 1}, got {self.K[i]!r}, {self.T_n[i]!r}, {self.n_max[i]!r}, "
                                     f"{self.n_dot_max[i]!r}")
        for name in ("T_alpha", "alpha_dot_max"):
            check_finite_number(name, getattr(self, name))
        if self.T_alpha < 0 or not self.alpha_dot_max > 0:
            raise ParameterError(f"T_alpha, alpha_dot_max: expected T_alpha >= 0 and alpha_dot_max > 0, got "
                                 f"{self.T_alpha!r}, {self.alpha_dot_max!r}")


class ThrusterBank(Block):
    """Up to six thrusters in one block, each exactly a ``thruster`` or an ``azimuth_thruster``,
    with their loads summed (state: ``n``, ``alpha``)."""

    DESCRIPTION = "Bank of up to 6 thrusters (fixed or azimuth, limited first-order shafts, K n|n|), total load tau"
    Params = ThrusterBankParams
    INPUTS = (Port("n_c", "input", "rad/s", "shaft speed command per slot", 0.0, N_BANK),
              Port("alpha_c", "input", "rad", "azimuth angle command per slot (fixed thrusters: unused)", 0.0, N_BANK))
    OUTPUTS = (
        Port("n", "output", "rad/s", "shaft speed per slot", 0.0, N_BANK, ()),
        Port("thrust", "output", "N", "thrust per slot, K n abs(n)", 0.0, N_BANK, ()),
        Port("alpha", "output", "rad", "thrust direction per slot in (-pi, pi]", 0.0, N_BANK, ()),
        Port("tau", "output", _TAU, "total load on the vessel in body axes [X, Y, N]", 0.0, 3, ()),
    )
    STATE = ("n", "alpha")

    def reset(self):
        self.n = [0.0] * N_BANK
        self.alpha = [wrap(float(a)) for a in self.p.alpha0]

    def outputs(self, t, u):
        p = self.p
        f = [p.K[i] * self.n[i] * abs(self.n[i]) if p.kind[i] else 0.0 for i in range(N_BANK)]
        tau = [0.0, 0.0, 0.0]
        for i in range(N_BANK):
            if p.kind[i]:
                c, s = math.cos(self.alpha[i]), math.sin(self.alpha[i])
                tau[0] += f[i] * c
                tau[1] += f[i] * s
                tau[2] += f[i] * (p.l_x[i] * s - p.l_y[i] * c)
        return np.array([*self.n, *f, *self.alpha, *tau])

    def advance(self, t, dt, u):
        p = self.p
        n, alpha = list(self.n), list(self.alpha)
        for i in range(N_BANK):
            if not p.kind[i]:
                continue
            r = min(p.n_max[i], max(-p.n_max[i], float(u[i])))
            n[i] = rate_limited_lag(n[i], r, p.T_n[i], p.n_dot_max[i], dt)
            if p.kind[i] == 2:
                target = alpha[i] + wrap(float(u[N_BANK + i]) - alpha[i])
                alpha[i] = wrap(rate_limited_lag(alpha[i], target, p.T_alpha, p.alpha_dot_max, dt))
        self.n, self.alpha = n, alpha
