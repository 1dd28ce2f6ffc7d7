"""Report of seed 002 (Budiyono 2011, constrained MPC of the AUV Squid pitch loop): ``make mpc``.

Runs ``scenarios/mpc/case_a.toml`` and ``case_b.toml`` through :func:`orchestration.run_scenario`,
plus the disturbance-size and estimator sweeps of docs/seeds/mpc.md §5-6 (as parameter overrides), and writes
into ``results/mpc/`` (or ``--out``):

* ``case_a/``, ``case_b/``: the recorded runs (CSV streamed by the master);
* ``metrics.csv``: t_sp, t_du, t_dy and max|dT1| beside the paper's values (20/25 s, 50/70 s)
  and the spec's reference reconstruction;
* ``constraints.csv``: the constraint audit (hard MV bound, soft theta / surge bounds, slack);
* ``sweep.csv``: t_du over d_u in {0.25, 0.5, 1.0} N, t_dy over d_y in {0.02, 0.05, 0.1} rad,
  t_du of Case B over the estimator gain scale s in {0.02, 0.04, 1};
* ``bench.csv``: median and 99th-percentile time of one controller step (QP included) over Case A;
* ``theta_dT1.png`` (theta, theta_ref, dT1 and its bounds, both cases on shared axes) and
  ``case_a_states.png`` / ``case_b_states.png`` (theta & r, dT1, u, w, q; the seed's Figs. 2-5).

QP solver choice (docs/dependencies.md): the MPC solves its QP with DAQP, a dual active-set solver
written for MPC (Arnstrom, Bemporad, Axehill, IEEE TAC 2022) and maintained on PyPI. An active-set
method is what MATLAB's MPC Toolbox uses by default (KWIK), it returns the exact optimum of this
small dense problem (5 variables, 44 rows) with the active constraints met to machine precision,
so the hard +-2 N thrust bound holds exactly and a run is reproducible bit for bit; it needs no
tuning and is fast (tens of microseconds per step here). OSQP (ADMM) is kept as the independent
second back-end: the tests require the two to give the same moves to 1e-6 N over a whole run,
with the MV bound inactive and active; its iterative solution (eps 1e-10) is slower and only
approximately on the constraints, which is why it is not the default.

Usage: ``python -m orchestration.reports.mpc [--out DIR] [--no-fmi]``
"""
from __future__ import annotations

import math
from pathlib import Path


from components.mpc.bench import time_controller_steps
from components.mpc.metrics import constraint_audit, timing_metrics
from orchestration.paths import PROJECT
from orchestration.reports.common import out_folder, pyplot, report_command, report_parser, save
from orchestration.reports.tables import print_table, write_csv
from orchestration import SimulationError, run_scenario

SCEN = PROJECT / "scenarios" / "mpc"
CASES = {"A": SCEN / "case_a.toml", "B": SCEN / "case_b.toml"}
#: paper values [s] (seed, Results) and the spec's reference reconstruction (§6 table)
PAPER = {"A": {"t_sp": 20.0, "t_du": 25.0, "t_dy": None, "max_abs_dT1": 2.0},
         "B": {"t_sp": 50.0, "t_du": 70.0, "t_dy": None, "max_abs_dT1": 2.0}}
RECON = {"A": {"t_sp": 19.0, "t_du": 23.0, "t_dy": 9.0, "max_abs_dT1": 1.635},
         "B": {"t_sp": 50.0, "t_du": 76.0, "t_dy": 1.0, "max_abs_dT1": 1.631}}
SWEEP_DU = (0.25, 0.5, 1.0)      # N
SWEEP_DY = (0.02, 0.05, 0.1)     # rad
SWEEP_S = (0.02, 0.04, 1.0)      # Case B estimator gain scale
RECON_SWEEP = {("A", "d_u", 0.25): 23.0, ("A", "d_u", 0.5): 31.0, ("A", "d_u", 1.0): 44.0,
               ("B", "s", 0.02): 76.0, ("B", "s", 0.04): 52.0, ("B", "s", 1.0): 26.0}


def run_case(path, no_fmi, out_dir=None, **overrides):
    res = run_scenario(path, no_fmi=no_fmi, out_dir=out_dir, overrides=overrides or None)
    if not res.ok:
        err = res.error    # the case's failure, named with the case and the overrides of the sweep point
        raise SimulationError(err.component, err.time, f"{Path(path).name}{f' {overrides}' if overrides else ''}: {err.message}", err.variable)
    return res


