"""Layer 1: the Squid MPC maths against tables, analytic oracles and invariants (no master, no FMI)."""
from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import solve_discrete_are

from components.core.block import BlockError, ParameterError
from components.mpc.controller import (MpcController, MpcDesign, MpcParams, hard_bounded_move, mpc_design,
                                      prediction_matrices)
from components.mpc.estimator import EstimatorParams, KalmanEstimator, estimator_design, kalman_gains
from components.mpc.model import (STATE_ORDER, augment_output_disturbance, auv_model, rhs,
                                  select_output_integrators, zoh)
from components.mpc.plant import SquidPlant
from components.mpc.qp import INF, DaqpQp, OsqpQp, QpResult, solve_qp
from components.mpc.sources import PulseSource

TH = STATE_ORDER.index("theta")

# ---- docs/seeds/mpc.md §2.2 regression tables (public order [u, q, w, theta]) ---------------------------------
A_TABLE = [[-3.810924e-01, 7.210234e-03, -4.515147e-03, 3.605292e-03],
           [1.470048e-02, -7.570746e-01, 4.740904e-01, -3.785557e-01],
           [-2.800091e-04, 9.191824e-01, -5.804589e-01, 7.210584e-03],
           [0.000000e+00, 1.000000e+00, 0.000000e+00, 0.000000e+00]]
B_TABLE = [-2.21e-04, 2.3153e-02, -4.41e-04, 0.0]
AD_TABLE = [[0.683147, 0.004174, -0.001827, 0.002042],
            [0.008327, 0.461731, 0.242996, -0.264263],
            [0.003651, 0.473506, 0.675143, -0.107508],
            [0.005079, 0.701064, 0.153928, 0.850965]]
BD_TABLE = [-0.000125, 0.016163, 0.006575, 0.009115]
EIG_TABLE = [-1.169, -0.381, -0.0843 + 0.4218j, -0.0843 - 0.4218j]
DC_GAIN = 0.06116  # rad/N
RTOL_MODEL = 1e-5
# The spec asks rtol 1e-5, but it prints B to 3 significant digits and Ad/Bd to 6 decimals, which
# rtol 1e-5 cannot meet for the small entries (e.g. B[0] = -2.2051e-4 printed -2.21e-4). An entry
# passes if it is within rtol 1e-5 OR within half a unit of the last printed digit.
HALF_ULP_A = 0.5e-6 * 1e-3   # A: 7 significant digits, smallest printed exponent e-04..e-03
HALF_ULP_B = 0.5e-6          # B: -2.21e-04 -> unit 1e-6
HALF_ULP_D = 0.5e-6          # Ad, Bd: 6 decimals
TOL_EIG = 0.5e-3
TOL_DC = 0.5e-5
TOL_RK45 = 1e-9
TOL_EXACT = 1e-13
TOL_QP_AGREE = 1e-6
TOL_LQR = 1e-8
GOLDEN_M = (math.sqrt(5.0) - 1.0) / 2.0  # 0.618...: random walk, unit process and measurement noise


def _close(actual, table, half_ulp):
    actual, table = np.asarray(actual), np.asarray(table)
    tol = np.maximum(RTOL_MODEL * np.abs(table), half_ulp)
    return np.all(np.abs(actual - table) <= tol), np.max(np.abs(actual - table) - tol)


def test_model_regression():
    A, B = auv_model()
    Ad, Bd = zoh(A, B, 1.0)
    # A printed with 7 significant digits: per-entry half unit of the last digit
    half_a = 0.5e-6 * 10.0 ** np.floor(np.log10(np.maximum(np.abs(A_TABLE), 1e-300)))
    half_a[np.asarray(A_TABLE) == 0.0] = 0.0
    ok, worst = _close(A, A_TABLE, half_a)
    assert ok, f"A off the table by {worst}"
    for name, act, tab, h in (("B", B, B_TABLE, HALF_ULP_B), ("Ad", Ad, AD_TABLE, HALF_ULP_D), ("Bd", Bd, BD_TABLE, HALF_ULP_D)):
        ok, worst = _close(act, tab, h)
        assert ok, f"{name} off the table by {worst}"
    eig = np.sort_complex(np.linalg.eigvals(A))
    ref = np.sort_complex(np.array(EIG_TABLE))
    assert np.max(np.abs(eig - ref)) <= TOL_EIG
    dc = -np.linalg.solve(A, B)[TH]
    assert abs(dc - DC_GAIN) <= TOL_DC
    # the +-2 N bound holds 0.1 rad with 82 % of the thrust (docs/seeds/mpc.md §2.2 a)
    assert 0.1 / dc == pytest.approx(1.635, abs=1e-3)
    # lightly damped pitch oscillation: zeta ~ 0.2, period ~ 15 s (docs/seeds/mpc.md §2.2 b)
    lam = ref[np.argmax(ref.imag)]
    assert -lam.real / abs(lam) == pytest.approx(0.2, abs=0.01)
    assert 2 * math.pi / lam.imag == pytest.approx(15.0, abs=0.2)


