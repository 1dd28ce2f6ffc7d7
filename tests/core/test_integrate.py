"""The shared RK4 stepper against analytic solutions: exactness, convergence order, no mutation."""
from __future__ import annotations

import math

import pytest

from components.core.integrate import rk4, rk4_step

ORDER_TOL = 0.1          # observed convergence order within this of 4
CUBIC_TOL = 1e-14        # RK4 integrates x' = t^3 exactly (a quadrature of degree 3), up to round-off


def _oscillator(t, x, u, p):
    """x'' = -w^2 x + u (u held), w = p; state [x, x']."""
    return (x[1], -p * p * x[0] + u)


def test_rk4_is_exact_for_a_cubic_in_time():
    x = rk4(lambda t, x, u, p: (t ** 3,), 0.5, [2.0], None, None, 1.5, n_sub=3)
    assert x[0] == pytest.approx(2.0 + (2.0 ** 4 - 0.5 ** 4) / 4.0, abs=CUBIC_TOL)


def test_rk4_converges_with_order_four_on_a_forced_oscillator():
    w, u, T = 3.0, 0.7, 2.0
    x0 = [1.0, 0.0]

    def exact(t):
        c = u / (w * w)   # particular solution of x'' = -w^2 x + u
        return (x0[0] - c) * math.cos(w * t) + c

    errors = [abs(rk4(_oscillator, 0.0, x0, u, w, T, n_sub=n)[0] - exact(T)) for n in (200, 400, 800)]
    orders = [math.log2(a / b) for a, b in zip(errors, errors[1:])]
    assert all(abs(q - 4.0) < ORDER_TOL for q in orders), orders


def test_rk4_step_leaves_the_callers_state_alone():
    x = [1.0, -2.0]
    out = rk4_step(_oscillator, 0.0, x, 0.0, 1.0, 0.1)
    assert x == [1.0, -2.0] and out is not x
