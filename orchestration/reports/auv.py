"""Report of seed 000 (An et al., JMSE 2026: globally nonsingular PPC of an AUV on SE(3)): ``make auv``.

Runs every scenario of ``scenarios/auv`` (Case 1: three initial configurations with noise; Case 2:
reduced bounds and the 15-15.5 s pulse; Case 3: the proposed method against comparison methods 1
and 2, and the tightened bounds (77)/(78)) through :func:`orchestration.run_scenario`, plus Case 1
IC1 with the noise switched off (the spec's noise-free observer check), and writes into
``results/auv/`` (or ``--out``):

* ``<scenario>/<scenario>.csv`` (+ ``.npz``, ``run.json``): one recorded run per scenario file;
  a run that fails (the comparison methods' singularity, an expected outcome of Case 3) keeps
  its samples up to the failure;
* ``runs.csv``: every run, ``ok`` or ``failed at t = ... s`` with the component and the reason;
* ``table5.csv``: RMSE and TECI per method (paper Table 5 layout; docs/seeds/auv.md §7 definitions);
* ``acceptance.csv``: the docs/seeds/auv.md §8 checks 1-11 with measured value, threshold and verdict;
* ``perf.csv``: real-time factor of Case 1 IC1 through the FMUs and without FMI, their ratio and
  each block's cost per step (profiled run);
* ``fig05_configuration.png`` ... ``fig24_method2_b78_thrust.png``: the paper's Figs 5-24.

Usage: ``python -m orchestration.reports.auv [--out DIR] [--no-fmi]``
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from components.auv import metrics as M
from components.auv.model import ModelParams, lumped_uncertainty
from orchestration.paths import PROJECT
from orchestration.reports.common import out_folder, pyplot, report_command, report_parser, save
from orchestration.reports.tables import print_table, write_csv
from orchestration import run_scenario

SCEN = PROJECT / "scenarios" / "auv"
LIMITS = (100.0, 100.0, 100.0, 600.0, 600.0, 600.0)
T_PREDEF = math.sqrt(2.0) * 4.0
CASE1 = ("case1_ic1", "case1_ic2", "case1_ic3")
CASE2 = ("case2_ic1", "case2_ic2", "case2_ic3")
CASE3 = ("case3_proposed", "case3_method1", "case3_method2")
CASE3_TIGHT = ("case3_proposed_b78", "case3_method1_b77", "case3_method2_b78")
LABEL = {"case3_proposed": "proposed", "case3_method1": "method 1 [29]", "case3_method2": "method 2 [33]",
         "case3_proposed_b78": "proposed, bounds (78)", "case3_method1_b77": "method 1, bounds (77)",
         "case3_method2_b78": "method 2, bounds (78)"}
NOISE_OFF = "case1_ic1_noise_off"
IC_COLORS = ("tab:blue", "tab:red", "tab:green")
M_COLORS = {"case3_proposed": "tab:blue", "case3_method1": "tab:orange", "case3_method2": "tab:green",
            "case3_proposed_b78": "tab:purple", "case3_method1_b77": "tab:orange", "case3_method2_b78": "tab:green"}


def status(res) -> str:
    """"ok" or "failed at t = ... s: component: reason" (as the paper reports a failed task)."""
    if res.ok:
        return "ok"
    e = res.error
    return f"failed at t = {e.time:.2f} s ({e.component}: {e.message})"


def _delta(res) -> np.ndarray:
    return lumped_uncertainty(res.signal("plant.R"), res.signal("plant.xi"), res.signal("sat.y"),
                              res.signal("dist.tau_d"), ModelParams(), 1.2)


# --------------------------------------------------------------------------------------------
# acceptance checks (docs/seeds/auv.md §8 items 1-11), measured on the runs
# --------------------------------------------------------------------------------------------
def acceptance(runs) -> list[list]:
    rows = []

    def add(item, what, measured, threshold, ok):
        rows.append([item, what, measured, threshold, "pass" if ok else "FAIL"])

    c1 = [runs[n] for n in CASE1]
    zmax = max(float(np.abs(r.signal("ctrl.z")).max()) for r in c1)
    add(1, "Case 1: max_i |e_i|/rho_i over all t, all ICs", f"{zmax:.3f}", "<= 1", zmax <= 1.0)
    late = [(M.error_norms(r.signal("ctrl.e")), r.time >= 3.0 - 1e-9) for r in c1]
    th = max(float(er[m].max()) for (er, _), m in late)
    pb = max(float(eb[m].max()) for (_, eb), m in late)
    add(1, "Case 1: max |Theta| for t >= 3 s", f"{th:.2e} rad", "< 1e-3 rad", th < 1e-3)
    add(1, "Case 1: max |b_e| for t >= 3 s", f"{pb:.2e} m", "< 1e-3 m", pb < 1e-3)
    om = max(float(np.abs(r.signal("ctrl.xi_e")[r.time >= T_PREDEF, :3]).max()) for r in c1)
    nu = max(float(np.abs(r.signal("ctrl.xi_e")[r.time >= T_PREDEF, 3:]).max()) for r in c1)
    add(2, "Case 1: max |Omega_e| for t >= sqrt(2) T_c", f"{om:.2e} rad/s", "< 0.02 rad/s (chosen)", om < 0.02)
    add(2, "Case 1: max |nu_e| for t >= sqrt(2) T_c", f"{nu:.2e} m/s", "< 0.005 m/s (chosen)", nu < 0.005)
    for name, thr in ((CASE1[0], 0.15), (NOISE_OFF, 0.02)):
        r = runs[name]
        m = r.time > 2.0
        rel = M.relative_rms(r.signal("obs.delta_hat")[m], _delta(r)[m])
        add(3, f"observer RMS(Delta_hat - Delta)/RMS(Delta), t > 2 s, {'noise on' if name == CASE1[0] else 'noise off'}",
            f"{100 * rel:.2f} %", f"<= {100 * thr:.0f} %", rel <= thr)
    tsat = max((M.last_saturated(r.time, r.signal("sat.y"), LIMITS, slice(3, 6)) or 0.0) for r in c1)
    over = max(float(np.max(np.abs(r.signal("sat.y")) / np.asarray(LIMITS))) for r in c1)
    add(4, "Case 1: max |tau_a|/limit", f"{over:.3f}", "<= 1", over <= 1.0 + 1e-12)
    add(4, "Case 1: last time the thrust is saturated", f"{tsat:.2f} s", "initial transient (< sqrt(2) T_c)",
        tsat < T_PREDEF)
    c2 = [runs[n] for n in CASE2]
    z0 = min(float(np.abs(r.signal("ctrl.z")[0]).max()) for r in c2)
    add(5, "Case 2: min over ICs of max|z(0)|", f"{z0:.2f}", "> 1 (starts outside)", z0 > 1.0)
    tin = max(M.last_time_outside(r.time, r.signal("ctrl.z"), t_to=15.0 - 1e-9) or 0.0 for r in c2)
    add(5, "Case 2: last time outside before the pulse", f"{tin:.2f} s", "< 3 s", tin < 3.0)
    zp = min(float(np.abs(r.signal("ctrl.z")[(r.time >= 15.0) & (r.time <= 16.0), :3]).max()) for r in c2)
    add(6, "Case 2: max |z_att| during/after the pulse", f"{zp:.1f}", ">> 1", zp > 5.0)
    tback = max((M.last_time_outside(r.time, r.signal("ctrl.z"), t_from=15.0) or 15.5) - 15.5 for r in c2)
    add(6, "Case 2: back inside for good after the pulse ends", f"{tback:.2f} s", "within 2.25 s", tback <= 2.25)
    sat_mid = any(M.saturated(r.signal("sat.y"), LIMITS)[(r.time >= T_PREDEF) & (r.time < 15.0)].any() for r in c2)
    sat_start = all(M.saturated(r.signal("sat.y"), LIMITS)[r.time < 1.0].any() for r in c2)
    sat_pulse = all(M.saturated(r.signal("sat.y"), LIMITS)[(r.time >= 15.0) & (r.time < 16.0)].any() for r in c2)
    add(7, "Case 2: saturated at the start / after 15 s / not in between", f"{sat_start} / {sat_pulse} / {sat_mid}",
        "True / True / False", sat_start and sat_pulse and not sat_mid)
    rm = {n: M.rmse(runs[n].signal("ctrl.e")) for n in CASE3 + CASE3_TIGHT}
    te = {n: M.teci(runs[n].signal("sat.y")) for n in CASE3 + CASE3_TIGHT}
    ok3 = all(runs[n].ok for n in CASE3)
    add(8, "Case 3: all three methods succeed (relaxed bounds)", str(ok3), "True", ok3)
    p, m1, m2 = CASE3
    add(8, "Case 3: TECI_T proposed < method 1, method 2", f"{te[p][0]:.2f} < {te[m1][0]:.2f}, {te[m2][0]:.2f}",
        "proposed least", te[p][0] < te[m1][0] and te[p][0] < te[m2][0])
    for k, lab in ((0, "RMSE_R"), (1, "RMSE_b")):
        best = min(rm[n][k] for n in CASE3)
        add(8, f"Case 3: {lab} proposed / best", f"{rm[p][k] / best:.4f}", "<= 1.05", rm[p][k] <= 1.05 * best)
    tp = CASE3_TIGHT[0]
    add(9, "Case 3: proposed under (78) succeeds", status(runs[tp]), "ok", runs[tp].ok)
    add(9, "Case 3: RMSE_R, RMSE_b under (78) vs original", f"{rm[tp][0]:.4f}, {rm[tp][1]:.4f} vs "
        f"{rm[p][0]:.4f}, {rm[p][1]:.4f}", "lower (faster convergence)", rm[tp][0] < rm[p][0] and rm[tp][1] < rm[p][1])
    for item, n in ((10, "case3_method1_b77"), (11, "case3_method2_b78")):
        r = runs[n]
        t_f = r.error.time if r.error is not None else math.inf
        sat = bool(M.saturated(r.signal("sat.y"), LIMITS)[-3:, 3:].any(axis=1).all()) if len(r.time) >= 3 else False
        add(item, f"Case 3: {LABEL[n]} fails (singularity) within 1 s, thrust saturated up to it",
            status(r).split(" (")[0] + f", saturated: {sat}", "failed at t < 1 s", (not r.ok) and t_f < 1.0 and sat)
    return rows


# --------------------------------------------------------------------------------------------
# figures (paper Figs 5-24)
# --------------------------------------------------------------------------------------------
def _errors_figure(plt, runs, names, comps, ylabels, title, path, labels=None, tmax=None, zoom=None):
    """Error components e_i with +-rho_i(t), one row per component, one line per run.

    ``zoom=(t0, t1)`` adds a right-hand column over that window (steady state, the pulse...).
    """
    ncol = 2 if zoom else 1
    fig, axes = plt.subplots(len(comps), ncol, figsize=(8.5 + 3.5 * (ncol - 1), 2.2 * len(comps)), squeeze=False,
                             gridspec_kw={"width_ratios": [2, 1][:ncol]})
    same_rho = all(np.array_equal(runs[n].signal("ctrl.rho"), runs[names[0]].signal("ctrl.rho")) for n in names)
    for k, i in enumerate(comps):
        for col in range(ncol):
            ax = axes[k, col]
            t0, t1 = (zoom if col == 1 else (0.0, tmax if tmax is not None else runs[names[0]].time[-1]))
            ymax = 0.0
            for j, n in enumerate(names):
                r = runs[n]
                c = IC_COLORS[j % 3] if labels is None else M_COLORS.get(n, IC_COLORS[j % 3])
                e, rho = r.signal("ctrl.e")[:, i], r.signal("ctrl.rho")[:, i]
                m = (r.time >= t0) & (r.time <= t1)
                ax.plot(r.time[m], e[m], color=c, lw=1.1, label=labels[j] if labels else n)
                if not same_rho or j == 0:
                    rc = "k" if same_rho else c
                    ax.plot(r.time[m], rho[m], color=rc, lw=0.8, ls="--")
                    ax.plot(r.time[m], -rho[m], color=rc, lw=0.8, ls="--")
                if m.any():
                    ymax = max(ymax, float(np.abs(e[m]).max()))
                    if col == 1:
                        ymax = max(ymax, float(rho[m].min()))
                if not r.ok and t0 <= r.error.time <= t1:
                    ax.axvline(r.error.time, color=c, ls=":", lw=1.0)
                    ax.text(r.error.time, 0.0, f" failed at t = {r.error.time:.2f} s", color=c, fontsize=7)
            ax.set_xlim(t0, t1)
            ax.set_ylim(-1.6 * ymax, 1.6 * ymax)
            ax.grid(True, alpha=0.3)
            if col == 0:
                ax.set_ylabel(ylabels[k])
    axes[0, 0].legend(fontsize=7, loc="upper right", ncol=3)
    axes[-1, 0].set_xlabel("time [s]   (dashed: +-rho(t))")
    if zoom:
        axes[0, 1].set_title(f"zoom {zoom[0]:g}-{zoom[1]:g} s", fontsize=8)
        axes[-1, 1].set_xlabel("time [s]")
    fig.suptitle(title, fontsize=9)
    return save(fig, path)


def _wrench_figure(plt, runs, names, idx, ylabels, limit, title, path, labels=None, tmax=None):
    fig, axes = plt.subplots(3, 1, figsize=(8.5, 6.6), sharex=True)
    for k, (ax, i) in enumerate(zip(axes, idx)):
        for j, n in enumerate(names):
            r = runs[n]
            c = IC_COLORS[j % 3] if labels is None else M_COLORS.get(n, IC_COLORS[j % 3])
            ax.plot(r.time, r.signal("sat.y")[:, i], color=c, lw=0.9, label=labels[j] if labels else n)
            if not r.ok:
                ax.axvline(r.error.time, color=c, ls=":", lw=1.0)
        for b in (-limit, limit):
            ax.axhline(b, color="k", ls=":", lw=1.0)
        ax.set_ylabel(ylabels[k])
        ax.set_ylim(-1.15 * limit, 1.15 * limit)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper right", ncol=3)
    if tmax is not None:
        axes[-1].set_xlim(0.0, tmax)
    axes[-1].set_xlabel(f"time [s]   (dotted: +-{limit:g} limit)")
    fig.suptitle(title, fontsize=9)
    return save(fig, path)


ATT = [r"$\Theta_1$ [rad]", r"$\Theta_2$ [rad]", r"$\Theta_3$ [rad]"]
POS = [r"$b_{e,1}$ [m]", r"$b_{e,2}$ [m]", r"$b_{e,3}$ [m]"]
TORQUE = ["Mx [N.m]", "My [N.m]", "Mz [N.m]"]
THRUST = ["Fx [N]", "Fy [N]", "Fz [N]"]
IC_LABELS = ["IC1", "IC2", "IC3"]


def figures(runs, out: Path) -> list[Path]:
    """The paper's Figs 5-24 from the runs of :func:`main`; returns the files written."""
    plt = pyplot()
    paths = [_fig_configuration(plt, runs, out / "fig05_configuration.png")]
    paths.append(_errors_figure(plt, runs, CASE1, (0, 1, 2), ATT, "Fig 6: attitude errors with +-rho(t), Case 1",
                                out / "fig06_attitude_errors.png", IC_LABELS, tmax=10.0, zoom=(3.0, 30.0)))
    paths.append(_errors_figure(plt, runs, CASE1, (3, 4, 5), POS, "Fig 7: position errors with +-rho(t), Case 1",
                                out / "fig07_position_errors.png", IC_LABELS, tmax=10.0, zoom=(3.0, 30.0)))
    paths += _figs_velocity(plt, runs, out)
    paths.append(_fig_observer(plt, runs[CASE1[0]], out / "fig10_observer.png"))
    paths.append(_wrench_figure(plt, runs, CASE1, (0, 1, 2), TORQUE, 100.0, "Fig 11: control torque tau_a, Case 1",
                                out / "fig11_torque.png", IC_LABELS, tmax=10.0))
    paths.append(_wrench_figure(plt, runs, CASE1, (3, 4, 5), THRUST, 600.0, "Fig 12: control thrust tau_a, Case 1",
                                out / "fig12_thrust.png", IC_LABELS, tmax=10.0))
    # Case 2
    paths.append(_errors_figure(plt, runs, CASE2, (0, 1, 2), ATT,
                                "Fig 13: attitude errors, Case 2 (reduced initial bounds, pulse 15-15.5 s)",
                                out / "fig13_attitude_errors.png", IC_LABELS, zoom=(14.5, 19.0)))
    paths.append(_errors_figure(plt, runs, CASE2, (3, 4, 5), POS, "Fig 14: position errors, Case 2",
                                out / "fig14_position_errors.png", IC_LABELS, zoom=(14.5, 19.0)))
    paths.append(_wrench_figure(plt, runs, CASE2, (0, 1, 2), TORQUE, 100.0, "Fig 15: control torque, Case 2",
                                out / "fig15_torque.png", IC_LABELS))
    paths.append(_wrench_figure(plt, runs, CASE2, (3, 4, 5), THRUST, 600.0, "Fig 16: control thrust, Case 2",
                                out / "fig16_thrust.png", IC_LABELS))
    # Case 3
    paths += _figs_error_functions(plt, runs, out)
    paths += _figs_failed_methods(plt, runs, out)
    return paths