def test_model_overrides_and_state_order():
    A0, B0 = auv_model()
    A1, B1 = auv_model(l_dT=0.6)
    np.testing.assert_allclose(B1, 2 * B0, rtol=1e-14)
    np.testing.assert_array_equal(A1, A0)
    assert STATE_ORDER == ("u", "q", "w", "theta")
    A, _ = auv_model()
    assert A[TH, STATE_ORDER.index("q")] == 1.0  # theta_dot = q


def test_zoh_equals_rk45_continuous_plant():
    """docs/seeds/mpc.md §5: the continuous plant with a held input gives the ZOH samples to 1e-9."""
    A, B = auv_model()
    Ad, Bd = zoh(A, B, 1.0)
    rng = np.random.default_rng(2)
    x_d = x_c = np.array([0.1, -0.05, 0.02, 0.03])
    for k in range(20):
        u = float(rng.uniform(-2, 2))
        x_d = Ad @ x_d + Bd * u
        sol = solve_ivp(rhs, (0.0, 1.0), x_c, args=(u, (A, B)), method="RK45", rtol=1e-12, atol=1e-14)
        x_c = sol.y[:, -1]
        assert np.max(np.abs(x_c - x_d)) <= TOL_RK45


def test_plant_block_exact_for_any_step_and_disturbances():
    p1, p2 = SquidPlant(x0=(0.0, 0.01, 0.0, 0.02)), SquidPlant(x0=(0.0, 0.01, 0.0, 0.02))
    A, B = auv_model()
    Ad, Bd = zoh(A, B, 1.0)
    for k in range(5):
        u = np.array([0.7, 0.25, 0.0])
        p1.advance(k, 1.0, u)
        p2.advance(k, 0.5, u)
        p2.advance(k + 0.5, 0.5, u)
    np.testing.assert_allclose(p2.x, p1.x, atol=TOL_EXACT)
    x = np.array([0.0, 0.01, 0.0, 0.02])
    for _ in range(5):
        x = Ad @ x + Bd * 0.95  # dT1 + d_u
    np.testing.assert_allclose(p1.x, x, atol=TOL_EXACT)
    y = p1.outputs(5.0, np.array([0.0, 0.0, 0.05]))
    sl = SquidPlant.slices("output")
    np.testing.assert_array_equal(y[sl["x"]], p1.x)
    assert y[sl["theta"]][0] == p1.x[TH] + 0.05
    np.testing.assert_array_equal(y[sl["y"]], p1.x + np.array([0, 0, 0, 0.05]))


def test_kalman_random_walk_golden_ratio():
    """Analytic oracle: x+ = x + w, y = x + v, unit variances: P = phi, M = 1/phi."""
    M, L, P = kalman_gains(np.eye(1), np.eye(1), np.eye(1), np.eye(1))
    assert P[0, 0] == pytest.approx((1 + math.sqrt(5)) / 2, rel=1e-12)
    assert M[0, 0] == pytest.approx(GOLDEN_M, rel=1e-12)
    assert L[0, 0] == pytest.approx(GOLDEN_M, rel=1e-12)


