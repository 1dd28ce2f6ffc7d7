"""Element-wise vector saturation (actuator limits), with the anti-windup signal.

    y = clip(u, lower, upper),   delta = y - u

``delta`` (= sat(u) - u, the spec's Δτ) feeds anti-windup / anti-saturation compensators. Both
outputs have direct feedthrough from ``u``. An FMU's interface is fixed when it is built, so the
vector size is part of the block: ``Saturation1``, ``Saturation3``, ``Saturation6``.

Units are unspecified ("") because one saturation serves forces, torques and angles alike; the
connected signals carry the units.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from components.core.block import Block, ParameterError, Port, check_unit, param, unit_param


def _make(n: int):
    inf = 1e30

    @dataclass(frozen=True)
    class Params:
        lower: tuple = param((-inf,) * n, "", f"lower limit of each of the {n} elements")
        upper: tuple = param((inf,) * n, "", f"upper limit of each of the {n} elements")
        unit: str = unit_param("u, y and delta (every element)")

        def __post_init__(self):
            check_unit("unit", self.unit)
            for name in ("lower", "upper"):
                v = getattr(self, name)
                if len(v) != n:
                    raise ParameterError(f"{name}: expected {n} values, got {len(v)}")
            lo, up = np.asarray(self.lower, float), np.asarray(self.upper, float)
            if np.any(np.isnan(lo)) or np.any(np.isnan(up)):
                raise ParameterError(f"lower/upper: expected numbers, got NaN in {self.lower} / {self.upper}")
            if np.any(lo > up):
                bad = [i + 1 for i in range(n) if lo[i] > up[i]]
                raise ParameterError(f"lower > upper for element(s) {bad}: expected lower <= upper")

    class Saturation(Block):
        DESCRIPTION = f"Element-wise saturation of a {n}-vector: y = clip(u, lower, upper), delta = y - u"
        INPUTS = (Port("u", "input", "", f"signal to saturate ({n} elements)", 0.0, n),)
        OUTPUTS = (
            Port("y", "output", "", "saturated signal clip(u, lower, upper)", 0.0, n, ("u",)),
            Port("delta", "output", "", "saturation excess y - u (zero inside the limits)", 0.0, n, ("u",)),
        )
        STATE = ()
        UNIT_PARAMS = {"unit": ("u", "y", "delta")}

        def reset(self):
            self._lo = np.asarray(self.p.lower, float)
            self._up = np.asarray(self.p.upper, float)
            self._y = np.empty(2 * n)

        def outputs(self, t, u):
            y = self._y
            np.clip(u, self._lo, self._up, out=y[:n])
            np.subtract(y[:n], u, out=y[n:])
            return y.copy()

        def advance(self, t, dt, u):
            pass

    Saturation.Params = Params
    Saturation.__name__ = Saturation.__qualname__ = f"Saturation{n}"
    Params.__qualname__ = f"Saturation{n}.Params"
    return Saturation


Saturation1 = _make(1)
Saturation3 = _make(3)
Saturation6 = _make(6)
