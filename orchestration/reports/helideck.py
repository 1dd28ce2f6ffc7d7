"""Report of seed 001 (Li, Hu, Du 2025: active helideck, PPC with saturation-triggered boundaries).

``make helideck`` / ``python -m orchestration.reports.helideck [--out DIR] [--no-fmi]`` runs every
scenario of ``scenarios/helideck/`` through :func:`orchestration.run_scenario` (the FMUs unless
``--no-fmi``) and writes into ``results/helideck/`` (or ``--out``):

* ``<scenario>/``: the recorded run (CSV streamed by the master, every 10 ms);
* ``checks.csv``: the docs/seeds/helideck.md §14 acceptance checks 1-5 per run, measured value beside the threshold
  and the spec's reference simulation;
* ``ship_motion.csv``: check 6, standard deviations of the supply-vessel motion (600 s) against the
  docs/seeds/helideck.md §11.3 table, MSS RAO file and parametric Option B;
* ``cost.csv``: wall time and per-block cost per base step (set/get/doStep, from the master's
  profiler) of every run;
* figures mirroring the paper: ``fig02-04_ss2_states.png`` (z, phi, theta with rho_l, rho_u),
  ``fig05_ss2_tau.png`` (tau with limits), ``fig06_ss2_fhat.png`` (f and f_hat), ``fig07-09_ss4_states.png``,
  ``fig10_ss4_tau.png``, ``fig11_ss4_fhat.png``, ``fig12_ss4_kappa.png`` (kappa_1), plus
  ``nowave_states.png``, ``two_tone_fhat.png``, ``conventional_vs_stb.png`` and ``stress_9kN.png``.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from components.helideck import metrics as hm
from components.helideck.waves import HelideckShipMotion
from orchestration.paths import PROJECT
from orchestration.reports.common import out_folder, pyplot, report_command, report_parser, save
from orchestration.reports.tables import print_table, write_csv
from orchestration import load_scenario, run_scenario
from orchestration.master.profiling import format_profile

SCEN = PROJECT / "scenarios" / "helideck"
RUNS = ("nowave", "ss2", "ss4", "two_tone", "ss2_9kN", "ss4_9kN", "ss2_conventional", "ss2_9kN_conventional",
        "ss4_conventional")
STB_RUNS = ("nowave", "ss2", "ss4", "two_tone")
E_BOUND = np.array([0.01, 0.005, 0.005])
T_CONV, WINDOW = 20.0, 3.0
STRESS_E1_MAX = 1.5   # m, the bound tests/helideck puts on SS4 +-9 kN's excursion (measured 1.21 m)
#: docs/seeds/helideck.md §14 reference numbers (independent monolithic RK4 simulation)
REFERENCE = {
    "nowave": {"max_e_after20": "7.0e-6 m, 2.7e-17, 8.7e-15 rad", "guard_steps": "87", "max_tau1": "9002 N",
               "ade": "rms(f1-f1_hat) 0.012 N", "max_e1_after5": "0.43 m"},
    "ss2": {"max_e_after20": "1.9e-4 m, 2.9e-6, 2.8e-6 rad", "guard_steps": "83", "max_tau1": "<= 9553 N",
            "ade": "rms(f1-f1_hat) 1.0 N", "max_e1_after5": "0.43 m"},
    "ss4": {"max_e_after20": "9.0e-3 m, 7.2e-5, 3.8e-5 rad (outside windows)", "guard_steps": "79",
            "max_tau1": "<= 9553 N", "ade": "rms(f1-f1_hat) 502/251/492 N per block", "max_e1_after5": "0.40 m"},
    "two_tone": {"max_e_after20": "9.8e-4 m, 1.9e-5, 1.8e-5 rad", "guard_steps": "83", "max_tau1": "9014 N",
                 "ade": "4b: 4.26, 39.0, 37.3 %", "max_e1_after5": "-"},
    "ss2_9kN": {"max_e_after20": "max e1 1.9e-4 m", "guard_steps": "83", "max_tau1": "9000 N (sat. 4.6 %)",
                "ade": "-", "max_e1_after5": "0.43 m"},
    "ss4_9kN": {"max_e_after20": "diverged (|e1| > 1 m from 8.34 s)", "guard_steps": "-", "max_tau1": "-",
                "ade": "-", "max_e1_after5": "-"},
}
STATE_NAMES = (("z", "m"), ("phi", "rad"), ("theta", "rad"))
TAU_NAMES = (("tau_1 = F_z", "N"), ("tau_2 = M_phi", "N m"), ("tau_3 = M_theta", "N m"))
SEA = {"SS2": dict(hs=0.5, omega0=0.8, beta_mean=math.radians(30.0), spreading=2.0),
       "SS4": dict(hs=2.5, omega0=0.6, beta_mean=math.radians(120.0), spreading=3.0)}
SIGMA = {"SS2": (0.058, 0.045, 0.037, 0.16, 0.13, 0.19, 0.16), "SS4": (0.55, 0.38, 0.30, 1.33, 0.88, 0.84, 0.66)}
SIGMA_KEYS = ("heave", "heave_rate", "heave_acc", "roll_deg", "roll_rate_deg", "pitch_deg", "pitch_rate_deg")


def _events(name):
    p = load_scenario(SCEN / f"{name}.toml").components["landing"].parameters
    return [0.0] + [t for t, s in zip(p["event_times"], p["event_signs"]) if s != 0]


def _limits(name):
    p = load_scenario(SCEN / f"{name}.toml").components["sat"].parameters
    return np.asarray(p["lower"], float), np.asarray(p["upper"], float)


def _g(v, nd=3):
    if isinstance(v, (list, tuple, np.ndarray)):
        return ", ".join(_g(x, nd) for x in v)
    if v is None:
        return "-"
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "NO"
    return f"{float(v):.{nd}g}"


# ---- checks -------------------------------------------------------------------------------------
def _checks(name, res):
    """docs/seeds/helideck.md §14 checks 1-4 on one run: list of (check, measured, threshold, pass)."""
    t = res.time
    e, rl, ru = res.signal("ctrl.e"), res.signal("ctrl.rho_l"), res.signal("ctrl.rho_u")
    d, kappa, tau = res.signal("sat.delta"), res.signal("ctrl.kappa"), res.signal("sat.y")
    ng = res.signal("ctrl.n_guard")
    ev = _events(name)
    out = []
    out.append(("1a e inside (rho_l, rho_u), min margin", _g(hm.funnel_margin(e, rl, ru)), "> 0",
                hm.in_funnel(e, rl, ru)))
    gt = hm.guard_event_times(t, ng)
    out.append(("1b guard steps / only within 3 s of t=0 or an event",
                f"{int(ng[-1])} steps, last at {gt[-1] if gt.size else float('nan'):.3g} s", "windows",
                hm.events_only_in_windows(gt, ev, WINDOW)))
    mask = hm.outside_windows(t, ev, WINDOW)
    if t[-1] > T_CONV:
        me = hm.max_abs(t, e, T_CONV, mask=mask)
        out.append(("2 max|e| after 20 s, outside event windows [m, rad, rad]", _g(me), _g(E_BOUND),
                    bool(np.all(me < E_BOUND))))
    lo, hi = _limits(name)
    out.append(("3a max|tau| [N, N m, N m]", _g(np.max(np.abs(tau), axis=0), 5), _g(hi, 5),
                bool(np.all(tau >= lo) and np.all(tau <= hi))))
    early = t <= 0.5
    out.append(("3b roll/pitch saturated in the first 0.5 s [samples]",
                _g([np.sum(d[early, 1] != 0), np.sum(d[early, 2] != 0)]), "> 0",
                bool(np.any(d[early, 1] != 0) and np.any(d[early, 2] != 0))))
    settle = hm.kappa_settle_times(t, kappa, d)
    out.append(("3c ||kappa|| < 1e-3 after saturation ends [s]; max ||kappa||",
                f"{_g(max(settle) if settle else float('nan'))}; {_g(np.max(np.linalg.norm(kappa, axis=1)))}",
                "<= 10 s", bool(settle) and max(settle) <= 10.0))
    og = max(hm.opposite_side_growth(t, d[:, i], res.signal("ctrl.relax_l")[:, i],
                                     res.signal("ctrl.relax_u")[:, i], ng) for i in range(3))
    out.append(("3d non-driven side relaxation growth", _g(og), "0", og == 0.0))
    out.append(("    heave saturated fraction 5-20 s", _g(hm.saturated_fraction(t, d, 5.0, 20.0)[0]), "info", True))
    out.append(("    max e_1 after 5 s [m]", _g(np.max(e[t >= 5.0, 0])), "info", True))
    f, fh = res.signal("plant.f"), res.signal("ade.f_hat")
    if name == "two_tone":
        rel = hm.relative_rms_error(t, f, fh, res.signal("ship.tau_s"), 60.0, 120.0)
        out.append(("4b rms(f - f_hat)/rms(tau_s) over 60-120 s [%]", _g(100 * rel), "10, 60, 60",
                    bool(np.all(rel < np.array([0.10, 0.60, 0.60])))))
    elif t[-1] > T_CONV:
        rel = hm.relative_rms_error(t, f[:, 0], fh[:, 0], f[:, 0], T_CONV, np.inf)
        ok = bool(rel < 0.05) if name in ("ss2", "ss2_9kN") else True
        out.append(("4a rms(f1 - f1_hat)/rms(f1) after 20 s [%]; rms(f1 - f1_hat) [N]",
                    f"{_g(100 * rel)}; {_g(hm.rms(t, f[:, 0] - fh[:, 0], T_CONV)[()])}",
                    "5 % (SS2)" if name in ("ss2", "ss2_9kN") else "info", ok))
    return out


# ---- figures ------------------------------------------------------------------------------------
def _events_lines(ax, name):
    for te in _events(name)[1:]:
        ax.axvline(te, color="0.6", lw=0.6, ls=":")


def _fig_states(res, name, path, title):
    plt = pyplot()
    t = res.time
    q, rl, ru = res.signal("plant.q"), res.signal("ctrl.rho_l"), res.signal("ctrl.rho_u")
    fig, axes = plt.subplots(3, 2, figsize=(12, 8), gridspec_kw={"width_ratios": [1, 1.4]})
    zoom = t >= 15.0
    for i, (nm, unit) in enumerate(STATE_NAMES):
        for j, sel in enumerate((slice(None), zoom)):
            ax = axes[i, j]
            ax.plot(t[sel], q[sel, i], "C0", lw=1.0, label=nm)
            ax.plot(t[sel], rl[sel, i], "C3--", lw=0.9, label=r"$\rho_l$")
            ax.plot(t[sel], ru[sel, i], "C2--", lw=0.9, label=r"$\rho_u$")
            _events_lines(ax, name)
            ax.grid(True, alpha=0.3)
            ax.set_ylabel(f"{nm} [{unit}]")
            if j == 1:
                lim = 1.6 * max(np.max(np.abs(ru[zoom, i])), np.max(np.abs(rl[zoom, i])))
                ax.set_ylim(-lim, lim)
                ax.set_title(f"{nm}: t >= 15 s", fontsize=8)
        axes[i, 0].legend(fontsize=7, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(title, fontsize=10)
    save(fig, path)


def _fig_tau(res, name, path, title):
    plt = pyplot()
    t = res.time
    tau, tc = res.signal("sat.y"), res.signal("ctrl.tau_c")
    lo, hi = _limits(name)
    fig, axes = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
    for i, (nm, unit) in enumerate(TAU_NAMES):
        ax = axes[i]
        ax.plot(t, np.clip(tc[:, i], 2 * lo[i], 2 * hi[i]), "0.6", lw=0.8, label=r"$\tau_c$ (clipped at 2x limit)")
        ax.plot(t, tau[:, i], "C0", lw=1.0, label=r"$\tau$ (applied)")
        ax.axhline(lo[i], color="C3", lw=0.8, ls="--", label="limits")
        ax.axhline(hi[i], color="C3", lw=0.8, ls="--")
        _events_lines(ax, name)
        ax.set_ylabel(f"{nm} [{unit}]")
        ax.grid(True, alpha=0.3)
        if i == 0:
            ax.legend(fontsize=7, loc="lower right", ncol=3)
        else:
            # the moments saturate only right after t = 0 (+-200 N m) and are ~1 N m afterwards
            ax.set_yscale("symlog", linthresh=1.0)
            ax.set_title("(symmetric log scale, linear within +-1 N m)", fontsize=7)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title, fontsize=10)
    save(fig, path)


def _fig_fhat(res, name, path, title, f_name="plant.f"):
    plt = pyplot()
    t = res.time
    f, fh = res.signal(f_name), res.signal("ade.f_hat")
    fig, axes = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
    labels = (("f_1", "N"), ("f_2", "N m"), ("f_3", "N m"))
    for i, (nm, unit) in enumerate(labels):
        ax = axes[i]
        ax.plot(t, f[:, i], "C0", lw=1.0, label=f"${nm}$")
        ax.plot(t, fh[:, i], "C1--", lw=1.0, label=f"$\\hat{{{nm}}}$")
        _events_lines(ax, name)
        late = t >= 2.0
        lo_, hi_ = np.min(f[late, i]), np.max(f[late, i])
        pad = 0.3 * max(hi_ - lo_, 1e-3)
        ax.set_ylim(lo_ - pad, hi_ + pad)
        ax.set_ylabel(f"{nm} [{unit}]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title + " (y-range from the t >= 2 s part of f)", fontsize=10)
    save(fig, path)


def _fig_kappa(res, name, path, title):
    plt = pyplot()
    t = res.time
    k = res.signal("ctrl.kappa")
    d = res.signal("sat.delta")
    fig, axes = plt.subplots(3, 1, figsize=(10, 8))
    axes[0].plot(t, k[:, 0], "C0", lw=1.0)
    axes[0].set_ylabel(r"$\kappa_1$ [N]")
    sat1 = np.any(d[:, 0] != 0)
    axes[0].set_title("kappa_1 over the run" + ("" if sat1 else " (heave never saturates in this run: kappa_1 = 0)"),
                      fontsize=8)
    early = t <= 1.0
    for i, c in ((1, "C1"), (2, "C2")):
        axes[1].plot(t[early], k[early, i], c, lw=1.0, label=fr"$\kappa_{i + 1}$")
        axes[1].plot(t[early], d[early, i], c + ":", lw=1.0, label=fr"$\Delta\tau_{i + 1}$")
    axes[1].set_yscale("symlog", linthresh=1e-3)
    axes[1].set_ylabel("[N m]")
    axes[1].set_title("roll/pitch ADS states and saturation excess, first second", fontsize=8)
    axes[1].legend(fontsize=7, ncol=4)
    axes[2].plot(t, np.linalg.norm(k, axis=1), "C1", lw=1.0, label=r"$\|\kappa\|$")
    axes[2].plot(t, np.linalg.norm(d, axis=1), "C3", lw=0.8, alpha=0.7, label=r"$\|\Delta\tau\|$")
    axes[2].set_yscale("symlog", linthresh=1e-3)
    axes[2].set_ylabel("norms")
    axes[2].legend(fontsize=7)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    for ax in (axes[0], axes[2]):
        _events_lines(ax, name)
    for ax in axes:
        ax.set_xlabel("t [s]")
    fig.suptitle(title, fontsize=10)
    save(fig, path)


def _fig_conventional(runs, path):
    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(12, 6.5))
    for col, (stb, conv, label) in enumerate((("ss2", "ss2_conventional", "SS2, +-10 kN"),
                                              ("ss2_9kN", "ss2_9kN_conventional", "SS2, +-9 kN"))):
        for row, nm in enumerate((stb, conv)):
            res = runs.get(nm)
            if res is None:
                continue
            ax = axes[row, col]
            t = res.time
            sel = (t >= 4.0) & (t <= 12.0)
            ax.plot(t[sel], res.signal("ctrl.e")[sel, 0], "C0", lw=1.0, label="$e_1$")
            ax.plot(t[sel], res.signal("ctrl.rho_l")[sel, 0], "C3--", lw=0.9, label=r"$\rho_l$")
            ax.plot(t[sel], res.signal("ctrl.rho_u")[sel, 0], "C2--", lw=0.9, label=r"$\rho_u$")
            if not res.ok:
                ax.axvline(res.error.time, color="k", lw=1.0)
                ax.text(res.error.time, ax.get_ylim()[1] * 0.8, "  singular: run stopped", fontsize=7)
            kind = "saturation-triggered PPC" if row == 0 else "conventional PPC"
            ax.set_title(f"{label}: {kind}", fontsize=9)
            ax.grid(True, alpha=0.3)
            ax.set_ylabel("heave error [m]")
            ax.legend(fontsize=7, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle("Landing at 6 s: saturation-triggered boundaries vs the conventional PPC", fontsize=10)
    save(fig, path)


def _fig_stress(runs, path):
    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(12, 6.5))
    for col, nm in enumerate(("ss2_9kN", "ss4_9kN")):
        res = runs.get(nm)
        if res is None:
            continue
        t = res.time
        sel = t <= 30.0
        ax = axes[0, col]
        ax.plot(t[sel], res.signal("ctrl.e")[sel, 0], "C0", lw=1.0, label="$e_1$")
        ax.plot(t[sel], res.signal("ctrl.rho_l")[sel, 0], "C3--", lw=0.8, label=r"$\rho_l$")
        ax.plot(t[sel], res.signal("ctrl.rho_u")[sel, 0], "C2--", lw=0.8, label=r"$\rho_u$")
        ax.set_ylim(-0.6, 1.2)
        status = "stable" if res.ok and not np.any(np.abs(res.signal("ctrl.e")[t >= 10, 0]) > 1) else "diverged"
        ax.set_title(f"{nm}: heave error ({status})", fontsize=9)
        ax.legend(fontsize=7)
        ax.grid(True, alpha=0.3)
        ax = axes[1, col]
        ax.plot(t[sel], res.signal("sat.y")[sel, 0], "C0", lw=1.0, label=r"$\tau_1$")
        ax.axhline(-9000.0, color="C3", ls="--", lw=0.8)
        ax.axhline(9000.0, color="C3", ls="--", lw=0.8)
        ax.set_ylabel("F_z [N]")
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t [s]")
    fig.suptitle("Stress variants, heave limit +-9 kN (spec check 5)", fontsize=10)
    save(fig, path)


# ---- ship motion (check 6) -------------------------------------------------------------------------
def _ship_table():
    rows = []
    tt = np.arange(0.0, 600.0, 0.05)
    for sea, kw in SEA.items():
        for rao, label in ((1, "MSS file"), (2, "Option B")):
            b = HelideckShipMotion(rao_model=rao, seed=1, **kw)
            y = b.series(tt)
            s = hm.sigma_table(y[:, 3:6], y[:, 6:9], y[:, 9:12])
            for k, ref in zip(SIGMA_KEYS, SIGMA[sea]):
                rows.append([sea, label, k, _g(ref), _g(s[k]), f"{100 * (s[k] / ref - 1):+.1f} %",
                             "yes" if abs(s[k] / ref - 1) <= 0.25 else "NO"])
            rows.append([sea, label, "tau_s sigma [N, N m, N m]", "24 / 165 N; 0.1-0.8 N m",
                         _g(np.std(y[:, 0:3], axis=0)), "", ""])
    return rows


def _run_all(names, no_fmi: bool, out: Path) -> tuple[dict, list[list]]:
    """Every scenario of ``names``, profiled: (name -> RunResult, cost.csv rows)."""
    runs, cost_rows = {}, []
    mode = "FMU" if not no_fmi else "no-FMI"
    for name in names:
        t0 = time.perf_counter()
        res = run_scenario(SCEN / f"{name}.toml", no_fmi=no_fmi, out_dir=out / name, profile=True)
        wall = time.perf_counter() - t0
        runs[name] = res
        status = "ok" if res.ok else f"stopped: {res.error}"
        print(f"{name:<22} {wall:7.1f} s wall, {res.steps} steps  {status}")
        prof = res.profile or {}
        per_block = {k: sum(v.values()) for k, v in prof.items()}
        cost_rows.append([name, mode, f"{wall:.1f}", res.steps, f"{1e6 * wall / max(1, res.steps):.1f}"]
                         + [f"{1e6 * per_block.get(c, 0.0):.1f}" for c in
                            ("ship", "landing", "plant", "ade", "ctrl", "sat", "(master)")])
        if name == "ss4" and prof:
            print(f"\nPer-block cost per base step, {name} ({mode}):")
            print(format_profile(prof))
    return runs, cost_rows


def _check_rows(runs: dict) -> list[list]:
    """checks.csv rows of every run; a run that failed unexpectedly is dropped from ``runs``
    (nothing to check or plot)."""
    rows = []
    for name, res in list(runs.items()):
        expected_stop = "conventional" in name or name.endswith("9kN")
        if res.table.shape[0] < 2 or (not res.ok and not expected_stop):
            rows.append([name, "run", f"failed: {res.error}", "runs", "NO", "-"])
            del runs[name]
            continue
        outcome = _outcome_row(name, res)
        if outcome is not None:
            rows.append(outcome)
            continue
        for label, measured, thr, ok in _checks(name, res):
            rows.append([name, label, measured, thr, "yes" if ok else "NO", _reference(name, label)])
    return rows


def _outcome_row(name: str, res) -> list | None:
    """The one row of a run judged by how it ends (the conventional PPC's singularity, a stress
    variant that stops or leaves the checks' bounds); None for a run that gets the §14 checks."""
    if "conventional" in name:
        e = res.error
        singular = (not res.ok and e.component == "ctrl" and "conventional PPC singular" in e.message)
        what = (f"singular at {e.time:.4g} s (landing at 6 s)" if singular
                else (f"run failed otherwise: {e}" if e else "did not stop"))
        return [name, "comparison: the conventional PPC becomes singular", what,
                "stops after the landing", "yes" if singular else "NO", "-"]
    if not res.ok and name in ("ss2_9kN", "ss4_9kN"):
        return [name, "5 stress variant", f"stopped: {res.error.message[:70]}",
                "runs to the end", "NO", REFERENCE.get(name, {}).get("max_e_after20", "-")]
    e1 = res.signal("ctrl.e")[:, 0]
    late = res.time >= 10.0
    if np.any(np.abs(e1[late]) > 1.0):
        # SS4 at +-9 kN: the tests bound its excursion at the 100 s landing instead of checks 1-3
        k = int(np.argmax(np.abs(e1) * late))
        return [name, "5 stress variant: max |e1| after 10 s (checks 1b, 2, 3c do not hold)",
                f"max|e1| {abs(e1[k]):.3g} m at {res.time[k]:.4g} s; |e1| {abs(e1[-1]):.2g} m at the end",
                f"< {STRESS_E1_MAX} m", "yes" if abs(e1[k]) < STRESS_E1_MAX else "NO",
                REFERENCE.get(name, {}).get("max_e_after20", "-")]
    return None


def _reference(name: str, label: str) -> str:
    """The spec's reference value beside a check of :func:`_checks`."""
    ref = REFERENCE.get(name, {})
    if label.startswith("1b"):
        return ref.get("guard_steps", "-") + " steps"
    if label.startswith("2 "):
        return ref.get("max_e_after20", "-")
    if label.startswith("3a"):
        return ref.get("max_tau1", "-")
    if label.startswith("4"):
        return ref.get("ade", "-")
    if "max e_1 after 5" in label:
        return ref.get("max_e1_after5", "-")
    if label.startswith("3c"):
        return "0.34 s; ~71 (RK4 artefact, see ctrl docstring)" if name in STB_RUNS else "-"
    return "-"


def _figures(runs: dict, out: Path) -> list[str]:
    """The paper's figures and the extra ones, for the runs there are; returns the file names."""
    figs = []
    if "ss2" in runs:
        r = runs["ss2"]
        _fig_states(r, "ss2", out / "fig02-04_ss2_states.png", "Sea state 2, landing at 6 s: z, phi, theta with "
                    "rho_l, rho_u (paper Figs. 2-4)")
        _fig_tau(r, "ss2", out / "fig05_ss2_tau.png", "Sea state 2: control inputs with limits (paper Fig. 5)")
        _fig_fhat(r, "ss2", out / "fig06_ss2_fhat.png", "Sea state 2: f and its estimate (paper Fig. 6)")
        figs += ["fig02-04_ss2_states.png", "fig05_ss2_tau.png", "fig06_ss2_fhat.png"]
    if "ss4" in runs and runs["ss4"].ok:
        r = runs["ss4"]
        _fig_states(r, "ss4", out / "fig07-09_ss4_states.png", "Sea state 4, +10 % model, land 6 s / take off 50 s / "
                    "land 100 s: z, phi, theta with rho_l, rho_u (paper Figs. 7-9)")
        _fig_tau(r, "ss4", out / "fig10_ss4_tau.png", "Sea state 4: control inputs with limits (paper Fig. 10)")
        _fig_fhat(r, "ss4", out / "fig11_ss4_fhat.png", "Sea state 4: f and its estimate (paper Fig. 11)")
        _fig_kappa(r, "ss4", out / "fig12_ss4_kappa.png", "Sea state 4: ADS state kappa_1 (paper Fig. 12)")
        figs += ["fig07-09_ss4_states.png", "fig10_ss4_tau.png", "fig11_ss4_fhat.png", "fig12_ss4_kappa.png"]
    if "nowave" in runs:
        _fig_states(runs["nowave"], "nowave", out / "nowave_states.png", "No waves, landing at 6 s")
        figs.append("nowave_states.png")
    if "two_tone" in runs:
        _fig_fhat(runs["two_tone"], "two_tone", out / "two_tone_fhat.png",
                  "Two-tone tau_s, landing at 6 s: f and f_hat (check 4b)")
        figs.append("two_tone_fhat.png")
    if any("conventional" in n for n in runs):
        _fig_conventional(runs, out / "conventional_vs_stb.png")
        figs.append("conventional_vs_stb.png")
    if any(n.endswith("9kN") for n in runs):
        _fig_stress(runs, out / "stress_9kN.png")
        figs.append("stress_9kN.png")
    return figs


@report_command
def main(argv: list[str] | None = None) -> int:
    ap = report_parser("helideck", __doc__)
    ap.add_argument("--only", nargs="*", choices=RUNS, help="run only these scenarios")
    args = ap.parse_args(argv)
    out: Path = out_folder(args.out)

    runs, cost_rows = _run_all(args.only or RUNS, args.no_fmi, out)
    chk_rows = _check_rows(runs)
    header = ["run", "check", "measured", "threshold", "pass", "spec reference"]
    write_csv(out / "checks.csv", header, chk_rows)
    print_table("docs/seeds/helideck.md §14 acceptance checks", header, chk_rows)

    cheader = ["run", "mode", "wall s", "steps", "us/step", "ship us", "landing us", "plant us", "ade us",
               "ctrl us", "sat us", "master us"]
    write_csv(out / "cost.csv", cheader, cost_rows)
    print_table("Cost per base step (set + get + doStep per block; master loop)", cheader, cost_rows)

    srows = _ship_table()
    sheader = ["sea", "RAOs", "signal", "docs/seeds/helideck.md §11.3", "measured (seed 1, 600 s)", "deviation", "within 25 %"]
    write_csv(out / "ship_motion.csv", sheader, srows)
    print_table("Check 6: ship-motion statistics", sheader, srows)

    figs = _figures(runs, out)
    print(f"\nresults in {out}: checks.csv, cost.csv, ship_motion.csv, per-run CSV folders, "
          f"figures {', '.join(figs)}")
    return 0


if __name__ == "__main__":
    from orchestration.master.execution import exit_main
    raise SystemExit(exit_main(main()))