def test_estimator_default_integrators_and_gains():
    d = estimator_design(EstimatorParams())
    assert d["channels"] == (0, 1, 2, 3)  # all four outputs (Ad has no eigenvalue at 1)
    # each integrator estimate moves by ~0.62 of its own innovation (docs/seeds/mpc.md §4.4)
    np.testing.assert_allclose(np.diag(d["M8"][4:]), GOLDEN_M, atol=1e-3)
    dB = estimator_design(EstimatorParams(gain_scale=0.02))
    assert np.all(np.diag(dB["M8"][4:]) < 0.03)  # Case B: a much slower disturbance estimate
    d1 = estimator_design(EstimatorParams(output_integrators=(0.0, 0.0, 0.0, 1.0)))
    assert d1["channels"] == (3,)
    assert np.all(d1["M8"][4:7] == 0.0)


def test_integrator_dropped_when_unobservable():
    """MATLAB keeps an output integrator only if the augmented model stays observable."""
    Ad = np.array([[1.0, 0.0], [0.0, 0.5]])  # an integrating plant mode on output 1
    Bd = np.array([1.0, 1.0])
    C = np.eye(2)
    assert select_output_integrators(Ad, Bd, C, [0, 1]) == (1,)


def test_estimator_converges_to_constant_output_disturbance():
    est = KalmanEstimator()
    u = np.array([0.0, 0.0, 0.0, 0.03, 0.0])  # plant at rest, theta measured 0.03 rad
    for k in range(200):
        x = est.outputs(float(k), u)
        est.advance(float(k), 1.0, u)
    np.testing.assert_allclose(x[:4], 0.0, atol=1e-9)
    np.testing.assert_allclose(x[4:8], [0, 0, 0, 0.03], atol=1e-9)
    np.testing.assert_allclose(x[8:], [0, 0, 0, 0.03], atol=1e-9)  # y_hat = x_p + d


def test_estimator_current_form_and_feedthrough():
    """x^(k|k) uses y_m(k) (feedthrough) and u(k-1); outputs() does not change the state."""
    est = KalmanEstimator()
    d = est.design
    u0 = np.array([0.0, 0.0, 0.0, 0.01, 0.0])
    x0 = est.outputs(0.0, u0)
    assert np.array_equal(x0, est.outputs(0.0, u0))
    np.testing.assert_allclose(x0[:8], d["M8"] @ u0[:4], atol=1e-15)  # prior xhat0 = 0
    est.advance(0.0, 1.0, u0)
    u1 = np.array([0.001, 0.0, 0.0, 0.012, 0.5])
    prior = d["A8"] @ x0[:8] + d["B8"] * 0.5
    np.testing.assert_allclose(est.outputs(1.0, u1)[:8], prior + d["M8"] @ (u1[:4] - d["C8"] @ prior), atol=1e-15)
    deps = {p.name: p.depends_on for p in KalmanEstimator.OUTPUTS}
    assert deps["x_hat"] == ("y_m", "u_prev")
    with pytest.raises(BlockError, match="communication step expected Ts"):
        est.advance(1.0, 0.5, u1)


def _simulate_prediction(A, B, C, x, u_prev, du, Hp):
    """Predicted outputs by explicit simulation (independent of the stacked matrices)."""
    Hu = len(du)
    y, u = [], u_prev
    for i in range(Hp):
        if i < Hu:
            u = u + du[i]
        x = A @ x + B * u
        y.append(C @ x)
    return np.array(y)


def test_prediction_stacking_matches_simulation():
    p = MpcParams()
    d = mpc_design(p)
    A, B = auv_model()
    Ad, Bd = zoh(A, B, 1.0)
    A8, B8, C8 = augment_output_disturbance(Ad, Bd, np.eye(4), range(4))
    rng = np.random.default_rng(7)
    for _ in range(5):
        x = rng.normal(size=8) * 0.1
        du = rng.normal(size=p.Hu)
        up = float(rng.normal())
        np.testing.assert_allclose(d.predict(x, up, du), _simulate_prediction(A8, B8, C8, x, up, du, p.Hp),
                                   atol=1e-12)
    Psi, Ups, Theta = prediction_matrices(A8, B8, C8, p.Hp, p.Hu)
    assert Theta.shape == (p.Hp * 4, p.Hu) and np.all(Theta[:4 * 1, 1:] == 0)


@pytest.mark.parametrize("T_ref, w_u, u_target", [(0.0, 0.0, 0.0), (5.0, 0.0, 0.0), (0.0, 0.2, 0.4)],
                         ids=["default", "T_ref", "w_u"])
