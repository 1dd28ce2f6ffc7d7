"""The coupling solver's maths (orchestration/master/loopsolve.py) on problems with known solutions."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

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


# Jacobian reuse (loop_jacobian = "reuse"): a KeptJacobian carried from one solve to the next
def _counting(r):
    calls = []

    def residual(x):
        calls.append(1)
        return r(x)
    return residual, calls


def test_a_linear_loop_keeps_its_first_jacobian_for_every_later_point():
    m = np.array([[0.0, -4.0, 0.0], [0.5, 0.0, 0.0], [0.0, 0.0, 0.3]])     # G(x) = M x + c(t)
    pattern = (m != 0) | np.eye(3, dtype=bool)
    kept = loopsolve.KeptJacobian()
    x = np.zeros(3)
    for k in range(20):
        c = np.array([1.0, 2.0, -1.0]) * (1.0 + 0.1 * k)
        residual, calls = _counting(lambda x, c=c: m @ x + c - x)
        sol = newton(residual, x, 1e-12, 20, pattern=pattern, kept=kept)
        exact = np.linalg.solve(np.eye(3) - m, c)
        assert sol.converged
        np.testing.assert_allclose(sol.x, exact, rtol=0, atol=1e-11)
        # finite differences are exact to ~1e-9 here, so two steps reach 1e-12: the first point
        # evaluates the guess, builds the Jacobian (3 columns in 2 groups) and steps twice; the others
        # only evaluate the guess and step twice with the Jacobian kept
        assert (len(calls), sol.jacobians) == ((1 + 2 + 2, 1) if k == 0 else (1 + 2, 0))
        x = sol.x
    assert kept.builds == 1
    every, calls = _counting(lambda x: m @ x + c - x)
    assert newton(every, x + 1.0, 1e-12, 20, pattern=pattern).evaluations == 7   # without reuse: 1 + 2 x (2 + 1)


def test_a_moving_nonlinear_root_is_followed_with_fewer_evaluations_and_the_same_answer():
    b, h, tol = 0.5, 0.01, 1e-12
    runs = {}
    for reuse in (False, True):
        kept = loopsolve.KeptJacobian() if reuse else None
        x, evals, out = np.zeros(1), 0, []
        for k in range(200):
            sol = newton(lambda x, t=k * h: np.cos(x) + b * t - x, x, tol, 50, kept=kept)
            assert sol.converged and sol.iterations <= 5
            evals += sol.evaluations
            x = sol.x
            out.append(x[0])
        runs[reuse] = evals, np.array(out)
    exact = [brentq(lambda u, t=k * h: math.cos(u) + b * t - u, -2.0, 4.0, xtol=1e-15) for k in range(200)]
    for evals, out in runs.values():
        np.testing.assert_allclose(out, exact, rtol=0, atol=10 * tol)
    assert runs[True][0] <= 0.85 * runs[False][0]        # measured: 4.0 against 5.0 per point


def test_a_kept_jacobian_that_makes_no_progress_is_rebuilt_and_newton_still_converges():
    kept = loopsolve.KeptJacobian()
    kept.jac = np.array([[+0.5]])          # the wrong sign (dr/dx = -sin x - 1): its step goes uphill
    residual, calls = _counting(lambda x: np.cos(x) - x)
    sol = newton(residual, np.full(1, 0.7), 1e-14, 20, kept=kept)
    assert sol.converged and sol.x[0] == pytest.approx(DOTTIE, abs=1e-13)
    assert sol.jacobians >= 1 and kept.builds == sol.jacobians
    assert kept.jac is not None and kept.jac[0, 0] < 0         # the one kept now is the right one's sign


def test_a_failed_newton_drops_its_kept_jacobian():
    kept = loopsolve.KeptJacobian()
    sol = newton(lambda x: np.ones(1), np.zeros(1), 1e-10, 25, kept=kept)   # G(x) = x + 1: no root
    assert not sol.converged and kept.jac is None


def test_a_step_is_fast_enough_where_its_rate_reaches_the_tolerance_within_what_a_jacobian_costs():
    fast_enough = loopsolve.fast_enough
    assert fast_enough(1e-11, 1.0, 1e-10, 1)
    assert fast_enough(1e-6, 1e-2, 1e-10, 1)          # rate 1e-4: 1e-10 in one more step
    assert not fast_enough(1e-5, 1e-2, 1e-10, 1)      # rate 1e-3: two more steps, a Jacobian costs one
    assert fast_enough(1e-5, 1e-2, 1e-10, 2)          # ... where it costs two
    assert not fast_enough(2e-2, 1e-2, 1e-10, 5)      # no progress


def test_finite_differences_keep_the_residuals_diagonal_where_a_tear_reaches_itself_only_through_another():
    # G0 depends on x1 only and G1 on x0 only (the sparsity of dG/dx has no diagonal), but
    # dr/dx = dG/dx - I has: Newton on the linear loop converges in one step (two iterations)
    r = lambda x: np.array([0.3 * x[1] + 1 - x[0], 0.5 * x[0] + 1 - x[1]])   # noqa: E731 - a one-line map
    sol = newton(r, np.zeros(2), 1e-12, 100, pattern=np.array([[0, 1], [1, 0]], dtype=bool))
    assert sol.converged and sol.iterations <= 2 and sol.method == "newton"
    np.testing.assert_allclose(sol.x, np.linalg.solve([[1, -0.3], [-0.5, 1]], [1, 1]), rtol=0, atol=1e-12)


def test_a_given_jacobian_is_compared_with_finite_differences():
    r = lambda x: np.array([np.cos(x[0]) - x[0] + 0.1 * x[1], np.sin(x[1]) - x[1]])   # noqa: E731 - a one-line map
    x = np.array([0.7, 0.3])

    def exact(x, _r):
        return np.array([[-math.sin(x[0]) - 1.0, 0.1], [0.0, math.cos(x[1]) - 1.0]])
    good, n = loopsolve.jacobian_mismatch(r, x, exact)
    assert good < 1e-6 and n == 1 + 2
    bad, _ = loopsolve.jacobian_mismatch(r, x, lambda x, r0: -exact(x, r0))
    assert bad > 1.0 > loopsolve.MISMATCH
