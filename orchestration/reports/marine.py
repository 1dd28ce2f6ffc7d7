"""Report of the marine scenarios (issue #26): ``make marine``.

Runs every case of ``CASES`` (``scenarios/marine/*.toml``) through :func:`orchestration.run_scenario`
and writes into ``results/marine/`` (or ``--out``):

* ``<case>/``: the recorded run (CSV, NPZ, run.json);
* ``acceptance.csv``: each case's acceptance checks with measured value, threshold and verdict.
  For the two PythonVehicleSimulator cases (supply vessel DP, its case 7; Otter heading autopilot,
  its case 3): every recorded state (eta, nu, shaft speeds) within 1 % of its range of the
  simulator's trajectory (tests/marine/data, commit c717e073) at every second, and eta, nu at
  200 s within 1e-3, plus what the case is for (the DP set-point reached, the heading reached);
  for ``heading_autopilot`` (Nomoto, PID, rate-limited rudder, waves) the settling bands, overshoot,
  rudder rate and angle limits and rudder activity; for ``dp_sea_state`` (supply vessel, observer,
  QP allocation, thrusters, wind, waves, current) the position footprint, thrust limits, observer;
* ``reproduction.csv``: per signal, the largest error against the reference, the tolerance and
  the final error; also for the same case with the vessel's default RK4 (``integrator = "rk4"``),
  which shows what the simulator's forward-Euler step changes;
* ``<case>.png``: track in the horizontal plane, the controlled states against their set-points,
  the shaft speeds, ours over the reference.

Exit code 1 when a check fails (0 otherwise), 2 for bad input.

Usage: ``python -m orchestration.reports.marine [--out DIR] [--no-fmi]``
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from components.vessels.metrics import FINAL_TOL, RANGE_FRACTION, agreement, read_reference
from orchestration import SimulationError, run_scenario
from orchestration.errors import EXIT_FAIL
from orchestration.paths import PROJECT
from orchestration.reports.common import out_folder, pyplot, report_command, report_parser, save
from orchestration.reports.tables import print_table, write_csv

SCEN = PROJECT / "scenarios" / "marine"
REF = PROJECT / "tests" / "marine" / "data"


@dataclass(frozen=True)
class Case:
    """One marine scenario of the report: its file, its reference (if any), its own checks."""

    scenario: Path
    title: str
    reference: Path | None = None
    n_prop: int = 0
    checks: Callable | None = None     # (res) -> [(check, measured, threshold, ok)]
    figure: Callable | None = None     # (res, ref, out) -> Path


def _dp_checks(res):
    """The vessel is brought from the origin to the set-point (4 m, 4 m, 50 deg) against the current:
    at 200 s within 10 % of the initial distance 5.66 m, heading within 1 deg."""
    eta = res.signal("vessel.eta")
    d0 = math.hypot(4.0, 4.0)
    dist = float(math.hypot(eta[-1, 0] - 4.0, eta[-1, 1] - 4.0))
    dpsi = float(abs(math.degrees(eta[-1, 5]) - 50.0))
    return [("distance to (4 m, 4 m) at 200 s [m]", f"{dist:.3f}", f"<= {0.1 * d0:.3f} (10 % of the start)", dist <= 0.1 * d0),
            ("heading error to 50 deg at 200 s [deg]", f"{dpsi:.3f}", "<= 1", dpsi <= 1.0)]


def _otter_checks(res):
    psi = np.degrees(res.signal("vessel.eta")[:, 5])
    k = int(np.argmin(np.abs(res.time - 100.0)))
    err = float(np.max(np.abs(psi[k:] - 100.0)))
    over = float(np.max(psi) - 100.0)
    return [("heading error to 100 deg over 100-200 s [deg]", f"{err:.3f}", "<= 1", err <= 1.0),
            ("heading overshoot [deg]", f"{over:.3f}", "<= 2", over <= 2.0)]


# heading_autopilot.toml: a 30 deg course change of a Nomoto ship, rudder 2.3 deg/s and 35 deg, waves
HA_SET, HA_RATE, HA_LIMIT = 30.0, 2.3, 35.0    # deg, deg/s, deg (as the scenario)
HA_BANDS = ((300.0, 2.0), (400.0, 1.0))        # (from t [s], band [deg]): measured 1.50 and 0.77 deg
HA_OVERSHOOT = 4.0                             # deg (measured 3.06)
HA_RMS_RATE = 0.1                              # deg/s, rudder activity in waves after 300 s (measured 0.022)


def heading_autopilot_checks(res):
    """Heading settled in its bands, overshoot, rudder rate and angle within the steering machine's
    limits at every step, and a quiet rudder in waves (the wave filter in the loop)."""
    t, psi = res.time, np.degrees(res.signal("ship.psi"))
    delta = np.degrees(res.signal("rudder.y"))
    rate = np.abs(np.diff(delta)) / np.diff(t)
    rows = []
    for t0, band in HA_BANDS:
        err = float(np.max(np.abs(psi[t >= t0] - HA_SET)))
        rows.append((f"heading error to {HA_SET:g} deg from {t0:g} s [deg]", f"{err:.3f}", f"<= {band:g}", err <= band))
    over = float(np.max(psi) - HA_SET)
    rmax, dmax = float(np.max(rate)), float(np.max(np.abs(delta)))
    rms = float(np.sqrt(np.mean(rate[t[1:] > HA_BANDS[0][0]] ** 2)))
    return rows + [("heading overshoot [deg]", f"{over:.3f}", f"<= {HA_OVERSHOOT:g}", over <= HA_OVERSHOOT),
                   ("largest rudder rate [deg/s]", f"{rmax:.6f}", f"<= {HA_RATE:g}", rmax <= HA_RATE * (1 + 1e-9)),
                   ("largest rudder angle [deg]", f"{dmax:.3f}", f"<= {HA_LIMIT:g}", dmax <= HA_LIMIT * (1 + 1e-9)),
                   (f"RMS rudder rate after {HA_BANDS[0][0]:g} s [deg/s]", f"{rms:.4f}", f"<= {HA_RMS_RATE:g}", rms <= HA_RMS_RATE)]


def _heading_figure(res, ref, out):
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    axes[0].plot(res.time, np.degrees(res.signal("ship.psi")), lw=1.4, label="heading psi")
    axes[0].plot(res.time, np.degrees(res.signal("compass.y")), lw=0.6, alpha=0.6, label="compass (with wave yaw)")
    axes[0].axhline(HA_SET, color="0.5", ls=":", lw=1.0, label="set-point")
    axes[0].set_ylabel("heading [deg]")
    axes[1].plot(res.time, np.degrees(res.signal("pid.u")), lw=0.8, label="PID command")
    axes[1].plot(res.time, np.degrees(res.signal("rudder.y")), lw=1.4, label="rudder (2.3 deg/s)")
    axes[1].set_ylabel("rudder [deg]")
    axes[1].set_xlabel("time [s]")
    for a in axes:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle(CASES["heading_autopilot"].title, fontsize=9)
    return save(fig, out / f"{Path(res.csv_path).stem}.png")


# dp_sea_state.toml: the supply vessel held at (5 m, 5 m, 20 deg) in H_s 2.5 m, wind 10 m/s, current 0.5 m/s
DP_SET = (5.0, 5.0, 20.0)                      # m, m, deg (as the scenario)
DP_SETTLED = 400.0                             # s: the footprint and the observer from here on
DP_MAX_R, DP_RMS_R = 1.0, 0.3                  # m, radial deviation (measured 0.531 and 0.177 m)
DP_PSI = 0.5                                   # deg (measured 0.073)
DP_OBS_POS, DP_OBS_PSI = 0.3, 0.2              # m, deg: |eta_hat - eta| (measured 0.185 m, 0.044 deg)
DP_F_MAX = (2.0e5,) * 4 + (798720.0,) * 2      # N, 3.2 N/rpm^2 x 250 rpm^2 and 31.2 x 160 rpm^2


def dp_footprint(res):
    """Max and RMS radial deviation from the set-point [m] and max heading error [deg] after DP_SETTLED."""
    k = res.time >= DP_SETTLED
    eta = res.signal("vessel.eta")[k]
    r = np.hypot(eta[:, 0] - DP_SET[0], eta[:, 1] - DP_SET[1])
    return float(r.max()), float(np.sqrt(np.mean(r ** 2))), float(np.max(np.abs(np.degrees(eta[:, 2]) - DP_SET[2])))


def dp_sea_state_checks(res):
    """The position footprint, the thrust within each thruster's limit at every second, the QP
    always feasible, and the observer's low-frequency estimate on the true position."""
    r_max, r_rms, dpsi = dp_footprint(res)
    thrust = np.abs(res.signal("thrusters.thrust")) / np.array(DP_F_MAX)
    k = res.time >= DP_SETTLED
    err = np.abs(res.signal("obs.eta_hat")[k] - res.signal("vessel.eta")[k])
    e_pos, e_psi = float(err[:, :2].max()), float(np.degrees(err[:, 2].max()))
    feas = float(np.min(res.signal("alloc.feasible")))
    return [(f"footprint after {DP_SETTLED:g} s: max radial deviation [m]", f"{r_max:.3f}", f"<= {DP_MAX_R:g}", r_max <= DP_MAX_R),
            (f"footprint after {DP_SETTLED:g} s: RMS radial deviation [m]", f"{r_rms:.3f}", f"<= {DP_RMS_R:g}", r_rms <= DP_RMS_R),
            (f"heading error to {DP_SET[2]:g} deg after {DP_SETTLED:g} s [deg]", f"{dpsi:.3f}", f"<= {DP_PSI:g}", dpsi <= DP_PSI),
            ("largest thrust / its limit (any thruster)", f"{thrust.max():.3f}", "<= 1", thrust.max() <= 1.0),
            ("allocation QP feasible (smallest flag)", f"{feas:g}", "= 1", feas == 1.0),
            ("observer position error after settling [m]", f"{e_pos:.3f}", f"<= {DP_OBS_POS:g}", e_pos <= DP_OBS_POS),
            ("observer heading error after settling [deg]", f"{e_psi:.3f}", f"<= {DP_OBS_PSI:g}", e_psi <= DP_OBS_PSI)]