def test_unconstrained_equivalence(T_ref, w_u, u_target):
    """docs/seeds/mpc.md §6 test 8 (single step): with every bound removed the QP gives DeltaU* = H^-1 G,
    and H^-1 G is the least-squares optimum of the cost built by explicit simulation (with the
    seed's reference trajectory, eq. 11, and the MV weight as options)."""
    free = dict(u_min=-INF, u_max=INF, y_min=(-INF,) * 4, y_max=(INF,) * 4, T_ref=T_ref, w_u=w_u,
                u_target=u_target)
    ctrl = MpcController(**free)
    d = ctrl.design
    assert d.A.shape[0] == 0
    A, B = auv_model()
    Ad, Bd = zoh(A, B, 1.0)
    A8, B8, C8 = augment_output_disturbance(Ad, Bd, np.eye(4), range(4))
    rng = np.random.default_rng(11)
    wy = np.asarray(ctrl.p.w_y)
    Hp, Hu = ctrl.p.Hp, ctrl.p.Hu
    for k in range(10):
        x = rng.normal(size=8) * 0.05
        r = 0.1 * rng.normal()
        ctrl.u_prev = float(rng.normal())
        y = ctrl.outputs(float(k), np.concatenate([x, [r]]))
        w = np.array([0, 0, 0, r])
        du_closed = d.unconstrained(x, w, ctrl.u_prev)
        assert y[1] == pytest.approx(du_closed[0], abs=1e-9)
        # least squares on the simulated prediction:
        #   min |W(R - Y0 - S DU)|^2 + |w_du DU|^2 + |w_u (u(k-1) + Lam DU - u_target)|^2
        Y0 = _simulate_prediction(A8, B8, C8, x, ctrl.u_prev, np.zeros(Hu), Hp).reshape(-1)
        S = np.column_stack([(_simulate_prediction(A8, B8, C8, x, ctrl.u_prev, np.eye(Hu)[j], Hp).reshape(-1) - Y0)
                             for j in range(Hu)])
        W = np.tile(wy, Hp)
        y0 = C8 @ x
        a = np.exp(-np.arange(1, Hp + 1) / T_ref) if T_ref > 0 else np.zeros(Hp)
        Rv = np.concatenate([w - a[i] * (w - y0) for i in range(Hp)])
        Lam = np.tril(np.ones((Hp, Hu)))
        lhs = np.vstack([W[:, None] * S, ctrl.p.w_du * np.eye(Hu), w_u * Lam])
        rhs_ = np.concatenate([W * (Rv - Y0), np.zeros(Hu), w_u * (u_target - ctrl.u_prev) * np.ones(Hp)])
        du_ls = np.linalg.lstsq(lhs, rhs_, rcond=None)[0]
        np.testing.assert_allclose(du_closed, du_ls, atol=1e-9)


def test_rate_bound_is_hard():
    ctrl = MpcController(du_min=-0.1, du_max=0.1)
    y = ctrl.outputs(0.0, np.concatenate([np.zeros(8), [0.1]]))
    assert y[1] == pytest.approx(0.1, abs=1e-12) and y[1] <= 0.1
    assert ctrl.last.z[:4].max() <= 0.1 + 1e-12


class _OvershootingQp:
    """A QP back-end whose answer for the first move is a fixed value (a solver's last bits)."""

    name = "overshooting"

    def __init__(self, du0: float):
        self.du0 = du0

    def solve(self, q, xl, xu, bl, bu) -> QpResult:
        z = np.zeros(len(q))
        z[0] = self.du0
        return QpResult(z=z, ok=True, status="optimal", iterations=1, n_active=1)


def _ulps(x: float, n: int) -> float:
    """x moved n ulps away from zero."""
    for _ in range(n):
        x = math.nextafter(x, math.copysign(math.inf, x))
    return x


# u(k-1) values for which u(k-1) + 0.1 - u(k-1) rounds above 0.1 (0.3) or exactly (0, -0.7, 1.9)
U_PREVS = (0.0, 0.3, -0.7, 1.9)