def _fig_configuration(plt, runs, path: Path) -> Path:
    """Fig 5: the trajectories of Case 1 in 3-D, the body x-axis every 5 s."""
    fig = plt.figure(figsize=(7.5, 6.5))
    ax = fig.add_subplot(111, projection="3d")
    bd = runs[CASE1[0]].signal("ref.b_d")
    ax.plot(bd[:, 0], bd[:, 1], bd[:, 2], "k--", lw=1.2, label="desired")
    for j, n in enumerate(CASE1):
        r = runs[n]
        b, R = r.signal("plant.b"), r.signal("plant.R")
        ax.plot(b[:, 0], b[:, 1], b[:, 2], color=IC_COLORS[j], lw=1.2, label=f"IC{j + 1}")
        for k in range(0, len(r.time), 500):   # body x-axis every 5 s
            x_ax = R[k, [0, 3, 6]]
            ax.quiver(b[k, 0], b[k, 1], b[k, 2], *(0.8 * x_ax), color=IC_COLORS[j], lw=0.8)
    ax.invert_zaxis()
    ax.set_xlabel("north [m]")
    ax.set_ylabel("east [m]")
    ax.set_zlabel("down [m]")
    ax.legend(fontsize=8)
    ax.set_title("Fig 5: configuration of the AUV (arrows: body x-axis every 5 s), Case 1", fontsize=9)
    return save(fig, path)


