"""The coupling solver's maths (orchestration/master/loopsolve.py) on problems with known solutions."""
from __future__ import annotations

import math

import numpy as np
import pytest

from orchestration.master import loopsolve
from orchestration.master.loopsolve import column_groups, fd_jacobian, fixed_point, newton, solve

DOTTIE = 0.7390851332151607   # the root of cos(x) = x


def test_newton_solves_a_linear_loop_in_one_step_with_a_finite_difference_jacobian():
    m = np.array([[0.0, -4.0], [0.5, 0.0]])      # G(x) = M x + c, x* = (I - M)^-1 c
    c = np.array([1.0, 2.0])
    exact = np.linalg.solve(np.eye(2) - m, c)
    sol = newton(lambda x: m @ x + c - x, np.zeros(2), 1e-12, 20)
    assert sol.converged and sol.iterations <= 2
    np.testing.assert_allclose(sol.x, exact, rtol=0, atol=1e-12)


def test_sum_and_gain_of_four_is_0_8():
    # y_s = 1 - y_g, y_g = 4 y_s: torn at y_s, G(x) = 1 - 4 x; fixed-point iteration diverges (|G'| = 4)
    g = lambda x: 1.0 - 4.0 * x   # noqa: E731 - a one-line map
    sol = solve(lambda x: g(x) - x, np.zeros(1), "newton", 1e-12, 20)
    assert sol.converged and 4 * sol.x[0] == pytest.approx(0.8, abs=1e-12)
    assert not fixed_point(lambda x: g(x) - x, np.zeros(1), 1e-12, 30).converged
    relaxed = fixed_point(lambda x: g(x) - x, np.zeros(1), 1e-12, 200, relaxation=0.3)   # x <- x + w r: factor 1 - 5 w
    assert relaxed.converged and relaxed.x[0] == pytest.approx(0.2, abs=1e-11)


@pytest.mark.parametrize("method", ["newton", "fixed_point"])
def test_cos_loop_reaches_the_dottie_number(method):
    sol = solve(lambda x: np.cos(x) - x, np.zeros(1), method, 1e-14, 200)
    assert sol.converged and sol.method == method
    assert sol.x[0] == pytest.approx(DOTTIE, abs=1e-13)
    if method == "newton":
        assert sol.iterations <= 6      # quadratic convergence; fixed point needs ~80 (|G'| = 0.67)


def test_newton_solves_a_nonlinear_system_from_afar():
    def r(x):
        return np.array([x[0] ** 2 + x[1] ** 2 - 4.0, x[0] - x[1]])
    sol = newton(r, np.array([5.0, 0.1]), 1e-13, 50)
    assert sol.converged
    np.testing.assert_allclose(sol.x, [math.sqrt(2), math.sqrt(2)], rtol=0, atol=1e-12)


def test_an_analytic_jacobian_is_used_when_given():
    calls = []

    def jac(x, r):
        calls.append(1)
        return np.array([[-math.sin(x[0]) - 1.0]])
    evals = []

    def r(x):
        evals.append(1)
        return np.cos(x) - x
    sol = newton(r, np.zeros(1), 1e-14, 20, jacobian=jac)
    assert sol.converged and calls and len(evals) == sol.evaluations == len(calls) + 1


def test_column_groups_share_an_evaluation_where_rows_do_not_overlap():
    assert column_groups(np.eye(4, dtype=bool)) == [[0, 1, 2, 3]]
    assert column_groups(np.ones((3, 3), dtype=bool)) == [[0], [1], [2]]
    p = np.array([[1, 0, 1], [0, 1, 0], [1, 0, 1]], dtype=bool)
    assert column_groups(p) == [[0, 1], [2]]


def test_finite_differences_with_a_sparsity_match_the_analytic_jacobian():
    def r(x):   # two independent loops: rows 0-1 depend on x0, x1; row 2 on x2
        return np.array([np.sin(x[0]) + x[1] ** 2, x[0] * x[1], np.exp(x[2])])
    x = np.array([0.3, -1.2, 0.5])
    pattern = np.array([[1, 1, 0], [1, 1, 0], [0, 0, 1]], dtype=bool)
    jac, n = fd_jacobian(r, x, r(x), pattern)
    exact = np.array([[math.cos(0.3), -2.4, 0], [-1.2, 0.3, 0], [0, 0, math.exp(0.5)]])
    assert n == 2          # x2's column shares the evaluation of x0's
    np.testing.assert_allclose(jac, exact, rtol=1e-6, atol=1e-7)


def test_a_loop_without_a_solution_does_not_converge_and_says_its_residual():
    sol = solve(lambda x: np.ones(1), np.zeros(1), "newton", 1e-10, 25)   # G(x) = x + 1
    assert not sol.converged and sol.error == pytest.approx(1.0)
    assert sol.iterations <= 25


def test_a_nan_residual_stops_at_once():
    sol = solve(lambda x: np.full(1, np.nan), np.zeros(1), "fixed_point", 1e-10, 25)
    assert not sol.converged and sol.iterations == 0
    assert loopsolve.scaled_norm(np.array([np.nan]), np.zeros(1)) == math.inf