@pytest.mark.parametrize("u_prev", U_PREVS)
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_rate_bound_holds_exactly_when_the_solver_overshoots_by_ulps(u_prev, sign):
    """The 0.10000000000000013 of a solver for a bound of 0.1 (9 ulps) must not reach the MV."""
    ctrl = MpcController(du_min=-0.1, du_max=0.1)
    ctrl.u_prev = sign * u_prev
    ctrl.qp = _OvershootingQp(_ulps(sign * 0.1, 9))
    y = ctrl.outputs(0.0, np.zeros(9))
    du = y[0] - ctrl.u_prev
    assert y[1] == du                                 # the reported move is the applied one
    assert -0.1 <= du <= 0.1                          # exactly, in floating point
    assert abs(du - sign * 0.1) <= 4 * math.ulp(1.0 + abs(u_prev))   # moved back, not beyond
    assert y[5] == y[0] - (ctrl.u_prev + ctrl.qp.du0) and y[5] != 0.0


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_mv_bound_holds_exactly_when_the_solver_overshoots_by_ulps(sign):
    ctrl = MpcController()
    ctrl.u_prev = sign * 1.5
    ctrl.qp = _OvershootingQp(_ulps(sign * 0.5, 9))   # u(k-1) + du is 2 ulps past the bound
    y = ctrl.outputs(0.0, np.zeros(9))
    assert y[0] == sign * 2.0 and y[5] != 0.0


def test_hard_bounded_move_on_random_moves_near_the_bounds():
    p = MpcParams(du_min=-0.07, du_max=0.11)
    gen = np.random.default_rng(15)
    for _ in range(2000):
        u_prev = float(gen.uniform(-2.0, 2.0))
        du = _ulps(float(gen.choice([p.du_min, p.du_max, p.u_max - u_prev, p.u_min - u_prev])),
                   int(gen.integers(0, 20)))
        u = hard_bounded_move(u_prev, du, p)
        assert p.u_min <= u <= p.u_max and p.du_min <= u - u_prev <= p.du_max, (u_prev, du, u)


def test_hard_bounded_move_leaves_a_move_inside_the_bounds_unchanged():
    p = MpcParams(du_min=-0.1, du_max=0.1)
    assert hard_bounded_move(0.5, 0.0625, p) == 0.5625 and hard_bounded_move(0.5, -0.0625, MpcParams()) == 0.4375


@pytest.mark.parametrize("N", [200])
def test_long_horizon_mpc_tends_to_lqr(N):
    """Analytic oracle (STYLE 10): unconstrained MPC with Hp = Hu = N -> infinite-horizon LQR on
    z = [x; u(k-1)], input Delta u, Q = C' W_y^2 C, R = w_du^2 (the MPC cost differs from the
    finite-horizon LQR cost only by the decision-free term y(k)' Q y(k))."""
    A, B = auv_model()
    Ad, Bd = zoh(A, B, 1.0)
    C = np.eye(4)
    wy = np.array([0.0, 0.0, 0.0, 1.0])
    w_du = 0.3
    Az = np.block([[Ad, Bd[:, None]], [np.zeros((1, 4)), np.ones((1, 1))]])
    Bz = np.concatenate([Bd, [1.0]])[:, None]
    Qz = np.zeros((5, 5))
    Qz[:4, :4] = C.T @ np.diag(wy ** 2) @ C
    Rz = np.array([[w_du ** 2]])
    P = solve_discrete_are(Az, Bz, Qz, Rz)
    K = np.linalg.solve(Rz + Bz.T @ P @ Bz, Bz.T @ P @ Az)[0]  # Delta u = -K z
    errs = []
    for n in (10, N):
        p = MpcParams(Hp=n, Hu=n, w_du=w_du, u_min=-INF, u_max=INF, y_min=(-INF,) * 4, y_max=(INF,) * 4)
        Kx, Kr, Ku = MpcDesign(Ad, Bd, C, p).first_move_gain()
        errs.append(np.max(np.abs(np.concatenate([Kx, [Ku]]) + K)))
    assert errs[1] <= TOL_LQR
    assert errs[0] > 1e3 * errs[1]  # a genuine limit, not a coincidence of Hp = 10
    # the output-disturbance states do not change the gain on the plant states
    p = MpcParams(u_min=-INF, u_max=INF, y_min=(-INF,) * 4, y_max=(INF,) * 4)
    Kx8, _, Ku8 = mpc_design(p).first_move_gain()
    Kx4, _, Ku4 = MpcDesign(Ad, Bd, C, p).first_move_gain()
    np.testing.assert_allclose(Kx8[:4], Kx4, atol=1e-12)
    assert Ku8 == pytest.approx(Ku4, abs=1e-12)