def _figs_velocity(plt, runs, out: Path) -> list[Path]:
    """Figs 8 and 9: angular and linear velocities of Case 1 against the desired ones."""
    r0 = runs[CASE1[0]]
    paths = []
    for fig_no, sl, unit, title in ((8, slice(0, 3), "rad/s", "angular"), (9, slice(3, 6), "m/s", "linear")):
        fig, axes = plt.subplots(3, 1, figsize=(8.5, 6.6), sharex=True)
        names = ("p", "q", "r") if fig_no == 8 else ("u", "v", "w")
        for k, ax in enumerate(axes):
            ax.plot(r0.time, r0.signal("ref.xi_d")[:, sl][:, k], "k--", lw=1.0, label="desired")
            for j, n in enumerate(CASE1):
                ax.plot(runs[n].time, runs[n].signal("plant.xi")[:, sl][:, k], color=IC_COLORS[j], lw=0.9,
                        label=f"IC{j + 1}")
            ax.set_ylabel(f"{names[k]} [{unit}]")
            ax.grid(True, alpha=0.3)
        axes[0].legend(fontsize=7, ncol=4)
        axes[-1].set_xlim(0, 10)
        axes[-1].set_xlabel("time [s]")
        fig.suptitle(f"Fig {fig_no}: {title} velocities against the desired ones, Case 1", fontsize=9)
        paths.append(save(fig, out / f"fig{fig_no:02d}_{title}_velocity.png"))
    return paths


