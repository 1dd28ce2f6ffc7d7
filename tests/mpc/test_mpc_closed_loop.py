"""Layers 2-3: the docs/seeds/mpc.md §6 acceptance checks on the closed loop through ``run_scenario``
(no-FMI for most checks; one FMU run and a no-FMI/FMU agreement check, marked ``fmu``)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from components.mpc.controller import MpcParams, mpc_design
from components.mpc.metrics import constraint_audit, timing_metrics
from components.mpc.qp import INF
from orchestration import run_scenario

SCEN = Path(__file__).resolve().parents[2] / "scenarios" / "mpc"
CASE_A, CASE_B = SCEN / "case_a.toml", SCEN / "case_b.toml"

# docs/seeds/mpc.md §6 thresholds
T_SP_A = (15.0, 25.0)         # s
T_DU_A = (18.0, 32.0)         # s, d_u = 0.25 N
T_SP_B = (40.0, 60.0)         # s
T_DU_RATIO_B = 2.0            # t_du(B) >= 2 t_du(A)
T_SP_RATIO = 2.0              # t_sp(B) > 2 t_sp(A)
U_BOUND, U_SLACK = 2.0, 1e-9  # |dT1| <= 2 + 1e-9 N
THETA_BOUND, SURGE_BOUND = 0.2, 5.0
OFFSET_A = 1e-4               # rad, |theta - theta_ref| at 249 s (Case A)
OFFSET_B = 1e-3               # rad, at 349 s (Case B, d_y = 0)
TOL_SOLVERS = 1e-6            # N, DAQP vs OSQP moves
TOL_UNCONSTRAINED = 1e-9      # N, QP vs H^-1 G
TOL_FMU = 1e-12               # no-FMI vs FMU
FMU_HORIZON = 60.0            # s, short horizon of the FMU agreement run


def _run(path, **kw):
    res = run_scenario(path, no_fmi=True, **kw)
    assert res.ok, res.error
    return res


def _metrics(res):
    return timing_metrics(res.time, res.signal("plant.theta"), res.signal("ref.y"))


def _at(res, t):
    return int(np.argmin(np.abs(res.time - t)))


@pytest.fixture(scope="module")
def run_a():
    return _run(CASE_A)


@pytest.fixture(scope="module")
def run_b():
    return _run(CASE_B)


def test_case_A_timing(run_a):
    m = _metrics(run_a)
    assert T_SP_A[0] <= m["t_sp"] <= T_SP_A[1], m
    assert T_DU_A[0] <= m["t_du"] <= T_DU_A[1], m


def test_case_B_timing(run_a, run_b):
    ma, mb = _metrics(run_a), _metrics(run_b)
    assert T_SP_B[0] <= mb["t_sp"] <= T_SP_B[1], mb
    assert mb["t_du"] >= T_DU_RATIO_B * ma["t_du"], (ma, mb)


def test_ordering(run_a, run_b):
    assert _metrics(run_b)["t_sp"] > T_SP_RATIO * _metrics(run_a)["t_sp"]


@pytest.mark.parametrize("case", ["A", "B"])
def test_constraints(case, run_a, run_b):
    """Hard MV bound always met; in the nominal scenario the soft theta and u bounds are inactive
    (|theta| stays near 0.1 rad, u near 0), so the slack is exactly 0 and no clipping happens."""
    res = run_a if case == "A" else run_b
    au = constraint_audit(res.signal("mpc.u"), res.signal("plant.x")[:, 3], res.signal("plant.x")[:, 0],
                          res.signal("mpc.epsilon"))
    assert au["max_abs_dT1"] <= U_BOUND + U_SLACK
    assert np.all(res.signal("mpc.epsilon") == 0.0)
    assert np.all(res.signal("mpc.clip") == 0.0)
    assert au["max_abs_theta"] < 0.75 * THETA_BOUND and au["max_abs_u"] < 0.01 * SURGE_BOUND  # inactive
    assert np.all(res.signal("mpc.qp_status") == 1.0)


def test_offset_free(run_a):
    e = run_a.signal("plant.theta") - run_a.signal("ref.y")
    assert abs(e[_at(run_a, 249.0)]) < OFFSET_A  # despite d_u = 0.25 N since 150 s
    res_b = _run(CASE_B, overrides={"dist_y.amplitude": 0.0})
    e_b = res_b.signal("plant.theta") - res_b.signal("ref.y")
    assert abs(e_b[_at(res_b, 349.0)]) < OFFSET_B


@pytest.mark.parametrize("bounds", [None, 1.2], ids=["nominal", "mv_bound_active"])
def test_solver_agreement(bounds, run_a):
    """DAQP (default) and OSQP give the same moves over the whole Case A run; the second run
    tightens the MV bound to +-1.2 N so that the bound is active (holding 0.1 rad needs 1.635 N)."""
    over = {} if bounds is None else {"mpc.u_min": -bounds, "mpc.u_max": bounds}
    daqp = run_a if bounds is None else _run(CASE_A, overrides=over)
    osqp = _run(CASE_A, overrides={**over, "mpc.solver": 1})
    np.testing.assert_allclose(osqp.signal("mpc.du"), daqp.signal("mpc.du"), atol=TOL_SOLVERS, rtol=0)
    if bounds is not None:
        assert np.max(daqp.signal("mpc.n_active")) > 0
        assert np.max(np.abs(daqp.signal("mpc.u"))) == bounds  # exactly at the hard bound


def test_unconstrained_equivalence():
    """With every bound removed the closed-loop moves equal the first element of H^-1 G evaluated
    on the recorded estimate, set-point and previous move (checks the stacking of Psi, Ups, Theta
    and the cost in the running block)."""
    free = {"mpc.u_min": -INF, "mpc.u_max": INF, "mpc.y_min": [-INF] * 4, "mpc.y_max": [INF] * 4}
    res = _run(CASE_A, overrides=free)
    d = mpc_design(MpcParams(u_min=-INF, u_max=INF, y_min=(-INF,) * 4, y_max=(INF,) * 4))
    x = res.signal("est.x_hat")
    r = res.signal("ref.y")
    u = res.signal("mpc.u")
    u_prev = np.concatenate([[0.0], u[:-1]])
    du_closed = np.array([d.unconstrained(x[k], np.array([0, 0, 0, r[k]]), u_prev[k])[0] for k in range(len(u))])
    np.testing.assert_allclose(res.signal("mpc.du"), du_closed, atol=TOL_UNCONSTRAINED, rtol=0)
    # the constrained and the unconstrained runs coincide here: no bound is ever active
    np.testing.assert_allclose(res.signal("mpc.du"), _run(CASE_A).signal("mpc.du"), atol=1e-9, rtol=0)


def test_hard_output_bounds_infeasible_stops_cleanly():
    """A pitch pulse of 0.5 rad with hard theta bounds of +-0.2 rad makes the QP infeasible once
    the prediction can no longer stay inside: the run stops with the MPC named, no silent input."""
    res = run_scenario(CASE_A, no_fmi=True, overrides={"mpc.hard_output_constraints": True,
                                                       "dist_y.amplitude": 0.5})
    assert not res.ok
    assert res.error.component == "mpc"
    assert res.error.time == 250.0
    assert "QP failed" in res.error.message and "infeasible" in res.error.message
    assert res.time[-1] <= 250.0


@pytest.mark.fmu
def test_fmu_case_A_agrees_with_no_fmi(fmus_built):
    """Case A through the five FMUs on a short horizon: bit-level agreement with the no-FMI run,
    and the set-point timing of Case A."""
    fmu = run_scenario(CASE_A, no_fmi=False, stop=FMU_HORIZON)
    assert fmu.ok, fmu.error
    py = run_scenario(CASE_A, no_fmi=True, stop=FMU_HORIZON)
    assert fmu.columns == py.columns
    assert np.max(np.abs(fmu.table - py.table)) <= TOL_FMU
    e = fmu.signal("plant.theta") - fmu.signal("ref.y")
    from components.mpc.metrics import settling_time
    assert T_SP_A[0] <= settling_time(fmu.time, e, 10.0, 60.0) <= T_SP_A[1]


@pytest.mark.fmu
def test_fmu_infeasible_qp_stops_cleanly(fmus_built):
    """The same infeasible hard-constrained QP through the FMUs: the MPC FMU reports the
    BlockError message, the master stops at that tick and names the component."""
    res = run_scenario(CASE_A, no_fmi=False, stop=260.0,
                       overrides={"mpc.hard_output_constraints": True, "dist_y.amplitude": 0.5})
    assert not res.ok
    assert res.error.component == "mpc"
    assert res.error.time == 250.0
    assert "QP failed" in res.error.message and "infeasible" in res.error.message


TOL_MULTIRATE = 1e-12  # ZOH over 4 x 0.25 s vs 1 x 1 s differs by rounding only


def test_multirate_plant_stepped_finer(tmp_path, run_a):
    """Base step 0.25 s with the estimator and the MPC on step_multiple = 4 (Ts = 1 s): the
    master holds their outputs between their steps and the delayed edge still delivers u(k-1), so
    the samples at whole seconds equal the single-rate run (the plant is exact for any step)."""
    text = CASE_A.read_text().replace("step = 1.0\n", "step = 0.25\n", 1)
    for comp in ("est", "mpc"):
        text = text.replace(f'[components.{comp}]\nfmu = "mpc_', f'[components.{comp}]\nstep_multiple = 4\nfmu = "mpc_')
    assert text.count("step_multiple = 4") == 2
    path = tmp_path / "case_a_multirate.toml"
    path.write_text(text)
    fine = _run(path)
    idx = np.nonzero(np.isclose(fine.time % 1.0, 0.0))[0]
    assert len(idx) == len(run_a.time)
    for sig in ("plant.x", "mpc.u", "est.x_hat"):
        np.testing.assert_allclose(fine.signal(sig)[idx], run_a.signal(sig), atol=TOL_MULTIRATE, rtol=0)
    # dT1 is held over each 1 s interval
    u = fine.signal("mpc.u")
    assert np.all(u[1:4] == u[0]) and np.all(u[41:44] == u[40])
