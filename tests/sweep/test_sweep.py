"""Sweeps: planning and validation (no runs), metrics against analytic values, and small sweeps of
a fault-injection loop through real FMUs, serially and on one shared Dask LocalCluster."""
from __future__ import annotations

import json
import math
import os
import re
import signal
from pathlib import Path

import numpy as np
import pytest

from orchestration import run_scenario
from orchestration.cli import main
from orchestration.sweep import (MetricSpec, RunnerDied, SweepError, compute_metrics, load_run_table, load_sweep,
                                 read_index, run_sweep)
from orchestration.sweep.runner import _Runner

from tests.core.helpers import scenario, toml_text

PROJECT = Path(__file__).resolve().parents[2]
#: The lag block is discretised exactly (zero-order hold); what is left is rounding over 300 steps.
LAG_EXACT = 1e-12

# step source -> fault (y = u until t_fail; mode 1 raises there) -> lag plant. Stop 1000 s so one
# test can make a run long enough to be killed by the sweep's timeout; the others stop at 0.3 s.
LOOP = toml_text(scenario(
    {"src": {"fmu": "step", "parameters": {"t_step": 0.1, "y0": 0.0, "y1": 1.0}},
     "fault": {"fmu": "fault", "parameters": {"t_fail": 100.0, "mode": 0}},
     "plant": {"fmu": "lag", "parameters": {"T": 0.5, "K": 1.0}}},
    [("src.y", "fault.u"), ("fault.y", "plant.u")], start=0.0, stop=1000.0, step=0.001,
    output={"variables": ["src.y", "plant.y"], "interval": 10}))

# 2 gains x 2 random draws of T: 4 runs, each ~300 steps.
SMALL = """
title = "test sweep"
[sweep]
scenario = "loop.toml"
stop = 0.3
samples = 2
seed = 7
[parameters]
plant.K = {{ values = [1.0, 2.0] }}
plant.T = {{ uniform = [0.2, 0.6] }}
{extra}
[metrics]
y_final = {{ fn = "final", signal = "plant.y" }}
e_rms = {{ fn = "rms", signal = "plant.y", reference = "src.y", window = [0.1, 0.3] }}
"""


def _write(tmp_path: Path, sweep: str, name: str = "sweep.toml") -> Path:
    (tmp_path / "loop.toml").write_text(LOOP, encoding="utf-8")
    p = tmp_path / name
    p.write_text(sweep, encoding="utf-8")
    return p


@pytest.fixture(scope="module")
def dask_scheduler():
    """One 2-process LocalCluster for the module (its start-up costs seconds); sweeps reach it by
    address, as they would an existing cluster (--scheduler)."""
    pytest.importorskip("dask.distributed")
    from orchestration.sweep import local_cluster

    cluster = local_cluster(2)
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()


# ----------------------------------------------------------------------------------------------
# planning and validation: nothing runs
# ----------------------------------------------------------------------------------------------
def test_plan_grid_zip_range_linspace_and_samples(tmp_path):
    sw = load_sweep(_write(tmp_path, SMALL.format(extra='src.y1 = { linspace = [1.0, 2.0, 3] }')))
    assert len(sw.runs) == 2 * 3 * 2
    assert [r.params["src.y1"] for r in sw.runs[:6]] == [1.0, 1.0, 1.5, 1.5, 2.0, 2.0]
    zipped = SMALL.replace("samples = 2", "samples = 1\ncombine = \"zip\"").format(
        extra='src.y1 = { values = [3.0, 4.0] }')
    sw = load_sweep(_write(tmp_path, zipped))
    assert [(r.params["plant.K"], r.params["src.y1"]) for r in sw.runs] == [(1.0, 3.0), (2.0, 4.0)]
    ranged = SMALL.replace("plant.K = {{ values = [1.0, 2.0] }}", "fault.mode = {{ range = [0, 3, 2] }}")
    sw = load_sweep(_write(tmp_path, ranged.format(extra="")))
    assert [r.params["fault.mode"] for r in sw.runs] == [0, 0, 2, 2]
    assert all(isinstance(r.params["fault.mode"], int) for r in sw.runs)