def _fig_observer(plt, r0, path: Path) -> Path:
    """Fig 10: the observer's estimate against the lumped uncertainty, Case 1 IC1."""
    D, Dh = _delta(r0), r0.signal("obs.delta_hat")
    fig, axes = plt.subplots(6, 1, figsize=(8.5, 10), sharex=True)
    for k, ax in enumerate(axes):
        ax.plot(r0.time, D[:, k], color="0.55", lw=0.6, label=r"true $\Delta$ (incl. noise)")
        ax.plot(r0.time, Dh[:, k], color="tab:red", lw=1.0, label=r"$\hat\Delta$")
        ax.set_ylabel((TORQUE + THRUST)[k])
        ax.grid(True, alpha=0.3)
        lo, hi = np.percentile(D[r0.time > 0.5, k], [0.5, 99.5])
        pad = 0.3 * (hi - lo) + 1.0
        ax.set_ylim(lo - pad, hi + pad)
    axes[0].legend(fontsize=7, ncol=2)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle("Fig 10: disturbance-observer estimate against the lumped uncertainty, Case 1 IC1", fontsize=9)
    return save(fig, path)


def _figs_error_functions(plt, runs, out: Path) -> list[Path]:
    """Figs 17-20: E_R and E_b of the three methods, and of the proposed one under both bounds."""
    paths = []
    for fig_no, names, tag in ((17, CASE3, "three methods"), (19, ("case3_proposed", "case3_proposed_b78"),
                                                              "proposed, original vs tightened (78) bounds")):
        for k, (lab, unit) in enumerate(((r"$E_R = |\Theta|$", "rad"), (r"$E_b = |b_e|$", "m"))):
            fig, ax = plt.subplots(figsize=(8, 3.6))
            for n in names:
                er = M.error_norms(runs[n].signal("ctrl.e"))[k]
                ax.plot(runs[n].time, er, color=M_COLORS[n], lw=1.2, label=f"{LABEL[n]}: {status(runs[n])}")
            ax.set_xlim(0, 4)
            ax.set_ylabel(f"{lab} [{unit}]")
            ax.set_xlabel("time [s]")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7)
            what = "attitude" if k == 0 else "position"
            ax.set_title(f"Fig {fig_no + k}: {what} error function, Case 3 ({tag})", fontsize=9)
            kind = "methods" if fig_no == 17 else "bounds"
            paths.append(save(fig, out / f"fig{fig_no + k:02d}_{what}_error_{kind}.png"))
    return paths