def _metrics(res):
    m = timing_metrics(res.time, res.signal("plant.theta"), res.signal("ref.y"))
    x = res.signal("plant.x")
    m.update(constraint_audit(res.signal("mpc.u"), x[:, 3], x[:, 0], res.signal("mpc.epsilon")))
    return m


def _fmt(v, nd=3):
    if v is None:
        return "-"
    if isinstance(v, float) and math.isnan(v):
        return "not settled"
    return f"{v:.{nd}g}" if isinstance(v, float) else str(v)


def _figures(runs, out: Path):
    plt = pyplot()
    colors = {"A": "tab:blue", "B": "tab:red"}
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    ra = runs["A"]
    ax1.plot(ra.time, ra.signal("ref.y"), "k--", lw=1.0, label=r"$\theta_{ref}$")
    for c, res in runs.items():
        ax1.plot(res.time, res.signal("plant.theta"), color=colors[c], lw=1.2, label=rf"$\theta$ Case {c}")
        ax2.step(res.time, res.signal("mpc.u"), where="post", color=colors[c], lw=1.2, label=f"dT1 Case {c}")
    for b in (-2.0, 2.0):
        ax2.axhline(b, color="k", ls=":", lw=1.0)
    ax2.text(ra.time[0] + 2.0, 2.0, "+2 N bound (hard)", va="bottom", ha="left", fontsize=8)
    ax2.text(ra.time[0] + 2.0, -2.0, "-2 N bound (hard)", va="top", ha="left", fontsize=8)
    for ax, t, lab in ((ax1, 150.0, "input disturbance"), (ax1, 250.0, "output pulse")):
        ax.axvline(t, color="0.6", lw=0.8)
        ax.text(t + 2, ax.get_ylim()[1] * 0.9 if ax.get_ylim()[1] > 0 else 0.1, lab, fontsize=8, color="0.4")
    ax1.set_ylabel(r"pitch angle $\theta$ [rad]")
    ax2.set_ylabel("dT1 [N]")
    ax2.set_xlabel("time [s]")
    ax2.set_ylim(-2.4, 2.4)
    for ax, loc in ((ax1, "upper right"), (ax2, "center right")):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc=loc)
    fig.suptitle("AUV Squid pitch MPC (Budiyono 2011): Case A (w_du = 0.3) vs Case B (w_du = 0.75, slow estimator)",
                 fontsize=9)
    paths = [save(fig, out / "theta_dT1.png", dpi=120)]
    for c, res in runs.items():
        x = res.signal("plant.x")
        fig, axes = plt.subplots(5, 1, figsize=(8, 9), sharex=True)
        axes[0].plot(res.time, res.signal("ref.y"), "k--", lw=1.0, label=r"$\theta_{ref}$")
        axes[0].plot(res.time, res.signal("plant.theta"), color=colors[c], label=r"$\theta$ measured")
        axes[0].legend(fontsize=8)
        axes[1].step(res.time, res.signal("mpc.u"), where="post", color=colors[c])
        for b in (-2.0, 2.0):
            axes[1].axhline(b, color="k", ls=":", lw=1.0)
        for ax, i, lab in ((axes[2], 0, "u [m/s]"), (axes[3], 2, "w [m/s]"), (axes[4], 1, "q [rad/s]")):
            ax.plot(res.time, x[:, i], color=colors[c])
            ax.set_ylabel(lab)
        axes[0].set_ylabel(r"$\theta$ [rad]")
        axes[1].set_ylabel("dT1 [N]")
        axes[-1].set_xlabel("time [s]")
        for ax in axes:
            ax.grid(True, alpha=0.3)
        fig.suptitle(f"Case {c}: pitch, thrust and the other states (cf. seed Figs. 2-5)", fontsize=9)
        paths.append(save(fig, out / f"case_{c.lower()}_states.png"))
    return paths


