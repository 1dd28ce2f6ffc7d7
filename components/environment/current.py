"""Ocean current in the horizontal plane: constant, or a first-order Gauss-Markov variation.

Fossen (2021), Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed. (ocean currents): the
current speed V_c and direction beta_c (the direction the current flows *towards*, NED, clockwise
from north, as in MSS and PythonVehicleSimulator) each vary as a first-order Gauss-Markov process

    V_c = V_mean + x_V,    x_V' = -mu_V x_V + w_V,    Var(x_V) = sigma_V^2 (stationary)
    beta_c = beta_mean + x_b,   x_b' = -mu_b x_b + w_b,  Var(x_b) = sigma_b^2

advanced by the exact discretisation of :func:`components.environment.spectra.gauss_markov_step`
(the variance is sigma^2 at every step size; Fossen's Euler form x+ = x + dt(-mu x + w) is not).
The Gauss-Markov parts start at 0 (the mean) and are drawn from ``PCG64(seed)``: speed first, then
direction, at each ``advance``, so the same seed and step give bit-identical series. The speed is
clipped at 0 (a negative speed is a reversed direction); keep sigma_V well below V_mean.

The velocity in NED is v_c = V_c [cos beta_c, sin beta_c]; a vessel's body-frame current is
u_c = V_c cos(beta_c - psi), v_c = V_c sin(beta_c - psi).

| port | dir | size | unit | meaning |
|---|---|---|---|---|
| V_c | out | 1 | m/s | current speed |
| beta_c | out | 1 | rad | direction the current flows towards (NED) |
| v_c | out | 2 | m/s | current velocity [north, east] |

Outputs depend on the state only. State: ``x`` [x_V, x_b], ``rng``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import Block, ParameterError, Port, check_count, check_finite_number, param
from components.environment.spectra import gauss_markov_step


@dataclass(frozen=True)
class CurrentParams:
    V_mean: float = param(0.5, "m/s", "mean current speed V_mean >= 0")
    beta_mean: float = param(0.0, "rad", "mean direction the current flows towards (NED, from north)")
    sigma_V: float = param(0.0, "m/s", "stationary standard deviation of the speed variation (0: constant)")
    mu_V: float = param(0.01, "1/s", "inverse time constant mu_V > 0 of the speed variation")
    sigma_beta: float = param(0.0, "rad", "stationary standard deviation of the direction variation (0: constant)")
    mu_beta: float = param(0.01, "1/s", "inverse time constant mu_beta > 0 of the direction variation")
    seed: int = param(1, "1", "seed of the PCG64 generator (speed draw, then direction draw, each step)")

    def __post_init__(self):
        for name in ("V_mean", "beta_mean", "sigma_V", "mu_V", "sigma_beta", "mu_beta"):
            check_finite_number(name, getattr(self, name))
        for name in ("V_mean", "sigma_V", "sigma_beta"):
            if getattr(self, name) < 0:
                raise ParameterError(f"{name}: expected a value >= 0, got {getattr(self, name)!r}")
        for name in ("mu_V", "mu_beta"):
            if not getattr(self, name) > 0:
                raise ParameterError(f"{name}: expected an inverse time constant > 0 1/s, got {getattr(self, name)!r}")
        check_count("seed", self.seed, 0)


class Current(Block):
    """Current speed and direction, constant or Gauss-Markov (state: ``x``, ``rng``)."""

    DESCRIPTION = "Ocean current V_c, beta_c (towards, NED), constant or first-order Gauss-Markov, seeded"
    Params = CurrentParams
    INPUTS = ()
    OUTPUTS = (
        Port("V_c", "output", "m/s", "current speed", 0.0, 1, ()),
        Port("beta_c", "output", "rad", "direction the current flows towards (NED, clockwise from north)", 0.0, 1, ()),
        Port("v_c", "output", "m/s", "current velocity in NED [north, east]", 0.0, 2, ()),
    )
    STATE = ("x", "rng")

    def reset(self):
        self.x = [0.0, 0.0]
        self.rng = np.random.Generator(np.random.PCG64(self.p.seed))

    def outputs(self, t, u):
        v = max(0.0, self.p.V_mean + self.x[0])
        b = self.p.beta_mean + self.x[1]
        return np.array([v, b, v * math.cos(b), v * math.sin(b)])

    def advance(self, t, dt, u):
        p = self.p
        xv, xb = self.x
        if p.sigma_V > 0:
            xv = gauss_markov_step(xv, p.mu_V, p.sigma_V, dt, self.rng)
        if p.sigma_beta > 0:
            xb = gauss_markov_step(xb, p.mu_beta, p.sigma_beta, dt, self.rng)
        self.x = [xv, xb]