def test_random_draws_are_seeded_common_to_grid_points_and_independent_of_the_grid(tmp_path):
    a = load_sweep(_write(tmp_path, SMALL.format(extra="")))
    draws = [r.params["plant.T"] for r in a.runs]
    assert draws[0] != draws[1]                     # two samples differ
    assert draws[:2] == draws[2:]                   # each gain sees the same draws (common random numbers)
    assert all(0.2 <= d < 0.6 for d in draws)
    again = load_sweep(_write(tmp_path, SMALL.format(extra="")))
    assert [r.params for r in again.runs] == [r.params for r in a.runs]
    bigger = load_sweep(_write(tmp_path, SMALL.replace("[1.0, 2.0]", "[1.0, 2.0, 3.0]").format(extra="")))
    assert [r.params["plant.T"] for r in bigger.runs][:4] == draws
    # An extended grid keeps the fingerprints (hence the stored results) of the runs it shares.
    assert {r.key for r in a.runs} <= {r.key for r in bigger.runs}
    reseeded = load_sweep(_write(tmp_path, SMALL.replace("seed = 7", "seed = 8").format(extra="")))
    assert [r.params["plant.T"] for r in reseeded.runs] != draws


BAD = """
titel = "typo"
[sweep]
scenario = "loop.toml"
stopp = 1.0
samples = 3
[parameters]
plant.KK = { values = [1.0] }
nosuch.k = { values = [1.0] }
plant.T = { linspace = [0.1, 1.0] }
fault.mode = { values = [1.5] }
stop = { values = [2000.0] }
[metrics]
a = { fn = "rmss", signal = "plant.y" }
b = { fn = "rms", signal = "plant.u" }
c = { fn = "rms", signal = "plant.y", window = [0.5, 5000.0] }
d = { fn = "os:system", signals = ["plant.y"] }
e = { fn = "components.mpc.metrics:nosuch", signals = ["plant.y"] }
f = { fn = "settling_time", signal = "plant.y" }
"""


def test_bad_sweep_file_reports_every_problem_with_the_names_available(tmp_path):
    with pytest.raises(SweepError, match=r"problems:") as ei:
        load_sweep(_write(tmp_path, BAD))
    text = str(ei.value)
    expected = [
        r"top level: unknown key 'titel' \(did you mean 'title'\?\)",
        r"\[sweep\]: unknown key 'stopp' \(did you mean 'stop'\?\)",
        r"samples = 3: no parameter is drawn at random",
        r"plant\.KK = 1\.0: .*plant has no parameter 'KK' \(did you mean 'K'\?\); available: .*T",
        r"nosuch\.k = 1\.0: expected 'component\.parameter' with a component of this scenario \(src, fault, plant\)",
        r"plant\.T: linspace expected \[start, stop, number of points >= 1\], got \[0\.1, 1\.0\]",
        r"fault\.mode = 1\.5: .*mode is Integer, got 1\.5",
        r"stop = 2000\.0: expected a stop time after the scenario's start \(0 s\) and not after its stop \(1000 s\)",
        r"\[metrics\] a: unknown metric function 'rmss' \(did you mean 'rms'\?\); built-in: rms, max_abs",
        r"\[metrics\] b: signal 'plant.u' is not recorded by the scenario \(did you mean plant.y\?\); recorded: src\.y, plant\.y",
        r"\[metrics\] c: window \[0\.5, 5000\.0\] expected inside \[0, 1000\] s",
        r"\[metrics\] d: fn: expected a function in the components package .* got module 'os'",
        r"\[metrics\] e: fn: components\.mpc\.metrics has no function 'nosuch'; functions: .*settling_time",
        r"\[metrics\] f: settling_time needs band expected a number > 0, got None",
    ]
    missing = [e for e in expected if not __import__("re").search(e, text)]
    assert not missing, f"not reported: {missing}\n{text}"
    assert len(ei.value.problems) == len(expected)