@report_command
def main(argv: list[str] | None = None) -> int:
    args = report_parser("mpc", __doc__).parse_args(argv)
    out: Path = out_folder(args.out)
    no_fmi = args.no_fmi

    runs = {c: run_case(p, no_fmi, out_dir=out / f"case_{c.lower()}") for c, p in CASES.items()}
    met = {c: _metrics(r) for c, r in runs.items()}

    header = ["metric", "paper A", "spec recon. A", "measured A", "paper B", "spec recon. B", "measured B"]
    rows = []
    for k, unit in (("t_sp", "s"), ("t_du", "s"), ("t_dy", "s"), ("max_abs_dT1", "N")):
        rows.append([f"{k} [{unit}]", _fmt(PAPER["A"][k]), _fmt(RECON["A"][k], 4), _fmt(met["A"][k], 4),
                     _fmt(PAPER["B"][k]), _fmt(RECON["B"][k], 4), _fmt(met["B"][k], 4)])
    write_csv(out / "metrics.csv", header, rows)
    print_table("Timing metrics (band 0.005 rad; d_u = 0.25 N, d_y = 0.05 rad)", header, rows)

    cheader = ["case", "max|dT1| [N]", "dT1 bound margin [N]", "max|theta| [rad]", "theta margin [rad]",
               "max|u| [m/s]", "u margin [m/s]", "max eps"]
    crows = [[c, _fmt(m["max_abs_dT1"], 6), _fmt(-m["dT1_violation"], 6), _fmt(m["max_abs_theta"], 4),
              _fmt(-m["theta_violation"], 4), _fmt(m["max_abs_u"], 3), _fmt(-m["u_violation"], 4),
              _fmt(m["max_epsilon"])] for c, m in met.items()]
    write_csv(out / "constraints.csv", cheader, crows)
    print_table("Constraint audit (hard |dT1| <= 2 N; soft |theta| <= 0.2 rad, |u| <= 5 m/s)", cheader, crows)

    srows = []
    for c in ("A", "B"):
        for du in SWEEP_DU:
            m = _metrics(run_case(CASES[c], no_fmi, **{"dist_u.y1": du}))
            srows.append([c, "d_u [N]", du, "t_du", _fmt(m["t_du"]), _fmt(RECON_SWEEP.get((c, "d_u", du))),
                          _fmt(m["max_abs_dT1"], 4)])
        for dy in SWEEP_DY:
            m = _metrics(run_case(CASES[c], no_fmi, **{"dist_y.amplitude": dy}))
            srows.append([c, "d_y [rad]", dy, "t_dy", _fmt(m["t_dy"]), "-", _fmt(m["max_abs_dT1"], 4)])
    for s in SWEEP_S:
        m = _metrics(run_case(CASES["B"], no_fmi, **{"est.gain_scale": s}))
        srows.append(["B", "gain_scale s", s, "t_du", _fmt(m["t_du"]), _fmt(RECON_SWEEP.get(("B", "s", s))),
                      _fmt(m["max_abs_dT1"], 4)])
    sheader = ["case", "swept", "value", "metric", "measured [s]", "spec recon. [s]", "max|dT1| [N]"]
    write_csv(out / "sweep.csv", sheader, srows)
    print_table("Sweeps (one parameter changed from the case file)", sheader, srows)

    ra = runs["A"]
    b_daqp = time_controller_steps(ra.signal("est.x_hat"), ra.signal("ref.y"), repeats=5)
    b_osqp = time_controller_steps(ra.signal("est.x_hat"), ra.signal("ref.y"), repeats=5, solver=1)
    bheader = ["solver", "steps timed", "median [ms]", "p99 [ms]", "target median [ms]"]
    brows = [[name, b["n"], f"{1e3 * b['median']:.4f}", f"{1e3 * b['p99']:.4f}", "1.0"]
             for name, b in (("daqp (default)", b_daqp), ("osqp", b_osqp))]
    write_csv(out / "bench.csv", bheader, brows)
    print_table("One controller step (QP included), Case A replayed", bheader, brows)

    figs = _figures(runs, out)
    print(f"\nresults in {out}:")
    for p in [out / "metrics.csv", out / "constraints.csv", out / "sweep.csv", out / "bench.csv", *figs,
              *(r.csv_path for r in runs.values() if r.csv_path)]:
        print(f"  {p}")
    return 0


if __name__ == "__main__":
    from orchestration.master.execution import exit_main
    raise SystemExit(exit_main(main()))
