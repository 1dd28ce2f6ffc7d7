"""Spec §14 acceptance checks 1-5 on the co-simulated closed loops (``run_scenario``).

Every scenario runs once per session (no-FMI; the FMU layer has its own tests below). SS2 (60 s),
no waves (60 s) and the conventional-PPC comparisons run by default; SS4 (150 s), the two-tone ADE
test (120 s) and the +-9 kN stress variants are ``slow`` (``make helideck`` runs them too).
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from components.helideck import metrics as hm
from orchestration import load_scenario, run_scenario

SCEN = Path(__file__).resolve().parents[2] / "scenarios" / "helideck"

# ---- spec §14 thresholds ----------------------------------------------------------------------
T_CONVERGED = 20.0                      # s, check 2 / 4a: "after 20 s"
E_BOUND = np.array([0.01, 0.005, 0.005])  # m, rad, rad: rho_inf (check 2)
EVENT_WINDOW = 3.0                      # s, guard / convergence windows after t = 0 and events (1b, 2)
SAT_EARLY = 0.5                         # s, roll and pitch saturate within the first 0.5 s (3b)
KAPPA_TOL = 1e-3                        # ||kappa|| below this ... (3c)
KAPPA_SETTLE = 10.0                     # s ... within 10 s after saturation ends (3c)
ADE_SS2_REL = 0.05                      # rms(f1 - f1_hat) < 5 % rms(f1) after 20 s (4a)
ADE_TWO_TONE_REL = np.array([0.10, 0.60, 0.60])   # rms(f - f_hat)/rms(tau_s) over 60-120 s (4b)
TWO_TONE_WINDOW = (60.0, 120.0)         # s (4b)
DIVERGED_E1 = 1.0                       # m: a stress run with |e_1| beyond this after 10 s diverged
                                        # (the spec's reference describes its divergence as |e_1| > 1 m)

DEFAULT_RUNS = ("ss2", "nowave")
SLOW_RUNS = ("ss4", "two_tone")


@lru_cache(maxsize=None)
def _run(name: str):
    return run_scenario(SCEN / f"{name}.toml", no_fmi=True)


def _events(name: str) -> list[float]:
    """t = 0 and every landing/take-off time of the scenario (from the file, not hard-coded)."""
    p = load_scenario(SCEN / f"{name}.toml").components["landing"].parameters
    return [0.0] + [t for t, s in zip(p["event_times"], p["event_signs"]) if s != 0]


def _limits(name: str):
    p = load_scenario(SCEN / f"{name}.toml").components["sat"].parameters
    return np.asarray(p["lower"], float), np.asarray(p["upper"], float)


def _sig(res, name):
    return res.signal(name)


ALL_RUNS = ([pytest.param(n, id=n) for n in DEFAULT_RUNS]
            + [pytest.param(n, id=n, marks=pytest.mark.slow) for n in SLOW_RUNS])


@pytest.fixture(scope="module", params=ALL_RUNS)
def run(request):
    res = _run(request.param)
    assert res.ok, res.error
    return request.param, res


# ---- check 1: prescribed performance ------------------------------------------------------------
def test_check1a_error_inside_the_boundaries(run):
    name, res = run
    e, rl, ru = _sig(res, "ctrl.e"), _sig(res, "ctrl.rho_l"), _sig(res, "ctrl.rho_u")
    assert hm.in_funnel(e, rl, ru), hm.funnel_margin(e, rl, ru)


def test_check1b_guard_acts_only_after_t0_or_events(run):
    name, res = run
    times = hm.guard_event_times(res.time, _sig(res, "ctrl.n_guard"))
    assert hm.events_only_in_windows(times, _events(name), EVENT_WINDOW), times


# ---- check 2: convergence -----------------------------------------------------------------------
def test_check2_convergence_after_20s_outside_event_windows(run):
    name, res = run
    mask = hm.outside_windows(res.time, _events(name), EVENT_WINDOW)
    worst = hm.max_abs(res.time, _sig(res, "ctrl.e"), T_CONVERGED, mask=mask)
    assert np.all(worst < E_BOUND), worst


# ---- check 3: saturation handling ---------------------------------------------------------------
def test_check3a_applied_input_within_limits(run):
    name, res = run
    lo, hi = _limits(name)
    tau = _sig(res, "sat.y")
    assert np.all(tau >= lo) and np.all(tau <= hi)


def test_check3b_roll_and_pitch_saturate_in_the_first_half_second(run):
    name, res = run
    d = _sig(res, "sat.delta")
    early = res.time <= SAT_EARLY
    assert np.any(d[early, 1] != 0) and np.any(d[early, 2] != 0)


def test_check3c_kappa_active_during_saturation_and_decays(run):
    name, res = run
    d, kappa = _sig(res, "sat.delta"), _sig(res, "ctrl.kappa")
    nk = np.linalg.norm(kappa, axis=1)
    sat = np.any(d != 0, axis=1)
    # kappa is a state driven by dtau: it is non-zero from the sample after a saturation starts.
    assert np.all(nk[1:][sat[:-1] & sat[1:]] > 0)
    for i in range(3):
        for t0, t1, _ in hm.saturation_episodes(res.time, d[:, i]):
            assert np.max(nk[(res.time > t0) & (res.time <= t1 + KAPPA_SETTLE)]) > 0, (i, t0)
    settle = hm.kappa_settle_times(res.time, kappa, d, KAPPA_TOL)
    assert settle and max(settle) <= KAPPA_SETTLE, settle


def test_check3d_only_the_driven_side_relaxes(run):
    name, res = run
    d, rl, ru = _sig(res, "sat.delta"), _sig(res, "ctrl.relax_l"), _sig(res, "ctrl.relax_u")
    ng = _sig(res, "ctrl.n_guard")
    for i in range(3):
        assert hm.opposite_side_growth(res.time, d[:, i], rl[:, i], ru[:, i], ng) == 0.0, i


# ---- check 4: disturbance estimation ------------------------------------------------------------
def test_check4a_ss2_estimates_the_total_disturbance():
    res = _run("ss2")
    f, fh = _sig(res, "plant.f"), _sig(res, "ade.f_hat")
    rel = hm.relative_rms_error(res.time, f[:, 0], fh[:, 0], f[:, 0], T_CONVERGED, np.inf)
    assert rel < ADE_SS2_REL, rel


@pytest.mark.slow
def test_check4b_two_tone_ship_disturbance_is_estimated():
    res = _run("two_tone")
    assert res.ok, res.error
    f, fh = _sig(res, "plant.f"), _sig(res, "ade.f_hat")
    tau_s = _sig(res, "ship.tau_s")
    rel = hm.relative_rms_error(res.time, f, fh, tau_s, *TWO_TONE_WINDOW)
    assert np.all(rel < ADE_TWO_TONE_REL), rel


# ---- check 5: the +-9 kN stress variants ----------------------------------------------------------
def _diverged(res) -> bool:
    if not res.ok:
        return True
    e1 = _sig(res, "ctrl.e")[:, 0]
    return bool(np.any(np.abs(e1[res.time >= 10.0]) > DIVERGED_E1))


def _checks_1_to_3(name, res):
    """The spec's 1a, 1b, 2, 3a, 3c, 3d on a stable run (assertions)."""
    e, rl, ru = _sig(res, "ctrl.e"), _sig(res, "ctrl.rho_l"), _sig(res, "ctrl.rho_u")
    assert hm.in_funnel(e, rl, ru)
    assert hm.events_only_in_windows(hm.guard_event_times(res.time, _sig(res, "ctrl.n_guard")), _events(name),
                                     EVENT_WINDOW)
    mask = hm.outside_windows(res.time, _events(name), EVENT_WINDOW)
    assert np.all(hm.max_abs(res.time, e, T_CONVERGED, mask=mask) < E_BOUND)
    lo, hi = _limits(name)
    tau = _sig(res, "sat.y")
    assert np.all(tau >= lo) and np.all(tau <= hi)
    d, kappa = _sig(res, "sat.delta"), _sig(res, "ctrl.kappa")
    assert max(hm.kappa_settle_times(res.time, kappa, d, KAPPA_TOL)) <= KAPPA_SETTLE
    for i in range(3):
        assert hm.opposite_side_growth(res.time, d[:, i], _sig(res, "ctrl.relax_l")[:, i],
                                       _sig(res, "ctrl.relax_u")[:, i], _sig(res, "ctrl.n_guard")) == 0.0


