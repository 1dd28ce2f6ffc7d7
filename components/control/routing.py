"""Signal routing: a sum of up to six inputs with per-input signs, multiplexers, demultiplexers.

* ``sum_n``: ``y = sum_i s_i u_i`` over the inputs named by ``signs``, one character per input
  (``"+-+"``: ``u1 - u2 + u3``). An FMU's inputs are fixed when it is built, so the block has six
  (``u1`` ... ``u6``); those past ``len(signs)`` take no part in the sum.
* ``mux_N``: ``N`` scalars ``u1`` ... ``uN`` into the vector ``y[1..N]``; ``demux_N`` the vector
  ``u[1..N]`` into the scalars ``y1`` ... ``yN``. One unit for every element.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from components.core.block import Block, ParameterError, Port, check_unit, param, unit_param

N_SUM = 6


@dataclass(frozen=True)
class SumNParams:
    signs: str = param("++", "", f"one '+' or '-' per input, e.g. '+-+' for u1 - u2 + u3 (at most {N_SUM})")
    unit: str = unit_param("every input and y")

    def __post_init__(self):
        if not isinstance(self.signs, str) or not 1 <= len(self.signs) <= N_SUM or set(self.signs) - {"+", "-"}:
            raise ParameterError(f"signs: expected 1 to {N_SUM} characters '+' or '-', one per input "
                                 f"(e.g. '+-+'), got {self.signs!r}")
        check_unit("unit", self.unit)


class SumN(Block):
    DESCRIPTION = f"Sum of up to {N_SUM} inputs with per-input signs: y = s1 u1 + s2 u2 + ... (signs = '+-+')"
    Params = SumNParams
    INPUTS = tuple(Port(f"u{i}", "input", "", f"input {i} (used when signs has {i} characters or more)", 0.0)
                   for i in range(1, N_SUM + 1))
    OUTPUTS = (Port("y", "output", "", "signed sum of the used inputs", 0.0, 1, tuple(f"u{i}" for i in range(1, N_SUM + 1))),)
    UNIT_PARAMS = {"unit": (*(f"u{i}" for i in range(1, N_SUM + 1)), "y")}

    @classmethod
    def unused_inputs(cls, params):
        return tuple(f"u{i}" for i in range(len(params.signs) + 1, N_SUM + 1))

    def reset(self):
        w = np.zeros(N_SUM)
        for i, s in enumerate(self.p.signs):
            w[i] = 1.0 if s == "+" else -1.0
        self._w = w

    on_params_changed = reset    # the weights only: no state

    def outputs(self, t, u):
        return np.array([float(self._w @ u)])

    def advance(self, t, dt, u):
        pass


@dataclass(frozen=True)
class _RouteParams:
    unit: str = unit_param("every element")

    def __post_init__(self):
        check_unit("unit", self.unit)


def _make_mux(n: int):
    names = tuple(f"u{i}" for i in range(1, n + 1))

    class Mux(Block):
        DESCRIPTION = f"Multiplexer: {n} scalars u1..u{n} into the vector y[1..{n}]"
        Params = _RouteParams
        INPUTS = tuple(Port(nm, "input", "", f"element {i + 1} of y", 0.0) for i, nm in enumerate(names))
        OUTPUTS = (Port("y", "output", "", f"the vector (u1, ..., u{n})", 0.0, n, names),)
        UNIT_PARAMS = {"unit": (*names, "y")}

        def reset(self):
            pass

        def outputs(self, t, u):
            return np.array(u, dtype=float)

        def advance(self, t, dt, u):
            pass

    Mux.__name__ = Mux.__qualname__ = f"Mux{n}"
    return Mux


def _make_demux(n: int):
    names = tuple(f"y{i}" for i in range(1, n + 1))

    class Demux(Block):
        DESCRIPTION = f"Demultiplexer: the vector u[1..{n}] into {n} scalars y1..y{n}"
        Params = _RouteParams
        INPUTS = (Port("u", "input", "", f"the vector of {n} elements", 0.0, n),)
        OUTPUTS = tuple(Port(nm, "output", "", f"element {i + 1} of u", 0.0, 1, ("u",)) for i, nm in enumerate(names))
        UNIT_PARAMS = {"unit": ("u", *names)}

        def reset(self):
            pass

        def outputs(self, t, u):
            return np.array(u, dtype=float)

        def advance(self, t, dt, u):
            pass

    Demux.__name__ = Demux.__qualname__ = f"Demux{n}"
    return Demux


Mux3 = _make_mux(3)
Demux3 = _make_demux(3)
Mux6 = _make_mux(6)
Demux6 = _make_demux(6)