def _random_qp(seed):
    rng = np.random.default_rng(seed)
    n, m = 5, 12
    L = rng.normal(size=(n, n))
    P = L @ L.T + n * np.eye(n)
    q = rng.normal(size=n) * 10
    A = rng.normal(size=(m, n))
    bu = rng.uniform(0.1, 1.0, m)
    bl = np.where(rng.uniform(size=m) < 0.5, -INF, -bu)
    xl, xu = -0.5 * np.ones(n), 0.5 * np.ones(n)
    return P, q, A, bl, bu, xl, xu


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_solver_agreement_fixed_problem(seed):
    P, q, A, bl, bu, xl, xu = _random_qp(seed)
    out = {}
    for cls in (DaqpQp, OsqpQp):
        s = cls()
        s.setup(P, A)
        r = s.solve(q, xl, xu, bl, bu)
        assert r.ok, r.status
        out[cls.name] = r
    np.testing.assert_allclose(out["daqp"].z, out["osqp"].z, atol=TOL_QP_AGREE)
    assert out["daqp"].n_active > 0  # the problem has active constraints
    z, status = solve_qp(P, q, A, bl, bu, xl, xu, solver="osqp")
    np.testing.assert_allclose(z, out["daqp"].z, atol=TOL_QP_AGREE)


def test_infeasible_qp_reported_by_both_solvers():
    P = np.eye(2)
    A = np.array([[1.0, 0.0], [1.0, 0.0]])
    for cls in (DaqpQp, OsqpQp):
        s = cls()
        s.setup(P, A)
        r = s.solve(np.zeros(2), -np.ones(2), np.ones(2), np.array([0.5, -INF]), np.array([INF, 0.2]))
        assert not r.ok and "infeasible" in r.status.lower()


def test_mv_bounds_hard_and_soft_output_bound():
    """An aggressive set-point saturates dT1 exactly at +-2 N; a set-point beyond the soft theta
    bound is held at the bound with a tiny slack (rho_eps = 1e5)."""
    ctrl = MpcController(w_du=0.01)
    y = ctrl.outputs(0.0, np.concatenate([np.zeros(8), [0.19]]))
    assert y[0] == 2.0 and y[5] == 0.0  # hard bound met by the QP itself, no clipping
    ctrl = MpcController(u_max=20.0, u_min=-20.0, w_du=0.01)
    x = np.zeros(8)
    x[TH] = 0.19
    d = ctrl.design
    y = ctrl.outputs(0.0, np.concatenate([x, [0.3]]))
    du = ctrl.last.z[:4]
    pred = d.predict(x, 0.0, du)[:, TH]
    eps = y[2]
    assert np.all(pred <= 0.2 + eps + 1e-9)
    assert 0.0 < eps < 1e-3


def test_hard_output_constraint_infeasible_raises():
    x = np.zeros(8)
    x[TH] = 0.5  # already far above the 0.2 rad bound: no dT1 within +-2 N brings it back in one step
    soft = MpcController()
    y = soft.outputs(0.0, np.concatenate([x, [0.0]]))
    assert y[2] > 0.1
    hard = MpcController(hard_output_constraints=True)
    with pytest.raises(BlockError, match=r"QP failed at t = 0.0 s \(daqp: infeasible\).*hard output"):
        hard.outputs(0.0, np.concatenate([x, [0.0]]))
    hard_osqp = MpcController(hard_output_constraints=True, solver=1)
    with pytest.raises(BlockError, match=r"QP failed.*osqp.*infeasible"):
        hard_osqp.outputs(0.0, np.concatenate([x, [0.0]]))
    with pytest.raises(BlockError, match="not finite"):
        soft.outputs(1.0, np.full(9, np.nan))