def test_bad_sweep_file_exits_2_through_the_cli_before_anything_runs(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", str(_write(tmp_path, BAD)), "--workers", "1", "--out", str(out), "-q"]) == 2
    assert "unknown metric function 'rmss'" in capsys.readouterr().err
    assert not out.exists()
    # `check` (and so `make check`, which checks every TOML under scenarios/) knows sweep files.
    assert main(["check", str(_write(tmp_path, BAD))]) == 2
    assert "14 problems" in capsys.readouterr().err
    assert main(["check", str(_write(tmp_path, SMALL.format(extra="")))]) == 0
    assert "OK (sweep of loop.toml: 4 runs, grid over plant.K, 2 draws of plant.T; metrics: y_final, e_rms)" \
        in capsys.readouterr().out


def test_a_scenario_given_to_sweep_is_named_as_such(tmp_path, capsys):
    """Not five 'unknown key' lines for [simulation], [components], ...: what it is and what to do."""
    scen = _write(tmp_path, SMALL.format(extra="")).parent / "loop.toml"
    assert main(["sweep", str(scen), "--workers", "1", "--out", str(tmp_path / "out"), "-q"]) == 2
    err = capsys.readouterr().err
    assert err == (f"error: {scen}: 1 problem:\n  - expected a sweep file (a [sweep] table naming a scenario, "
                   f"[parameters], [metrics]), got a scenario file: run it with `run {scen}`, or name it in a "
                   f"sweep file's [sweep].scenario (examples: scenarios/sweeps/)\n"), err


def test_a_sweep_file_given_to_run_is_named_as_such(tmp_path, capsys):
    sweep = _write(tmp_path, SMALL.format(extra=""))
    assert main(["run", str(sweep), "--out", str(tmp_path / "out"), "-q"]) == 2
    assert capsys.readouterr().err == (f"error: {sweep}: 1 problem:\n  - expected a scenario file ([simulation], "
                                       f"[components.NAME], ...), got a sweep file: run it with `sweep {sweep}` "
                                       f"(`check` takes either)\n")


def test_scenario_outside_the_project_and_sweep_folder_is_refused(tmp_path):
    p = tmp_path / "sub" / "sweep.toml"
    p.parent.mkdir()
    p.write_text('[sweep]\nscenario = "../../../../etc/passwd"\n', encoding="utf-8")
    with pytest.raises(SweepError, match=r"outside the project and the sweep file's folder"):
        load_sweep(p)


def test_shipped_sweeps_load(fmus_built):
    files = sorted((PROJECT / "scenarios" / "sweeps").glob("*.toml"))
    assert len(files) >= 2
    for f in files:
        sw = load_sweep(f)
        assert sw.runs and sw.metrics, f


# ----------------------------------------------------------------------------------------------
# metrics: analytic values
# ----------------------------------------------------------------------------------------------
def test_builtin_metrics_against_analytic_values():
    t = np.linspace(0.0, 2.0, 201)
    y = np.where(t < 1.0, 1.0 - t, 0.0)                   # a ramp down to 0 at t = 1, then 0
    cols = ["time", "y", "r"]
    table = np.column_stack([t, y, np.full_like(t, 0.5)])
    specs = [MetricSpec("iae", "iae", ("y",)), MetricSpec("fin", "final", ("y",), reference="r"),
             MetricSpec("mx", "max_abs", ("y",), reference=0.25, window=(1.0, 2.0)),
             MetricSpec("rms", "rms", ("y",), window=(1.5, 2.0), reference=-2.0),
             MetricSpec("ts", "settling_time", ("y",), band=0.1005, window=(0.5, 2.0))]
    m = compute_metrics(cols, table, specs)
    assert m["iae"] == pytest.approx(0.5, abs=1e-12)      # triangle area; exact for the trapezoid rule
    assert m["fin"] == -0.5
    assert m["mx"] == 0.25
    assert m["rms"] == 2.0
    assert m["ts"] == pytest.approx(0.4, abs=1e-12)       # |y| <= 0.1005 from t = 0.9 on


def test_settling_time_zero_in_band_nan_when_never_settled_and_dotted_functions_flattened():
    t = np.linspace(0.0, 1.0, 11)
    cols = ["time", "y", "ref"]
    table = np.column_stack([t, t, np.zeros_like(t)])
    m = compute_metrics(cols, table, [MetricSpec("a", "settling_time", ("y",), band=2.0),
                                      MetricSpec("b", "settling_time", ("y",), band=0.5),
                                      MetricSpec("c", "components.mpc.metrics:timing_metrics", ("y", "ref"),
                                                 args={"band": 0.5, "t_sp": [0.0, 1.0], "t_du": [0.0, 1.0],
                                                       "t_dy": [0.5, 1.0]})])
    assert m["a"] == 0.0 and math.isnan(m["b"])
    assert set(m) == {"a", "b", "c.t_sp", "c.t_du", "c.t_dy"}


def test_a_metric_that_cannot_be_computed_is_named():
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(ValueError, match=r"metric 'w' \(rms\): .*window \[2.0, 3.0\] holds no sample"):
        compute_metrics(["time", "y"], np.column_stack([t, t]), [MetricSpec("w", "rms", ("y",), window=(2.0, 3.0))])


# ----------------------------------------------------------------------------------------------
# runs through FMUs
# ----------------------------------------------------------------------------------------------
def _tables(res) -> dict[str, np.ndarray]:
    return {r["key"]: load_run_table(res.out_dir, r)[1] for r in res.records}


def test_serial_and_distributed_sweeps_are_bit_identical_and_equal_plain_runs(fmus_built, tmp_path, dask_scheduler):
    path = _write(tmp_path, SMALL.format(extra=""))
    serial = run_sweep(path, workers=1, out_dir=tmp_path / "serial", progress=False)
    dist = run_sweep(path, scheduler=dask_scheduler, out_dir=tmp_path / "dist", progress=False)
    assert serial.workers == 1 and dist.workers == 2
    assert serial.ok and dist.ok, [r["error"] for r in serial.records + dist.records]
    assert len(serial.executed) == len(dist.executed) == 4
    # The two runner processes of the cluster shared the runs between them.
    assert len({r["worker"] for r in dist.records}) == 2
    ts, td = _tables(serial), _tables(dist)
    assert ts.keys() == td.keys()
    for k in ts:
        assert ts[k].tobytes() == td[k].tobytes()
    assert [r["metrics"] for r in serial.records] == [r["metrics"] for r in dist.records]
    # Each run is the plain run with the same overrides (so the overrides were applied) ...
    run = serial.sweep.runs[3]
    ref = run_scenario(path.parent / "loop.toml", stop=0.3, overrides=run.overrides)
    assert ref.table.tobytes() == ts[run.key].tobytes()
    # ... and both the gain and the drawn time constant took effect: the lag's exact step response
    # (input stepping at 0.1 s) at the stop time 0.3 s.
    for r in serial.records:
        K, T = r["params"]["plant.K"], r["params"]["plant.T"]
        assert r["metrics"]["y_final"] == pytest.approx(K * (1 - math.exp(-0.2 / T)), rel=0, abs=LAG_EXACT)
    # Index, summary and plots.
    index = read_index(serial.index_path)
    assert [row["status"] for row in index] == ["ok"] * 4
    assert [float(row["y_final"]) for row in index] == [r["metrics"]["y_final"] for r in serial.records]
    summary = {(row["group"], row["metric"]): row for row in read_index(serial.summary_path)}
    finals = [r["metrics"]["y_final"] for r in serial.records]
    assert float(summary[("all", "y_final")]["mean"]) == pytest.approx(np.mean(finals), rel=1e-15)
    assert ("plant.K=2.0", "y_final") in summary                      # per grid point (2 samples each)
    assert sorted(p.name for p in serial.plots) == ["e_rms.png", "y_final.png"]


def test_resume_skips_done_runs_and_reevaluates_changed_metrics_without_simulating(fmus_built, tmp_path):
    path = _write(tmp_path, SMALL.format(extra=""))
    out = tmp_path / "out"
    first = run_sweep(path, workers=1, out_dir=out, progress=False, limit=3)      # "interrupted" after 3
    assert first.executed == [0, 1, 2] and first.count("pending") == 1
    assert [row["status"] for row in read_index(out / "index.csv")] == ["ok", "ok", "ok", "pending"]
    second = run_sweep(path, workers=1, out_dir=out, progress=False)
    assert second.executed == [3] and second.skipped == [0, 1, 2] and second.ok
    third = run_sweep(path, workers=1, out_dir=out, progress=False)
    assert third.executed == [] and len(third.skipped) == 4
    # A new metric: every stored run is re-evaluated from its table, none simulated again.
    path.write_text(path.read_text() + 'y_peak = { fn = "max", signal = "plant.y" }\n', encoding="utf-8")
    fourth = run_sweep(path, workers=1, out_dir=out, progress=False)
    assert fourth.executed == [] and fourth.reevaluated == [0, 1, 2, 3]
    for r in fourth.records:
        _, table = load_run_table(out, r)
        assert r["metrics"]["y_peak"] == table[:, 2].max()
        assert r["metrics"]["y_final"] == second.records[r["run"]]["metrics"]["y_final"]


def test_a_failing_run_is_recorded_and_the_others_complete(fmus_built, tmp_path, dask_scheduler, capsys):
    sweep = SMALL.replace("samples = 2", "samples = 1").replace("plant.T = {{ uniform = [0.2, 0.6] }}", "")
    sweep = sweep.replace("plant.K = {{ values = [1.0, 2.0] }}", "fault.mode = {{ values = [0, 1] }}\n"
                          "fault.t_fail = {{ values = [0.2, 10.0] }}").format(extra="")
    path = _write(tmp_path, sweep)
    out = tmp_path / "out"
    code = main(["sweep", str(path), "--scheduler", dask_scheduler, "--out", str(out), "-q", "--no-plot"])
    assert code == 1
    err = capsys.readouterr().err
    assert "run 2 failed: fault failed at t = 0.2 s: " in err and "injected failure (t_fail = 0.2 s)" in err
    rows = read_index(out / "index.csv")
    assert [r["status"] for r in rows] == ["ok", "ok", "failed", "ok"]
    assert "injected failure" in rows[2]["error"] and rows[2]["y_final"] == ""
    # The failed run's rows up to the failure are kept.
    rec = json.loads((out / rows[2]["result"]).with_suffix(".json").read_text())
    _, table = load_run_table(out, rec)
    assert table[-1, 0] == pytest.approx(0.2, abs=1e-12)
    # Started again, the failure counts as done; --retry-failed runs it again (and it fails again).
    again = run_sweep(path, scheduler=dask_scheduler, out_dir=out, progress=False)
    assert again.executed == [] and again.count("failed") == 1
    retried = run_sweep(path, workers=1, out_dir=out, progress=False, retry_failed=True)
    assert retried.executed == [2] and retried.count("failed") == 1


def test_a_run_over_the_timeout_is_killed_and_the_next_runs_in_a_fresh_runner(fmus_built, tmp_path):
    sweep = """
[sweep]
scenario = "loop.toml"
timeout = 8.0          # s; the long run needs minutes (20 M steps); the short one (FMU load + 0.3 s)
                       # must fit with room on a loaded 2-core machine
runs_per_process = 5
[parameters]
stop = { values = [20000.0, 0.3] }
[metrics]
y_final = { fn = "final", signal = "plant.y" }
"""
    path = _write(tmp_path, sweep)
    # 20 M steps: our own export library runs the 1 M of stop = 1000 s within the 8 s on a quiet machine
    (tmp_path / "loop.toml").write_text(LOOP.replace("stop = 1000.0", "stop = 20000.0"), encoding="utf-8")
    res = run_sweep(path, workers=1, out_dir=tmp_path / "out", progress=False)
    assert [r["status"] for r in res.records] == ["timeout", "ok"]
    # the runner's status record says what it was doing (issue 24)
    assert re.search(r"no answer from the runner process after 8 s \(running; (src|fault|plant) in fmi2\w+ at "
                     r"t = [0-9.]+ s\); it was killed", res.records[0]["error"]), res.records[0]["error"]
    assert res.records[0]["worker"] != res.records[1]["worker"]


def test_a_runner_that_dies_is_reported_as_crashed_with_its_signal():
    r = _Runner()
    r.start()
    try:
        os.kill(r.hello["pid"], signal.SIGKILL)
        with pytest.raises(RunnerDied, match=r"exited with code -9 \(SIGKILL\) while running") as ei:
            r._readline(r.proc, 30.0, "running")
        assert ei.value.status == "crashed"
    finally:
        r.close()


def test_runners_are_recycled_after_runs_per_process(fmus_built, tmp_path):
    sweep = SMALL.replace("seed = 7", "seed = 7\nruns_per_process = 2").format(extra="")
    res = run_sweep(_write(tmp_path, sweep), workers=1, out_dir=tmp_path / "out", progress=False)
    workers = [r["worker"] for r in res.records]
    assert workers[0] == workers[1] != workers[2] == workers[3]


def test_usage_errors_are_reported_before_anything_runs(fmus_built, tmp_path, capsys):
    from orchestration.errors import UsageError

    path = _write(tmp_path, SMALL.format(extra=""))
    with pytest.raises(UsageError, match=r"--workers: expected a positive integer, got 0"):
        run_sweep(path, workers=0, out_dir=tmp_path / "a")
    with pytest.raises(UsageError, match=r"give one or the other"):
        run_sweep(path, workers=2, scheduler="tcp://127.0.0.1:1", out_dir=tmp_path / "b")
    assert main(["sweep", str(path), "--scheduler", "tcp://127.0.0.1:9", "--out", str(tmp_path / "c"), "-q"]) == 2
    assert "--scheduler tcp://127.0.0.1:9: cannot connect" in capsys.readouterr().err
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder", encoding="utf-8")
    assert main(["sweep", str(path), "--out", str(blocker / "out"), "-q"]) == 2
    assert f"--out {blocker / 'out'}: the results cannot be written there" in capsys.readouterr().err
    assert main(["sweep", str(path), "--out", str(blocker), "-q"]) == 2
    assert "expected a folder to write into, but it is an existing file" in capsys.readouterr().err


# No-FMI and FMU runs agree to rounding (the master's own test bounds them by 1e-12) but are
# different runs: a sweep switched to no_fmi must not reuse the FMU results stored in its folder.
NO_FMI_AGREE = 1e-12


def test_no_fmi_sweep_runs_again_and_agrees_with_the_fmu_sweep(fmus_built, tmp_path):
    path = _write(tmp_path, SMALL.replace("samples = 2", "samples = 1").format(extra=""))
    out = tmp_path / "out"
    fmu = run_sweep(path, workers=1, out_dir=out, progress=False, plots=False)
    path.write_text(path.read_text().replace("stop = 0.3", "stop = 0.3\nno_fmi = true"), encoding="utf-8")
    py = run_sweep(path, workers=1, out_dir=out, progress=False, plots=False)
    assert fmu.ok and py.ok and py.executed == [0, 1] and not py.skipped
    for a, b in zip(fmu.records, py.records):
        assert a["key"] != b["key"]
        np.testing.assert_allclose(load_run_table(out, b)[1], load_run_table(out, a)[1], rtol=0, atol=NO_FMI_AGREE)


def test_a_runner_that_exited_idle_is_replaced_without_losing_the_run(monkeypatch):
    r = _Runner()
    r.start()
    try:
        first = r.hello["pid"]
        r.proc.stdin.write(b'{"quit": true}\n')      # as after RUNNER_IDLE_S without a run
        r.proc.stdin.flush()
        r.proc.wait()
        # The race: the runner exits just after the parent found it alive.
        seen = iter([True])
        monkeypatch.setattr(r, "alive", lambda: next(seen, False))
        reply, table, _, _ = r.run({"scenario": "scenarios/demo/lag_loop.toml", "no_fmi": True, "stop": 0.01,
                                 "overrides": {}, "metrics": []}, timeout=60)
        assert reply["status"] == "ok" and table.shape[0] > 1
        assert r.hello["pid"] != first and r.count == 1
    finally:
        r.close()


def test_package_metrics_take_whole_vector_ports_and_may_omit_time():
    t = np.linspace(0.0, 1.0, 5)
    cols = ["time", "sat.y[1]", "sat.y[2]", "sat.y[3]", "sat.y[4]", "sat.y[5]", "sat.y[6]"]
    tau = np.column_stack([np.full_like(t, v) for v in (1.0, 2.0, 2.0, 3.0, 0.0, 4.0)])
    m = compute_metrics(cols, np.column_stack([t, tau]),
                        [MetricSpec("teci", "components.auv.metrics:teci", ("sat.y",), time=False)])
    assert m == {"teci[1]": 9.0, "teci[2]": 25.0}          # |(1, 2, 2)|^2, |(3, 0, 4)|^2


def test_vector_ports_are_refused_by_builtin_metrics_and_time_is_checked(fmus_built, tmp_path):
    sweep = f"""
[sweep]
scenario = "{PROJECT / 'scenarios/auv/case1_ic1.toml'}"
[metrics]
ok = {{ fn = "components.auv.metrics:teci", signals = ["sat.y"], time = false }}
v = {{ fn = "max", signal = "sat.y" }}
w = {{ fn = "components.auv.metrics:teci", signals = ["sat.y"], time = "no" }}
x = {{ fn = "components.mpc.metrics:settling_time", signals = ["sat.y[1]"], time = false }}
y = {{ fn = "components.auv.metrics:teci", signals = ["sat.yy"], time = false }}
"""
    p = tmp_path / "sweep.toml"
    p.write_text(sweep, encoding="utf-8")
    with pytest.raises(SweepError) as ei:
        load_sweep(p)
    text = str(ei.value)
    assert "[metrics] v: signal 'sat.y' is a vector port; built-in metrics take one element, e.g. 'sat.y[1]'" in text
    assert "[metrics] w: time expected true (call fn(t, *signals)) or false (fn(*signals)), got 'no'" in text
    assert ("[metrics] x: components.mpc.metrics:settling_time cannot be called as fn(sat.y[1]): "
            "missing a required argument") in text
    assert "[metrics] y: signal 'sat.yy' is not recorded by the scenario (did you mean sat.y" in text
    assert "; vector ports: " in text and "[metrics] ok" not in text
    assert len(ei.value.problems) == 4


def test_a_killed_runner_leaves_no_temporary_files(fmus_built):
    r = _Runner()
    r.start()
    tmp = Path(r._tmp)
    r.run({"scenario": "scenarios/demo/lag_loop.toml", "no_fmi": False, "stop": 0.01, "overrides": {},
           "metrics": []}, timeout=60)
    assert any(tmp.rglob("*.so")), "the runner extracts its FMUs below its own TMPDIR"
    r.kill()                                         # as on a timeout: no chance to clean up itself
    assert not tmp.exists()


def test_the_sweep_example_of_the_docs_runs_and_its_settling_time_is_met_somewhere(fmus_built, tmp_path):
    """docs/sweeps.md's example as a newcomer copies it: it checks as the page says (6 runs) and
    its settling-time metric is a number for some runs, not NaN in every run of the table."""
    import re

    page = (PROJECT / "docs" / "sweeps.md").read_text(encoding="utf-8")
    text = re.search(r"## The sweep file\s+```toml\n(.*?)```", page, re.S).group(1)
    demo = PROJECT / "scenarios" / "demo" / "lag_loop.toml"
    assert 'scenario = "../demo/lag_loop.toml"' in text
    path = tmp_path / "example.toml"    # its scenario path as it resolves from scenarios/sweeps/
    path.write_text(text.replace('"../demo/lag_loop.toml"', json.dumps(str(demo))), encoding="utf-8")
    res = run_sweep(path, workers=1, out_dir=tmp_path / "out", progress=False, plots=False)
    assert res.ok and len(res.records) == 6, [r["error"] for r in res.records]
    settled = [r["metrics"]["t_settle"] for r in res.records if math.isfinite(r["metrics"]["t_settle"])]
    assert settled, [r["metrics"] for r in res.records]


def test_a_sweep_file_is_read_as_a_scenario_file_is(tmp_path):
    """One TOML reader (master/scenario.py read_toml): a key set twice is named, a byte order
    mark is dropped, a file that is not UTF-8 is said so."""
    dup = tmp_path / "dup.toml"
    dup.write_text("[sweep]\nscenario = 'a.toml'\nscenario = 'b.toml'\n")
    with pytest.raises(SweepError, match=r"broken TOML: .*: key 'sweep.scenario' is set twice \(lines 2 and 3\)"):
        load_sweep(dup)
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"\xff\xfe[sweep]\n")
    with pytest.raises(SweepError, match="not a UTF-8 text file"):
        load_sweep(binary)