STRESS = [pytest.param("ss2_9kN", id="ss2_9kN"), pytest.param("ss4_9kN", id="ss4_9kN")]


@pytest.mark.slow
@pytest.mark.parametrize("name", STRESS)
def test_check5_stress_variant_if_stable_meets_checks_1_to_3(name):
    """Spec check 5, the strict half: a stress run that stays stable must meet checks 1-3."""
    res = _run(name)
    if _diverged(res):
        pytest.skip(f"{name} diverged (allowed by check 5): {res.error}")
    _checks_1_to_3(name, res)


@pytest.mark.slow
@pytest.mark.xfail(strict=False, reason="spec §14 check 5: a +-9 kN heave limit leaves almost no margin over the "
                   "landing transient (~9.1 kN; 8.1 kN static with +10 %). The reference diverges in SS4 and survives "
                   "SS2 marginally. Here SS4 survives the 6-s landing, but at the 100-s landing the estimator (no "
                   "load in x_hat for 50 s) lags, heave saturates ~2 s, the guard relaxes the funnel and e_1 "
                   "reaches ~1 m before recovering: checks 1b/2 fail. Open work (estimator speed/tuning).")
@pytest.mark.parametrize("name", STRESS)
def test_check5_stress_variant_stays_stable(name):
    res = _run(name)
    assert not _diverged(res), res.error
    _checks_1_to_3(name, res)


