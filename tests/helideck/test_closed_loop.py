"""docs/seeds/helideck.md §14 acceptance checks 1-5 on the co-simulated closed loops (``run_scenario``).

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

# ---- docs/seeds/helideck.md §14 thresholds ----------------------------------------------------------------------
T_CONVERGED = 20.0                      # s, check 2 / 4a: "after 20 s"
E_BOUND = np.array([0.01, 0.005, 0.005])  # m, rad, rad: rho_inf (check 2)
EVENT_WINDOW = 3.0                      # s, guard / convergence windows after t = 0 and events (1b, 2)
SAT_EARLY = 0.5                         # s, roll and pitch saturate within the first 0.5 s (3b)
KAPPA_TOL = 1e-3                        # ||kappa|| below this ... (3c)
KAPPA_SETTLE = 10.0                     # s ... within 10 s after saturation ends (3c)
ADE_SS2_REL = 0.05                      # rms(f1 - f1_hat) < 5 % rms(f1) after 20 s (4a)
ADE_TWO_TONE_REL = np.array([0.10, 0.60, 0.60])   # rms(f - f_hat)/rms(tau_s) over 60-120 s (4b)
TWO_TONE_WINDOW = (60.0, 120.0)         # s (4b)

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
# The spec's check 5 allows each stress run to diverge (its reference SS4 run does). Neither run
# diverges here, so the tests assert what holds instead of allowing anything.
SS4_9KN_E1_MAX = 1.5        # m, worst |e_1| after 10 s; measured 1.206 m (see the test's docstring)
SS4_9KN_RECOVERED = 110.0   # s, 10 s after the last landing: check 2's bounds hold again from here


def _checks_1_to_3(name, res):
    """The spec's 1a, 1b, 2, 3a, 3c, 3d on a stable run (assertions)."""
    e, rl, ru = _sig(res, "ctrl.e"), _sig(res, "ctrl.rho_l"), _sig(res, "ctrl.rho_u")
    assert hm.in_funnel(e, rl, ru)
    assert hm.events_only_in_windows(hm.guard_event_times(res.time, _sig(res, "ctrl.n_guard")), _events(name),
                                     EVENT_WINDOW)
    mask = hm.outside_windows(res.time, _events(name), EVENT_WINDOW)
    assert np.all(hm.max_abs(res.time, e, T_CONVERGED, mask=mask) < E_BOUND)
    _checks_3a_3d(name, res)
    d, kappa = _sig(res, "sat.delta"), _sig(res, "ctrl.kappa")
    assert max(hm.kappa_settle_times(res.time, kappa, d, KAPPA_TOL)) <= KAPPA_SETTLE


def _checks_3a_3d(name, res):
    lo, hi = _limits(name)
    tau = _sig(res, "sat.y")
    assert np.all(tau >= lo) and np.all(tau <= hi)
    d = _sig(res, "sat.delta")
    for i in range(3):
        assert hm.opposite_side_growth(res.time, d[:, i], _sig(res, "ctrl.relax_l")[:, i],
                                       _sig(res, "ctrl.relax_u")[:, i], _sig(res, "ctrl.n_guard")) == 0.0


@pytest.mark.slow
def test_check5_ss2_at_9kN_stays_inside_its_bounds():
    """Spec check 5, SS2 with the heave limit at +-9 kN: the run stays stable and meets checks 1a,
    1b, 2, 3a, 3c and 3d. Measured (2026-12-18): the heave command peaks at -8999.4 N after the
    6-s landing, just short of the limit; the guard acts 6.73-7.51 s (inside the 3-s window);
    max |e| after 20 s outside the event windows [1.98e-4 m, 2.24e-6 rad, 2.04e-6 rad] of
    [0.01, 0.005, 0.005]; kappa settles 7.85 s after the t = 0 roll/pitch saturation."""
    res = _run("ss2_9kN")
    assert res.ok, res.error
    _checks_1_to_3("ss2_9kN", res)


@pytest.mark.slow
def test_check5_ss4_at_9kN_runs_to_the_end_with_a_bounded_heave_excursion():
    """Spec check 5, SS4 (+10 %) with the heave limit at +-9 kN. The spec's reference diverges at
    the first landing; this loop survives all three events, and the test asserts what holds: the
    run reaches 150 s without a failure; the error stays inside its (guard-relaxed) funnel (1a);
    the applied input stays within the limits and only the driven side relaxes (3a, 3d); roll and
    pitch meet check 2's bound from 10 s on; heave's worst excursion after 10 s stays below
    ``SS4_9KN_E1_MAX``; all three errors are back within check 2's bounds from 110 s on.

    Measured (2026-12-18, the same to every printed digit with numpy 2.4.6 / scipy 1.17.1 and
    numpy 2.5.5 / scipy 1.18.1), what fails the spec's checks 1b, 2 and 3c: at the 100-s landing
    the estimator lags (no load in x_hat for the 50 s before), heave saturates for 14 % of
    95-110 s (episodes from 101.80 s to 103.95 s), the guard acts until 103.83 s (1b: 0.83 s past
    its 3-s window), |e_1| peaks at 1.206 m at 103.76 s (2: 0.01 m) and stays below 0.01 m from
    106.49 s on; between the saturation episodes, 0.02 s apart, kappa cannot settle (3c), and it
    settles 0.42 s after the last one. Max |e| from 110 s: [1.6e-3 m, 1.6e-5 rad, 1.2e-5 rad];
    roll and pitch from 10 s: [9.9e-5, 6.0e-5] rad.

    The bound: the peak sits on the saturated landing transient and moves with the heave limit by
    about 5 % per 10 N (measured 1.266 m at +-8990 N, 1.149 m at +-9010 N), while two numpy/scipy
    generations give the same figure. 1.5 m (+24 %) leaves room for changes of the order of a 50 N
    shift of the heave authority and fails on a loop that lost more, on the way to the divergence
    the spec's reference shows (|e_1| > 1 m from 8.34 s on, for good). The figure belongs to this
    sea realisation (seed 1): seeds 2 and 3 give 0.682 m and 1.976 m, both recovering as here.
    """
    res = _run("ss4_9kN")
    assert res.ok, res.error
    assert res.time[-1] == pytest.approx(load_scenario(SCEN / "ss4_9kN.toml").stop)
    e = _sig(res, "ctrl.e")
    assert hm.in_funnel(e, _sig(res, "ctrl.rho_l"), _sig(res, "ctrl.rho_u"))
    _checks_3a_3d("ss4_9kN", res)
    after10 = res.time >= 10.0
    assert np.all(np.abs(e[after10, 1:]).max(axis=0) < E_BOUND[1:])
    assert np.abs(e[after10, 0]).max() < SS4_9KN_E1_MAX
    assert np.all(np.abs(e[res.time >= SS4_9KN_RECOVERED]).max(axis=0) < E_BOUND)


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