@pytest.mark.skipif(__import__("shutil").which("gcc") is None, reason="needs gcc to build the C test FMU")
def test_a_runner_that_crashes_inside_an_fmu_is_reported_with_the_call_and_the_time(fmus_built, tmp_path):
    """Issue 24: the runner's status record names what it was doing when it died."""
    from tests.exchange.bad_fmus import build_bad_cs

    build_bad_cs(tmp_path, "segv_step")
    (tmp_path / "crash.toml").write_text(toml_text(scenario(
        {"plant": {"fmu": "bad_segv_step.fmu", "parameters": {"T": 0.5}, "inputs": {"u": 1.0}}},
        stop=1.0, step=0.001)), encoding="utf-8")
    path = tmp_path / "sweep.toml"
    path.write_text('[sweep]\nscenario = "crash.toml"\n[parameters]\nplant.t_bad = { values = [0.25, 2.0] }\n'
                    '[metrics]\ny = { fn = "final", signal = "plant.y" }\n', encoding="utf-8")
    res = run_sweep(path, workers=1, out_dir=tmp_path / "out", progress=False)
    assert [r["status"] for r in res.records] == ["crashed", "ok"]
    assert re.search(r"the runner process exited with code -11 \(SIGSEGV\) while running; plant in fmi2DoStep at "
                     r"t = 0\.25 s", res.records[0]["error"]), res.records[0]["error"]