def _figs_failed_methods(plt, runs, out: Path) -> list[Path]:
    """Figs 21-24: position errors and thrust of the comparison methods under tightened bounds,
    up to their failure."""
    paths = []
    for fig_no, n in ((21, "case3_method1_b77"), (23, "case3_method2_b78")):
        r = runs[n]
        tmax = max(1.0, float(r.time[-1]) + 0.2)
        paths.append(_errors_figure(plt, runs, (n,), (3, 4, 5), POS,
                                    f"Fig {fig_no}: position errors, {LABEL[n]}: {status(r).split(' (')[0]}",
                                    out / f"fig{fig_no}_{n.split('_', 1)[1]}_position.png", [LABEL[n]], tmax=tmax))
        paths.append(_wrench_figure(plt, runs, (n,), (3, 4, 5), THRUST, 600.0,
                                    f"Fig {fig_no + 1}: thrust, {LABEL[n]} (saturated up to the failure)",
                                    out / f"fig{fig_no + 1}_{n.split('_', 1)[1]}_thrust.png", [LABEL[n]], tmax=tmax))
    return paths


# --------------------------------------------------------------------------------------------
# performance
# --------------------------------------------------------------------------------------------
def performance(repeat: int = 3) -> dict:
    """Case 1 IC1 (30 s, 0.01 s, seven blocks): RTF through the FMUs and without, and the per-block
    cost per step of a profiled run of each (for ``make bench`` and ``perf.csv``)."""
    from orchestration.reports.timing import median_runs

    path = SCEN / "case1_ic1.toml"
    m = median_runs(path, max(1, repeat))     # alternating FMU / no-FMI runs, medians
    row = {"case": "auv: Case 1 IC1, 30 s at 0.01 s, 7 blocks",
           **{k: m[k] for k in ("rtf_fmu", "rtf_nofmi", "fmu_over_nofmi", "fmu_over_nofmi_fastest",
                                  "fmu_over_nofmi_pair_median")}}
    for mode, nf in (("fmu", False), ("nofmi", True)):
        prof = run_scenario(path, no_fmi=nf, profile=True).profile or {}
        for comp, d in prof.items():
            row[f"{mode}_{comp}_us_per_step"] = 1e6 * sum(d.values())
    return row


