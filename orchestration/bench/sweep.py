"""Sweep benchmarks for ``make bench`` (registered in ``orchestration.bench.CASES``).

* ``sweep``: a sweep of the demo loop (48 FMU runs of 5 s) serially (``--workers 1``, no Dask)
  and on a LocalCluster with one process per core, alternating, medians; its speed-up beside the
  speed-up of a pure CPU-bound control task (an RK4 closed loop in plain floats, as many tasks as
  runs, each sized like one run) in as many plain processes. The ratio of the two speed-ups
  (median of the per-repeat ratios) says how much of the machine's parallelism the sweep
  machinery (Dask, runner processes, FMU loading, result transfer and writing) keeps (target
  >= 0.9). The cluster's start-up (with its workers importing the project) is reported apart: on
  an existing cluster it is paid once, not per sweep.
* ``sweep_leak``: PythonFMU's leak per instantiation (docs/fmi-notes.md, defect C), measured in a fresh
  process over many short runs: resident memory and ``sys.path`` growth, and the time per run
  at the start and at the end (does it slow down?). It sets the default ``runs_per_process``.
"""
from __future__ import annotations

import importlib
import json
import math
import multiprocessing
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from orchestration.paths import PROJECT

#: 48 runs of the demo loop, about 15 s of serial work: each runner's start and first FMU load
#: (about 0.4 s, paid once serially and once per worker in parallel) then costs a few per cent.
#: Measured here: 24 runs gave ratios of 0.79-0.87, 48 runs 0.93.
N_RUNS = 48
SWEEP = """
[sweep]
scenario = "{scenario}"
runs_per_process = 1000
[parameters]
ctrl.k = {{ linspace = [0.5, 8.0, {n}] }}
[metrics]
e_rms = {{ fn = "rms", signal = "plant.y", reference = "ref.y" }}
"""


def control_task(n_steps: int = 150_000) -> float:
    """A CPU-bound control computation: PD control of a pendulum, RK4, plain floats [returns the
    final angle]. Stands for the work of one run without any FMI, Dask or file machinery."""
    h, kp, kd, g_l = 1e-3, 40.0, 8.0, 9.81
    th, om = 1.0, 0.0

    def f(th, om):
        u = -kp * th - kd * om
        return om, -g_l * math.sin(th) + u

    for _ in range(n_steps):
        k1 = f(th, om)
        k2 = f(th + 0.5 * h * k1[0], om + 0.5 * h * k1[1])
        k3 = f(th + 0.5 * h * k2[0], om + 0.5 * h * k2[1])
        k4 = f(th + h * k3[0], om + h * k3[1])
        th += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        om += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return th