# ---- the conventional-PPC comparison --------------------------------------------------------------
CONVENTIONAL = [pytest.param("ss2_conventional", id="ss2"), pytest.param("ss2_9kN_conventional", id="ss2_9kN"),
                pytest.param("ss4_conventional", id="ss4")]


@pytest.mark.parametrize("name", CONVENTIONAL)
def test_conventional_ppc_becomes_singular_at_the_landing(name):
    """The paper's comparison: without saturation-triggered boundaries the landing drives the error
    onto the fixed boundary, the transformation is singular and the run stops cleanly."""
    res = _run(name)
    assert not res.ok
    assert res.error.component == "ctrl"
    assert "conventional PPC singular" in res.error.message and "heave" in res.error.message
    landing = _events(name)[1]
    assert landing < res.error.time < landing + EVENT_WINDOW
    # Results up to the failure are kept, and the error was inside the funnel until then.
    assert res.time[-1] <= res.error.time
    assert hm.in_funnel(_sig(res, "ctrl.e"), _sig(res, "ctrl.rho_l"), _sig(res, "ctrl.rho_u"))


# ---- FMU layer ------------------------------------------------------------------------------------
FMU_HORIZON = 2.0          # s, short SS2 horizon of the agreement test
FMU_REL_TOL = 1e-12        # relative to each signal's magnitude (see the test's docstring)


@pytest.mark.fmu
def test_fmu_and_no_fmi_runs_agree(fmus_built):
    """SS2 through the FMUs and through the Python blocks directly.

    The agreement is measured relative to each signal's scale: the FMU face evaluates outputs at
    t = t_prev + h (what FMI 2 hands it), the no-FMI master at t0 + k h; the last-bit difference in
    t reaches the 7 kN heave command as ~1e-12 N.
    """
    a = run_scenario(SCEN / "ss2.toml", no_fmi=False, stop=FMU_HORIZON, fmu_dir=fmus_built)
    b = run_scenario(SCEN / "ss2.toml", no_fmi=True, stop=FMU_HORIZON)
    assert a.ok and b.ok, (a.error, b.error)
    assert a.columns == b.columns and a.table.shape == b.table.shape
    scale = np.maximum(1.0, np.max(np.abs(b.table), axis=0))
    assert np.max(np.abs(a.table - b.table) / scale) <= FMU_REL_TOL


@pytest.mark.fmu
def test_fmu_conventional_ppc_stops_cleanly(fmus_built):
    res = run_scenario(SCEN / "ss2_conventional.toml", no_fmi=False, fmu_dir=fmus_built)
    assert not res.ok
    assert res.error.component == "ctrl" and "conventional PPC singular" in res.error.message
    ref = _run("ss2_conventional")
    assert res.error.time == pytest.approx(ref.error.time)