@report_command
def main(argv: list[str] | None = None) -> int:
    args = report_parser("auv", __doc__).parse_args(argv)
    out: Path = out_folder(args.out)
    no_fmi = args.no_fmi

    runs = {}
    for n in CASE1 + CASE2 + CASE3 + CASE3_TIGHT:
        runs[n] = run_scenario(SCEN / f"{n}.toml", no_fmi=no_fmi, out_dir=out / n)
    runs[NOISE_OFF] = run_scenario(SCEN / "case1_ic1.toml", no_fmi=no_fmi, out_dir=out / NOISE_OFF,
                                   overrides={"dist.noise_std": [0.0] * 6})
    rrows = [[n, f"{r.time[-1]:.2f}", status(r)] for n, r in runs.items()]
    write_csv(out / "runs.csv", ["run", "last sample [s]", "status"], rrows)
    print_table("Runs (" + ("no-FMI" if no_fmi else "FMUs") + ")", ["run", "last sample [s]", "status"], rrows)

    header = ["method", "RMSE E_R [rad]", "RMSE E_b [m]", "TECI torque [N2.m2]", "TECI thrust [N2]", "status"]
    trows = []
    for n in CASE3 + CASE3_TIGHT:
        r = runs[n]
        (rr, rb), (tt, tf) = M.rmse(r.signal("ctrl.e")), M.teci(r.signal("sat.y"))
        trows.append([LABEL[n], f"{rr:.5f}", f"{rb:.5f}", f"{tt:.3f}", f"{tf:.1f}",
                      status(r).split(" (")[0] + (" (up to the failure)" if not r.ok else "")])
    write_csv(out / "table5.csv", header, trows)
    print_table("Table 5: RMSE and TECI (mean over the samples, docs/seeds/auv.md §7), Case 3, IC1", header, trows)

    arows = acceptance(runs)
    aheader = ["item", "check", "measured", "threshold", "verdict"]
    write_csv(out / "acceptance.csv", aheader, arows)
    print_table("docs/seeds/auv.md §8 acceptance checks", aheader, arows)

    figs = figures(runs, out)

    try:
        perf = performance(repeat=1)
    except Exception as exc:  # noqa: BLE001 - e.g. stale FMUs: report it, keep the rest of the report
        perf = {"case": "auv: Case 1 IC1", "error": f"{type(exc).__name__}: {exc}"}
    prow = [[k, f"{v:.4g}" if isinstance(v, float) else v] for k, v in perf.items()]
    write_csv(out / "perf.csv", ["quantity", "value"], prow)
    print_table("Performance (Case 1 IC1, one core, noisy shared machine)", ["quantity", "value"], prow)
    print(f"\nresults in {out}:")
    for p in [out / "runs.csv", out / "table5.csv", out / "acceptance.csv", out / "perf.csv", *figs]:
        print(f"  {p}")
    return 0


if __name__ == "__main__":
    from orchestration.master.execution import exit_main
    raise SystemExit(exit_main(main()))