def test_controller_state_contract():
    """outputs() leaves the state alone; get/set_state reproduces a run bit for bit; dt = Ts."""
    ctrl = MpcController()
    rng = np.random.default_rng(3)
    seq = [np.concatenate([rng.normal(size=8) * 0.02, [0.1]]) for _ in range(6)]
    for k in range(3):
        ctrl.step(float(k), 1.0, seq[k])
    snap = ctrl.get_state()
    first = [ctrl.step(float(k), 1.0, seq[k]).copy() for k in range(3, 6)]
    ctrl.set_state(snap)
    again = [ctrl.step(float(k), 1.0, seq[k]).copy() for k in range(3, 6)]
    np.testing.assert_array_equal(np.array(first), np.array(again))
    u_prev = ctrl.u_prev
    ctrl.outputs(6.0, seq[0])
    ctrl.outputs(6.0, seq[1])
    assert ctrl.u_prev == u_prev
    with pytest.raises(BlockError, match="communication step expected Ts = 1.0 s, got 0.5 s"):
        ctrl.advance(6.0, 0.5, seq[0])


def test_sources_edges():
    pulse = PulseSource(amplitude=0.1, t_start=10.0, duration=100.0)
    vals = [pulse.outputs(t, None)[0] for t in (9.0, 10.0, 109.0, 110.0)]
    assert vals == [0.0, 0.1, 0.1, 0.0]
    one = PulseSource(amplitude=0.05, t_start=250.0, duration=1.0)
    assert [one.outputs(t, None)[0] for t in (249.0, 250.0, 251.0)] == [0.0, 0.05, 0.0]
    # rounding of t = t0 + k h must not move an edge by a tick
    assert pulse.outputs(0.1 * 100, None)[0] == 0.1


@pytest.mark.parametrize("cls, kw, msg", [
    (MpcController, {"Hu": 11}, r"Hu: expected an integer in \[1, Hp = 10\], got 11"),
    (MpcController, {"w_du": 0.0}, r"w_du: expected a finite value > 0"),
    (MpcController, {"solver": 2}, r"solver: expected 0 \(DAQP\) or 1 \(OSQP\), got 2"),
    (MpcController, {"u_min": 2.0}, r"u_min, u_max: expected u_min < u_max"),
    (MpcController, {"w_y": (1.0, 1.0)}, r"w_y: expected 4 elements"),
    (MpcController, {"du_max": -1.0}, r"du_min, du_max: expected du_min < 0 < du_max"),
    (MpcController, {"T_ref": -1.0}, r"T_ref: expected a finite value >= 0"),
    (KalmanEstimator, {"gain_scale": 0.0}, r"gain_scale: expected a value in \(0, 1\], got 0.0"),
    (KalmanEstimator, {"output_integrators": (1.0, 2.0, 0.0, 1.0)}, r"output_integrators: expected 4 flags"),
    (KalmanEstimator, {"r_meas": 0.0}, r"r_meas: expected a finite value > 0"),
    (SquidPlant, {"x0": (0.0, 0.0)}, r"x0: expected 4 elements"),
    (SquidPlant, {"m": -1.0}, r"m: expected a value > 0, got -1.0"),
    (SquidPlant, {"Z_wdot": 60.0}, r"mass matrix: expected positive diagonal"),
    (SquidPlant, {"U0": float("nan")}, r"U0: expected a finite number"),
    (PulseSource, {"duration": 0.0}, r"duration: expected a value > 0, got 0.0"),
    (PulseSource, {"amplitude": float("nan")}, r"amplitude: expected a finite number"),
])
def test_parameter_validation(cls, kw, msg):
    with pytest.raises(ParameterError, match=msg):
        cls(**kw)


def test_registry_and_state_lists():
    from components.mpc import BLOCKS
    from components.registry import block_class

    for name in BLOCKS:
        assert name.startswith("mpc_")
        cls = block_class(name)
        blk = cls()
        st = blk.get_state()
        assert set(st) == set(cls.STATE)
        for port in cls.OUTPUTS:
            assert port.depends_on is not None


def test_maths_imports_no_fmi():
    root = Path(__file__).resolve().parents[2] / "components" / "mpc"
    for path in root.glob("*.py"):
        tree = ast.parse(path.read_text())
        names = {a.name.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.Import) for a in node.names}
        names |= {node.module.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.module}
        assert not names & {"fmpy", "pythonfmu"}, path