def _dp_sea_figure(res, ref, out):
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8))
    eta, est = res.signal("vessel.eta"), res.signal("obs.eta_hat")
    k = res.time >= DP_SETTLED
    ax = axes[0]
    ax.plot(eta[k, 1] - DP_SET[1], eta[k, 0] - DP_SET[0], lw=0.8, label=f"vessel after {DP_SETTLED:g} s")
    ax.plot(est[k, 1] - DP_SET[1], est[k, 0] - DP_SET[0], lw=0.6, alpha=0.7, label="observer estimate")
    ax.set_xlabel("east deviation [m]")
    ax.set_ylabel("north deviation [m]")
    ax.set_title("position footprint")
    ax.axis("equal")
    ax.legend(fontsize=8)
    ax = axes[1]
    th = res.signal("thrusters.thrust") / np.array(DP_F_MAX)
    for i in range(th.shape[1]):
        ax.plot(res.time, th[:, i], lw=0.8, label=f"thruster {i + 1}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("thrust / limit")
    ax.legend(fontsize=7, ncol=2)
    for a in axes:
        a.grid(True, alpha=0.3)
    fig.suptitle(CASES["dp_sea_state"].title, fontsize=9)
    return save(fig, out / f"{Path(res.csv_path).stem}.png")


def _states(res, n_prop):
    return np.hstack([res.signal("vessel.eta"), res.signal("vessel.nu"), res.signal("vessel.n")])


def _reference(case):
    names, rows = read_reference(case.reference)
    want = [f"eta{i}" for i in range(1, 7)] + [f"nu{i}" for i in range(1, 7)] + [f"n{i}" for i in range(1, case.n_prop + 1)]
    cols = [names.index(n) for n in want]
    return want, rows[:, 0], rows[:, cols]


def _figure(name, res, ref, out, controlled, n_unit):
    plt = pyplot()
    names, t_ref, r = ref
    eta, n = res.signal("vessel.eta"), res.signal("vessel.n")
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))
    ax = axes[0, 0]
    ax.plot(eta[:, 1], eta[:, 0], lw=1.4, label="marine-fmu")
    ax.plot(r[:, 1], r[:, 0], "k.", ms=3, label="PythonVehicleSimulator (1 s)")
    ax.set_xlabel("y (East) [m]")
    ax.set_ylabel("x (North) [m]")
    ax.set_title("track")
    ax.axis("equal")
    ax.legend(fontsize=8)
    for ax, (label, sig, col, conv, setpoint) in zip((axes[0, 1], axes[1, 0]), controlled):
        ax.plot(res.time, conv(res.signal(sig)[:, col]), lw=1.4, label="marine-fmu")
        j = names.index(f"eta{col + 1}")
        ax.plot(t_ref, conv(r[:, j]), "k.", ms=3, label="reference")
        if setpoint is not None:
            ax.axhline(setpoint, color="0.5", ls=":", lw=1.0, label="set-point")
        ax.set_ylabel(label)
        ax.set_xlabel("time [s]")
        ax.legend(fontsize=8)
    ax = axes[1, 1]
    for i in range(n.shape[1]):
        ax.plot(res.time, n[:, i], lw=1.0, label=f"n{i + 1}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"actual shaft speeds [{n_unit}]")
    ax.legend(fontsize=7, ncol=2)
    for a in axes.flat:
        a.grid(True, alpha=0.3)
    fig.suptitle(name, fontsize=9)
    return save(fig, out / f"{Path(res.csv_path).stem}.png")


def _supply_figure(res, ref, out):
    return _figure(CASES["supply_dp"].title, res, ref, out,
                   [("x [m]", "vessel.eta", 0, lambda v: v, 4.0), ("psi [deg]", "vessel.eta", 5, np.degrees, 50.0)], "rpm")


def _otter_figure(res, ref, out):
    return _figure(CASES["otter_heading"].title, res, ref, out,
                   [("psi [deg]", "vessel.eta", 5, np.degrees, 100.0), ("y [m]", "vessel.eta", 1, lambda v: v, None)], "rad/s")


CASES: dict[str, Case] = {
    "supply_dp": Case(SCEN / "supply_dp.toml", "Supply vessel DP (PythonVehicleSimulator case 7)",
                      REF / "pvs_supply_dp.csv", 6, _dp_checks, _supply_figure),
    "otter_heading": Case(SCEN / "otter_heading.toml", "Otter heading autopilot (PythonVehicleSimulator case 3)",
                          REF / "pvs_otter_heading.csv", 2, _otter_checks, _otter_figure),
    "heading_autopilot": Case(SCEN / "heading_autopilot.toml", "Nomoto ship heading autopilot: PID, rate-limited rudder, waves",
                              None, 0, heading_autopilot_checks, _heading_figure),
    "dp_sea_state": Case(SCEN / "dp_sea_state.toml", "Supply vessel DP in H_s 2.5 m, T_p 8 s, wind 10 m/s, current 0.5 m/s",
                         None, 0, dp_sea_state_checks, _dp_sea_figure),
}


def _run(case: Case, no_fmi: bool, out_dir=None, **overrides):
    res = run_scenario(case.scenario, no_fmi=no_fmi, out_dir=out_dir, overrides=overrides or None)
    if not res.ok:
        err = res.error
        raise SimulationError(err.component, err.time, f"{case.scenario.name}: {err.message}", err.variable)
    return res


def _reproduction(name, case, res, no_fmi):
    """Acceptance rows and per-signal rows of a case with a reference (Euler as the file says, then RK4)."""
    names, t_ref, ref = _reference(case)
    acc, rows = [], []
    for label, run in (("euler (as the scenario)", res), ("rk4 (the vessel's default)", _run(case, no_fmi, **{"vessel.integrator": "rk4"}))):
        ag = agreement(names, run.time, _states(run, case.n_prop), t_ref, ref)
        verdict = (("pass", "FAIL") if run is res else ("(info) within", "(info) outside"))
        rows += [[name, label, a.name, f"{a.max_error:.3g}", f"{a.tol:.3g}", f"{a.final_error:.3g}",
                  verdict[0] if a.ok else verdict[1]] for a in ag]
        if run is res:
            worst = max(ag, key=lambda a: a.max_error / a.tol)
            final = max(a.final_error for a in ag[:12])
            acc.append((f"every state within {RANGE_FRACTION:.0%} of its range of the reference (worst: {worst.name})",
                        f"{worst.max_error:.3g}", f"<= {worst.tol:.3g}", all(a.max_error <= a.tol for a in ag)))
            acc.append(("eta, nu at 200 s against the reference (max abs error)", f"{final:.3g}",
                        f"<= {FINAL_TOL:g}", final <= FINAL_TOL))
    return acc, rows, (names, t_ref, ref)


@report_command
def main(argv: list[str] | None = None) -> int:
    args = report_parser("marine", __doc__).parse_args(argv)
    out: Path = out_folder(args.out)
    arows, rrows, figs = [], [], []
    for name, case in CASES.items():
        res = _run(case, args.no_fmi, out_dir=out / name)
        checks, ref = [], None
        if case.reference is not None:
            acc, rows, ref = _reproduction(name, case, res, args.no_fmi)
            checks += acc
            rrows += rows
        if case.checks is not None:
            checks += case.checks(res)
        arows += [[name, what, measured, threshold, "pass" if ok else "FAIL"] for what, measured, threshold, ok in checks]
        if case.figure is not None:
            figs.append(case.figure(res, ref, out))
    aheader = ["case", "check", "measured", "threshold", "verdict"]
    write_csv(out / "acceptance.csv", aheader, arows)
    rheader = ["case", "vessel integrator", "signal", "max error", "tolerance", "error at 200 s", "verdict"]
    write_csv(out / "reproduction.csv", rheader, rrows)
    if rrows:
        print_table("Reproduction of PythonVehicleSimulator (every second over 200 s)", rheader, rrows)
    print_table("Acceptance checks", aheader, arows)
    print(f"\nresults in {out}:")
    for p in [out / "acceptance.csv", out / "reproduction.csv", *figs]:
        print(f"  {p}")
    failed = [r for r in arows if r[-1] != "pass"]
    return EXIT_FAIL if failed else 0


if __name__ == "__main__":
    from orchestration.master.execution import exit_main
    raise SystemExit(exit_main(main()))

