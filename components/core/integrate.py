"""The blocks' fixed-step Runge-Kutta stepper (STYLE guideline 2: one stepper, separate from the maths).

Dynamics have the python-control signature ``rhs(t, x, u, p) -> xdot``. The state is a list of
floats: the blocks' states have 3 to 25 elements, where numpy's per-call overhead would dominate
the hot loops. The stepper builds new lists and never mutates the caller's.

Who uses it, and who does not (each for a reason that changes the floating-point result):

* :class:`components.helideck.plant.HelideckPlant` integrates with :func:`rk4`.
* :class:`components.helideck.controller.HelideckStbPpc` replaces the ADS state kappa at every
  stage by its exponential solution (``ads_integrator = 1``) and sums the stages as
  k1 + 2 (k2 + k3) + k4, which rounds differently from the k1 + 2 k2 + 2 k3 + k4 here.
* :class:`components.helideck.ade.HelideckAde` integrates Theta_hat along an exactly integrated
  x_hat(s), with the same grouping as the controller.
* The AUV plant takes a second-order Lie-group step on SO(3) (its docstring), inlined for speed.
"""
from __future__ import annotations

from typing import Any, Callable, Sequence

Rhs = Callable[[float, Sequence[float], Any, Any], Sequence[float]]

__all__ = ["rk4", "rk4_step"]


def rk4_step(rhs: Rhs, t: float, x: Sequence[float], u: Any, p: Any, h: float) -> list[float]:
    """One classical Runge-Kutta step of size ``h`` [s] with ``u`` held; returns the new state."""
    h2 = 0.5 * h
    k1 = rhs(t, x, u, p)
    k2 = rhs(t + h2, [a + h2 * b for a, b in zip(x, k1)], u, p)
    k3 = rhs(t + h2, [a + h2 * b for a, b in zip(x, k2)], u, p)
    k4 = rhs(t + h, [a + h * b for a, b in zip(x, k3)], u, p)
    h6 = h / 6.0
    return [a + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4) for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]


def rk4(rhs: Rhs, t: float, x: Sequence[float], u: Any, p: Any, dt: float, n_sub: int = 1) -> list[float]:
    """Integrate over ``dt`` [s] with ``n_sub`` equal RK4 sub-steps (sub-step times t + i dt/n_sub)."""
    h = dt / n_sub
    x = list(x)
    for i in range(n_sub):
        x = rk4_step(rhs, t + i * h, x, u, p, h)
    return x
