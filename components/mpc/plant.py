"""Plant block: the linear Squid pitch model of docs/seeds/mpc.md §2, integrated exactly between samples.

    x(t + dt) = Phi(dt) x(t) + Gamma(dt) (dT1 + d_u)       Phi, Gamma = ZOH of (A, B) over dt

(matrix exponential, identical to MATLAB ``c2d(..., 'zoh')``; exact for a held input, so the
plant gives the same samples for any communication step that divides the MPC sample time).
The unmeasured input disturbance d_u is added to the controller's dT1 at the plant input, the
unmeasured output disturbance d_theta is added to the measured pitch angle (docs/seeds/mpc.md §5).

========  ===========  =====  ====================================================================
port      causality    unit   meaning
========  ===========  =====  ====================================================================
dT1       input        N      differential thrust commanded by the controller (held over the step)
d_u       input        N      unmeasured input disturbance, added to dT1
d_theta   input        rad    unmeasured output disturbance, added to the measured theta
y         output       mixed  measured outputs [u, q, w, theta] = x + [0, 0, 0, d_theta]
theta     output       rad    measured pitch angle (= y[4])
x         output       mixed  true state [u, q, w, theta] (no output disturbance)
========  ===========  =====  ====================================================================

``y`` and ``theta`` have direct feedthrough from ``d_theta`` only; ``dT1`` and ``d_u`` are read
in :meth:`advance` only, so every loop through the plant contains a state-only path.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from components.core.block import Block, ParameterError, Port, check_finite, param
from components.mpc.model import SquidModelParams, model_from_params, model_params, zoh

_UNITS = ("m/s", "rad/s", "m/s", "rad")


@dataclass(frozen=True)
class PlantParams(SquidModelParams):
    x0: tuple = param((0.0, 0.0, 0.0, 0.0), "", "initial state [u (m/s), q (rad/s), w (m/s), theta (rad)]")

    def __post_init__(self) -> None:
        super().__post_init__()
        if len(self.x0) != 4:
            raise ParameterError(f"x0: expected 4 elements [u, q, w, theta], got {len(self.x0)}")
        check_finite("x0", self.x0)


class SquidPlant(Block):
    """Linear pitch plant of the AUV Squid (see module docstring). STATE: ``x``."""

    DESCRIPTION = "AUV Squid linear longitudinal (pitch) model, exact ZOH integration (Budiyono 2011)"
    INPUTS = (
        Port("dT1", "input", "N", "differential thrust dT1 for pitch control, held over the step"),
        Port("d_u", "input", "N", "unmeasured input disturbance added to dT1 at the plant input"),
        Port("d_theta", "input", "rad", "unmeasured output disturbance added to the measured pitch angle"),
    )
    OUTPUTS = (
        Port("y", "output", _UNITS, "measured outputs [u surge perturbation, q pitch rate, w heave "
             "velocity, theta pitch angle] (body frame, z down) = x + [0, 0, 0, d_theta]",
             0.0, 4, ("d_theta",)),
        Port("theta", "output", "rad", "measured pitch angle theta + d_theta (nose up positive)",
             0.0, 1, ("d_theta",)),
        Port("x", "output", _UNITS, "true state [u, q, w, theta] without output disturbance", 0.0, 4, ()),
    )
    Params = PlantParams
    STATE = ("x",)

    def __init__(self, params=None, **overrides):
        self._dt_cached = None
        super().__init__(params, **overrides)
        self.A, self.B = model_from_params(model_params(self.p))

    def reset(self) -> None:
        self.x = np.array(self.p.x0, dtype=float)

    def outputs(self, t, u):
        y = np.empty(9)
        y[0:4] = self.x
        y[3] += u[2]
        y[4] = y[3]
        y[5:9] = self.x
        return y

    def advance(self, t, dt, u):
        if dt != self._dt_cached:
            self._Phi, self._Gam = zoh(self.A, self.B, dt)
            self._dt_cached = dt
        self.x = self._Phi @ self.x + self._Gam * (u[0] + u[1])