def test_sigterm_ends_a_sweep_like_ctrl_c_and_removes_its_runners_folders(fmus_built, tmp_path):
    """Issue 24: SIGTERM (a batch scheduler, `timeout`) killed the driver at once and left its
    runner's temporary folder behind."""
    import subprocess
    import sys
    import time

    sweep = '[sweep]\nscenario = "loop.toml"\n[parameters]\nplant.K = { values = [1.0, 2.0] }\n'
    path, tmp = _write(tmp_path, sweep), tmp_path / "tmp"
    tmp.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "orchestration", "sweep", str(path), "--workers", "1", "--out",
                             str(tmp_path / "out"), "-q", "--no-plot"], cwd=PROJECT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, "TMPDIR": str(tmp)})
    t_end = time.monotonic() + 120
    while not list(tmp.glob("marine-sweep-runner-*/*.so")) and not list(tmp.rglob("*.so")):
        assert proc.poll() is None and time.monotonic() < t_end, proc.communicate()
        time.sleep(0.1)                        # until the runner has extracted its FMUs: it is running
    proc.send_signal(signal.SIGTERM)
    _out, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert "terminated by SIGTERM: 2 runs pending; start the same command again to resume" in err
    assert "Traceback" not in err
    assert not list(tmp.glob("marine-sweep-runner-*"))