def case_sweep(repeat: int) -> dict:
    from dask.distributed import Client

    from orchestration.sweep import local_cluster, run_sweep

    cores = os.cpu_count() or 1
    tmp = Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    path = tmp / "sweep.toml"
    path.write_text(SWEEP.format(scenario=PROJECT / "scenarios/demo/lag_loop.toml", n=N_RUNS), encoding="utf-8")
    t0 = time.perf_counter()
    cluster = local_cluster(cores)          # the cluster `sweep` itself would start
    client = Client(cluster)
    client.run(importlib.import_module, "orchestration.sweep")   # part of the start: workers import the project
    start_s = time.perf_counter() - t0
    ser, par, cpu_ser, cpu_par, ratios = [], [], [], [], []
    steps = 150_000

    def sweep(distributed: bool, i: int) -> float:
        r = run_sweep(path, scheduler=cluster.scheduler_address if distributed else None,
                      workers=None if distributed else 1, out_dir=tmp / f"{'p' if distributed else 's'}{i}",
                      progress=False, plots=False)
        if not (r.ok and len(r.executed) == N_RUNS):
            raise RuntimeError("benchmark sweep failed: " + "; ".join(str(x["error"]) for x in r.records if x["error"]))
        return r.wall_s

    def cpu(distributed: bool) -> float:
        t = time.perf_counter()
        if distributed:
            pool.map(control_task, [steps] * N_RUNS, chunksize=1)
        else:
            for _ in range(N_RUNS):
                control_task(steps)
        return time.perf_counter() - t

    # The baseline runs in plain processes, not in Dask workers: Dask's sampling profiler thread
    # slows pure-Python tasks (measured 5-15 % here), and the sweep's runs execute in runner
    # processes that do not carry it. The bound is what the cores give a CPU-bound task.
    pool = multiprocessing.get_context("spawn").Pool(cores)
    try:
        pool.map(control_task, [1000] * cores)   # the processes start and import the task
        for i in range(repeat):
            # Each mode's sweep and control task run back to back, so that the two are compared under
            # the same load of the (shared) machine: the ratio is (sweep/task serially) over
            # (sweep/task distributed). The modes alternate in order between repeats.
            walls, cpus = {}, {}
            for d in ((False, True) if i % 2 == 0 else (True, False)):
                if i % 2 == 0:
                    walls[d] = sweep(d, i)
                    if i == 0 and not d:
                        # Size the control task like one run of the sweep: same task count and length.
                        t = time.perf_counter()
                        control_task(50_000)
                        steps = max(10_000, int(50_000 * (walls[False] / N_RUNS) / (time.perf_counter() - t)))
                    cpus[d] = cpu(d)
                else:
                    cpus[d] = cpu(d)
                    walls[d] = sweep(d, i)
            ser.append(walls[False])
            par.append(walls[True])
            cpu_ser.append(cpus[False])
            cpu_par.append(cpus[True])
            # The machine is shared: a ratio from one repeat compares measurements taken seconds apart.
            ratios.append((ser[-1] / par[-1]) / (cpu_ser[-1] / cpu_par[-1]))
    finally:
        pool.close()
        client.close()
        cluster.close()
    s, p, cs, cp = (statistics.median(x) for x in (ser, par, cpu_ser, cpu_par))
    return {"case": f"sweep: {N_RUNS} FMU runs of the demo loop (5 s), serial vs {cores} local processes",
            "cores": cores, "runs": N_RUNS, "serial_s": s, "distributed_s": p, "sweep_speedup": s / p,
            "cpu_task_serial_s": cs, "cpu_task_distributed_s": cp, "cpu_task_speedup": cs / cp,
            "speedup_ratio": statistics.median(ratios), "cluster_start_s": start_s,
            "serial_s_per_run": s / N_RUNS, "cpu_task_steps": steps}


LEAK_PROBE = r"""
import json, statistics, sys, time
from orchestration.master.api import run_scenario
def rss_mb():
    for line in open("/proc/self/status"):
        if line.startswith("VmRSS"):
            return int(line.split()[1]) / 1024
scen = sys.argv[1]; n = int(sys.argv[2])
for _ in range(5):                      # warm-up: imports, FMU extraction, first loads
    run_scenario(scen, stop=0.01)
r0, p0, ts = rss_mb(), len(sys.path), []
for _ in range(n):
    t = time.perf_counter()
    res = run_scenario(scen, stop=0.01)
    ts.append(time.perf_counter() - t)
    assert res.ok, res.error
print(json.dumps({"rss_mb": rss_mb() - r0, "sys_path": len(sys.path) - p0,
                  "first_ms": 1e3 * statistics.median(ts[:20]), "last_ms": 1e3 * statistics.median(ts[-20:])}))
"""


def case_leak(repeat: int, n: int = 400) -> dict:
    scen = PROJECT / "scenarios/demo/lag_loop.toml"
    n_fmus = 5
    out = subprocess.run([sys.executable, "-c", LEAK_PROBE, str(scen), str(n)], cwd=PROJECT, capture_output=True,
                         text=True, check=True)
    r = json.loads(out.stdout.strip().splitlines()[-1])
    inst = n * n_fmus
    return {"case": f"sweep_leak: {n} runs of the demo loop ({inst} PythonFMU instantiations) in one process",
            "instantiations": inst, "rss_growth_mb": r["rss_mb"], "mb_per_100_instantiations": 100 * r["rss_mb"] / inst,
            "sys_path_entries_added": r["sys_path"], "ms_per_run_first_20": r["first_ms"],
            "ms_per_run_last_20": r["last_ms"]}


CASES = {"sweep": case_sweep, "sweep_leak": case_leak}


if __name__ == "__main__":
    from orchestration.bench.runner import main
    from orchestration.master.execution import exit_main
    raise SystemExit(exit_main(main(["--only", *CASES, *sys.argv[1:]])))
