"""Layers 2-3: the docs/seeds/auv.md §8 acceptance checks 1-12 on the closed loops of scenarios/auv through
``run_scenario`` (no-FMI; full 30 s horizons, about 0.5 s each), plus FMU runs and the
no-FMI/FMU agreement (marked ``fmu``).

Thresholds are the spec's (auv_gnppc.md §8) as named constants; where the spec gives none
(item 2, "converge"; item 9, "faster") the constant says which quantity and value was chosen.
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from components.auv import metrics as M
from components.auv.model import ModelParams, lumped_uncertainty
from orchestration import run_scenario

SCEN = Path(__file__).resolve().parents[2] / "scenarios" / "auv"
LIMITS = (100.0, 100.0, 100.0, 600.0, 600.0, 600.0)     # N.m x3 [reconstructed], N x3 [paper]
T_C = 4.0                                              # s, controller predefined time
T_PREDEF = math.sqrt(2.0) * T_C                        # s, Lemma 1 bound
# item 1
Z_MAX = 1.0                        # max_i |e_i|/rho_i for all t
T_CONVERGED = 3.0                  # s
THETA_TOL, POS_TOL = 1e-3, 1e-3    # rad, m (for every t >= T_CONVERGED)
# item 2 (spec: "converge within the predefined time"; chosen: |Omega_e| <= 20 % of |Omega_d| = 0.1
# rad/s under the unit-variance noise, |nu_e| <= 0.005 m/s = 1.2 % of |nu_d|, for t >= sqrt(2) T_c)
OMEGA_E_TOL, NU_E_TOL = 0.02, 0.005
# item 3
OBS_FROM = 2.0                     # s
OBS_REL_NOISE, OBS_REL_CLEAN = 0.15, 0.02
# item 4: thrust saturated only during the initial transient (before sqrt(2) T_c)
# item 5
T_INSIDE_C2 = 3.0                  # s, inside the envelope again (and well before 15 s)
# item 6
PULSE = (15.0, 15.5)               # s
Z_PUSHED = 5.0                     # "max |z| >> 1"
RETURN_WITHIN = 2.25               # s after the pulse ends, inside for good (spec revised 2026-12-18)
RETURN_WITHIN_5MS = 2.0            # s, the spec's earlier "~2 s", met when the loop is sampled at 5 ms
# item 8
RMSE_SLACK = 0.05                  # within +-5 % of the best
# item 10/11
T_FAIL = 1.0                       # s, failure flag within the first second
TOL_FMU = 1e-12
FMU_HORIZON = 2.0                  # s


def _run(name, **kw):
    return run_scenario(SCEN / f"{name}.toml", no_fmi=True, **kw)


@pytest.fixture(scope="module")
def case1():
    out = {ic: _run(f"case1_ic{ic}") for ic in (1, 2, 3)}
    for r in out.values():
        assert r.ok, r.error
    return out


@pytest.fixture(scope="module")
def case2():
    out = {ic: _run(f"case2_ic{ic}") for ic in (1, 2, 3)}
    for r in out.values():
        assert r.ok, r.error
    return out


@pytest.fixture(scope="module")
def case3():
    names = ("case3_proposed", "case3_method1", "case3_method2", "case3_proposed_b78", "case3_method1_b77",
             "case3_method2_b78")
    return {n: _run(n) for n in names}


def _delta(res, factor=1.2):
    """The true lumped uncertainty Delta from the recorded truth (docs/seeds/auv.md §1.3)."""
    return lumped_uncertainty(res.signal("plant.R"), res.signal("plant.xi"), res.signal("sat.y"),
                              res.signal("dist.tau_d"), ModelParams(), factor)


# --------------------------------------------------------------------------------------------
# Case 1 (Figs 5-12)
# --------------------------------------------------------------------------------------------
def test_item1_errors_stay_inside_the_envelope_for_all_ics(case1):
    for ic, r in case1.items():
        assert np.abs(r.signal("ctrl.z")).max() <= Z_MAX, ic


def test_item1_errors_converge_by_3_s(case1):
    for ic, r in case1.items():
        er, eb = M.error_norms(r.signal("ctrl.e"))
        late = r.time >= T_CONVERGED - 1e-9
        assert T_CONVERGED <= T_PREDEF
        assert er[late].max() < THETA_TOL, (ic, er[late].max())
        assert eb[late].max() < POS_TOL, (ic, eb[late].max())


def test_item2_velocities_converge_to_the_desired_within_the_predefined_time(case1):
    for ic, r in case1.items():
        xe = r.signal("ctrl.xi_e")
        late = r.time >= T_PREDEF
        assert np.abs(xe[late, :3]).max() < OMEGA_E_TOL, ic
        assert np.abs(xe[late, 3:]).max() < NU_E_TOL, ic
        # the velocities themselves approach the reference's (Figs 8-9): nu -> nu_d = [0.4123, 0, 0]
        assert abs(r.signal("plant.xi")[-1, 3] - r.signal("ref.xi_d")[-1, 3]) < NU_E_TOL + 0.01


def test_item3_observer_tracks_the_lumped_uncertainty_with_noise(case1):
    r = case1[1]
    m = r.time > OBS_FROM
    rel = M.relative_rms(r.signal("obs.delta_hat")[m], _delta(r)[m])
    assert rel <= OBS_REL_NOISE, rel


def test_item3_observer_tracks_the_lumped_uncertainty_without_noise():
    r = _run("case1_ic1", overrides={"dist.noise_std": [0.0] * 6})
    assert r.ok, r.error
    m = r.time > OBS_FROM
    rel = M.relative_rms(r.signal("obs.delta_hat")[m], _delta(r)[m])
    assert rel <= OBS_REL_CLEAN, rel


def test_item4_wrench_within_limits_and_thrust_saturated_only_initially(case1):
    for ic, r in case1.items():
        ta, tc = r.signal("sat.y"), r.signal("ctrl.tau_c")
        assert np.all(np.abs(ta) <= np.asarray(LIMITS) * (1 + 1e-12)), ic
        np.testing.assert_array_equal(ta, np.clip(tc, -np.asarray(LIMITS), LIMITS))
        t_sat = M.last_saturated(r.time, ta, LIMITS, slice(3, 6))
        assert t_sat is not None and t_sat < T_PREDEF, (ic, t_sat)      # large thrust at the start
        assert M.saturated(ta, LIMITS)[r.time > T_PREDEF].sum() == 0


def test_case1_noise_is_seeded_and_reproducible(case1):
    again = _run("case1_ic1", stop=1.0)
    np.testing.assert_array_equal(again.table, case1[1].table[: len(again.time)])
    other = _run("case1_ic1", stop=1.0, overrides={"dist.seed": 99})
    assert not np.array_equal(other.signal("dist.tau_d"), again.signal("dist.tau_d"))


# --------------------------------------------------------------------------------------------
# Case 2 (Figs 13-16)
# --------------------------------------------------------------------------------------------
def test_item5_every_ic_starts_outside_and_is_brought_inside(case2):
    for ic, r in case2.items():
        z = r.signal("ctrl.z")
        assert np.abs(z[0]).max() > 1.0, ic                  # starts outside (|z| > 1)
        assert np.all(np.isfinite(r.table)), ic              # the law stays defined
        t_out = M.last_time_outside(r.time, z, t_to=PULSE[0] - 1e-9)
        assert t_out is not None and t_out < T_INSIDE_C2, (ic, t_out)


def test_item6_pulse_pushes_the_attitude_outside(case2):
    for ic, r in case2.items():
        z = r.signal("ctrl.z")
        during = (r.time >= PULSE[0]) & (r.time <= PULSE[1] + 0.5)
        assert np.abs(z[during, :3]).max() > Z_PUSHED, ic
        assert np.abs(z[during, 3:]).max() < 1.0, ic        # position essentially unaffected


# Item 6 as revised in the spec (2026-12-18): "back inside for good within 2.25 s after the pulse
# ends". The earlier "~2 s" was read off a reference plant whose sub-steps had not converged (1.79 s);
# converged, the reference gives 2.06 s. Ours measures 2.06-2.07 s over the Case 2 ICs (outside until
# 17.56 s, inside for good from 17.57 s), so the margin to the threshold is about 0.18 s.
# Audit (2026-12): an independent monolithic re-implementation of the spec (numpy matrices, written
# from §1-§5 alone) agrees with these blocks to 4e-11 N.m over the first 2 s of case2_ic1 and gives
# the same 2.07 s. The number sits on a steep slope: during the pulse the pitch channel's
# disturbance -100 + 2 cos(0.2 t) = -102 N.m exceeds the 100 N.m limit, so the return time moves
# 0.33 s per N.m of pulse (99 N.m: 1.75 s, 101 N.m: 2.40 s), and it is set by the 0.01 s sampling of
# the saturated, wound-up loop (5 ms: 1.53 s, 2 ms: 1.26 s, with the plant at 1 ms sub-steps in all;
# a test below). The spec leaves the discretisation of the alpha_dot filter, the observer and the
# compensator open; the faithful ones give 2.07-2.12 s, and the biased ones that return sooner each
# break another check (exact-ZOH alpha_dot filter: 1.79 s, but Case 1 IC3 misses item 1 and the (78)
# bounds no longer lower RMSE_b, item 9; observer sub-steps with xi held: 1.85 s, but item 8 fails;
# a trapezoidal alpha_f update: 1.78 s, but item 1 fails).
# The docs/seeds/auv.md §5.4 caveat (rho_inf,R = 0.01 rad with >= 80 N.m pulses: saturated limit
# cycle) is reproduced exactly (test below), so the loop behaves like the spec's reference there.
def test_item6_attitude_back_inside_for_good_within_2_25_s_after_the_pulse(case2):
    for ic, r in case2.items():
        t_out = M.last_time_outside(r.time, r.signal("ctrl.z"), t_from=PULSE[0])
        assert t_out is not None and t_out - PULSE[1] <= RETURN_WITHIN, (ic, t_out)


FINE_STEP = 0.005                  # s, a finer controller sample for the diagnosis of item 6
PLANT_SUB = 0.001                  # s, the plant's sub-step in both runs (0.01 s / 10)


def test_item6_the_laws_return_within_2_s_when_sampled_at_5_ms(tmp_path):
    """Item 6's return time is set by the 0.01 s sample: the same blocks and gains sampled at 5 ms are
    back inside within 2 s (measured 1.53 s)."""
    text = (SCEN / "case2_ic1.toml").read_text()
    text, n_step = re.subn(r"(?m)^step = 0\.01\b", f"step = {FINE_STEP}", text)
    text, n_sub = re.subn(r"(?m)^n_sub = 10\b", f"n_sub = {round(FINE_STEP / PLANT_SUB)}", text)
    assert n_step == 1 and n_sub == 1
    path = tmp_path / "case2_ic1_5ms.toml"
    path.write_text(text)
    r = run_scenario(path, no_fmi=True, stop=PULSE[1] + 4.0)
    assert r.ok, r.error
    t_out = M.last_time_outside(r.time, r.signal("ctrl.z"), t_from=PULSE[0])
    assert t_out is not None and t_out + FINE_STEP - PULSE[1] <= RETURN_WITHIN_5MS, t_out


CAVEAT_RHOINF, CAVEAT_PULSE = 0.01, 80.0     # rad, N.m: docs/seeds/auv.md §5.4 caveat


def test_spec_5_4_caveat_small_attitude_bound_and_80_N_m_pulse_give_a_saturated_limit_cycle():
    """docs/seeds/auv.md §5.4: with rho_inf,R = 0.01 rad and pulses >= 80 N.m the reference fell into a saturated
    limit cycle; ours does too (the torque stays saturated and the attitude outside to the end)."""
    r = _run("case2_ic1", overrides={"ctrl.rhoinf_att": CAVEAT_RHOINF,
                                     "dist.pulse": [CAVEAT_PULSE, -CAVEAT_PULSE, CAVEAT_PULSE, 0.0, 0.0, 0.0]})
    assert r.ok, r.error
    late = r.time >= r.time[-1] - 5.0
    assert M.saturated(r.signal("sat.y"), LIMITS)[late, :3].any(axis=1).all()
    assert np.abs(r.signal("ctrl.z")[late, :3]).max() > Z_PUSHED


def test_item6_attitude_returns_and_stays_inside_without_failure(case2):
    for ic, r in case2.items():
        assert r.ok and r.time[-1] == pytest.approx(30.0)
        t_out = M.last_time_outside(r.time, r.signal("ctrl.z"), t_from=PULSE[0])
        assert t_out is not None and t_out < r.time[-1] - 5.0, (ic, t_out)   # inside for the last 5+ s


def test_item7_control_saturates_near_the_boundary_and_desaturates_afterwards(case2):
    for ic, r in case2.items():
        s = M.saturated(r.signal("sat.y"), LIMITS).any(axis=1)
        t = r.time
        assert s[t < 1.0].any(), ic                                     # at the start (outside)
        assert s[(t >= PULSE[0]) & (t < PULSE[1] + 0.5)].any(), ic     # just after 15 s
        assert not s[(t >= T_PREDEF) & (t < PULSE[0])].any(), ic       # unsaturated in between
        assert not s[t >= PULSE[1] + 5.0].any(), ic                    # and after the recovery


# --------------------------------------------------------------------------------------------
# Case 3 (Figs 17-24, Table 5)
# --------------------------------------------------------------------------------------------
def _rm_te(r):
    return M.rmse(r.signal("ctrl.e")), M.teci(r.signal("sat.y"))


def test_item8_all_three_succeed_and_the_proposed_needs_the_least_torque_effort(case3):
    runs = [case3[n] for n in ("case3_proposed", "case3_method1", "case3_method2")]
    for r in runs:
        assert r.ok, r.error
    (_, (tp, _)), (_, (t1, _)), (_, (t2, _)) = (_rm_te(r) for r in runs)
    assert tp < t1 and tp < t2, (tp, t1, t2)


def test_item8_proposed_rmse_within_5_percent_of_the_best(case3):
    rm = [_rm_te(case3[n])[0] for n in ("case3_proposed", "case3_method1", "case3_method2")]
    for k in (0, 1):               # RMSE_R, RMSE_b
        best = min(r[k] for r in rm)
        assert rm[0][k] <= (1 + RMSE_SLACK) * best, (k, rm)


def test_item9_proposed_under_tightened_bounds_78_converges_faster_without_failure(case3):
    """"Faster" measured by the RMSE of E_R and E_b (paper Table 5's accuracy index)."""
    orig, tight = case3["case3_proposed"], case3["case3_proposed_b78"]
    assert tight.ok, tight.error
    (r_o, b_o), _ = _rm_te(orig)
    (r_t, b_t), _ = _rm_te(tight)
    assert r_t < r_o and b_t < b_o, ((r_o, b_o), (r_t, b_t))
    # the error follows the faster envelope: it is inside it again by T_PREDEF and stays there
    assert M.last_time_outside(tight.time, tight.signal("ctrl.z"), t_from=0.0) is None or \
        M.last_time_outside(tight.time, tight.signal("ctrl.z")) < T_PREDEF


@pytest.mark.parametrize("name", ["case3_method1_b77", "case3_method2_b78"])
def test_items10_11_comparison_methods_hit_the_singularity_under_tightened_bounds(case3, name):
    r = case3[name]
    assert not r.ok
    err = r.error
    assert err.component == "ctrl"
    assert err.time < T_FAIL, err
    assert "singular" in err.message and ">= 1" in err.message, err.message
    # partial results stay: every sample up to the failure is recorded
    assert r.time[-1] == pytest.approx(err.time - 0.01)
    # the thrust is saturated up to the failure (Figs 22, 24)
    thrust = r.signal("sat.y")[:, 3:]
    assert M.saturated(r.signal("sat.y"), LIMITS)[-3:, 3:].any(axis=1).all()
    assert np.abs(thrust).max() == pytest.approx(600.0)


def test_failed_run_keeps_partial_results_on_disk(tmp_path):
    r = run_scenario(SCEN / "case3_method1_b77.toml", no_fmi=True, out_dir=tmp_path)
    assert not r.ok and r.csv_path.exists()
    rows = r.csv_path.read_text().strip().splitlines()
    assert len(rows) - 1 == len(r.time) and len(r.time) > 10


@pytest.mark.parametrize("method,name", [(1, "case3_method1"), (2, "case3_method2")])
def test_item12_swapping_only_the_transformation_turns_the_proposed_pipeline_into_a_method(case3, method, name):
    """Scenario level: case3_proposed with ctrl.method overridden is the comparison run, bit for bit."""
    swapped = _run("case3_proposed", overrides={"ctrl.method": method})
    assert swapped.ok == case3[name].ok
    np.testing.assert_array_equal(swapped.table, case3[name].table)


# --------------------------------------------------------------------------------------------
# through the FMUs
# --------------------------------------------------------------------------------------------
@pytest.mark.fmu
def test_no_fmi_equals_fmu_on_case1(fmus_built):
    a = run_scenario(SCEN / "case1_ic1.toml", no_fmi=True, stop=FMU_HORIZON)
    b = run_scenario(SCEN / "case1_ic1.toml", no_fmi=False, stop=FMU_HORIZON)
    assert a.ok and b.ok
    assert a.columns == b.columns
    assert np.abs(a.table - b.table).max() <= TOL_FMU


@pytest.mark.fmu
def test_singularity_through_the_fmus_stops_the_run_with_component_time_and_reason(fmus_built, tmp_path):
    a = run_scenario(SCEN / "case3_method1_b77.toml", no_fmi=True)
    b = run_scenario(SCEN / "case3_method1_b77.toml", no_fmi=False, out_dir=tmp_path)
    assert not b.ok and b.error.component == "ctrl"
    assert b.error.time == a.error.time < T_FAIL
    assert "classical PPC transformation singular" in b.error.message
    np.testing.assert_array_equal(a.table, b.table)
    assert b.csv_path.exists()
