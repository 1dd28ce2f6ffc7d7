"""``run --profile``: per-block cost table, the FMI boundary's share with ``--no-fmi``, no cost when off.

No timed assertions (speed goes to ``make bench``): these check the table's structure, that the
parts add up to no more than the whole, and that profiling off runs the unwrapped operations.
"""
from __future__ import annotations

import csv
import inspect
import json
from pathlib import Path

import numpy as np
import pytest

from orchestration import check_scenario, run_scenario
from orchestration.master import profiling
from orchestration.cli import main
from orchestration.master.profiling import MASTER, boundary_cost, format_comparison

pytestmark = pytest.mark.fmu
PROJECT = Path(__file__).resolve().parents[2]
DEMO = PROJECT / "scenarios/demo/lag_loop.toml"
COMPONENTS = ["ref", "err", "ctrl", "sat", "plant"]
STOP = 0.5   # s: 500 base steps are enough to exercise every operation


def test_profile_off_runs_the_unwrapped_operations(fmus_built, monkeypatch):
    """Without --profile no profiler is attached: its wrappers are never built, nor does the C
    loop time anything. With it, the Python loop wraps the operations and the C loop times its
    calls itself (master/cloop.py)."""
    def boom(*_a, **_k):
        raise AssertionError("profiling wrappers built although profile=False")
    monkeypatch.setattr(profiling.Profiler, "instrument", boom)
    monkeypatch.setattr(profiling.Profiler, "on_plan_times", boom)
    for loop in ("c", "python"):
        monkeypatch.setenv("MARINE_FMU_LOOP", loop)
        res = run_scenario(DEMO, stop=STOP)
        assert res.ok and res.profile is None
    from orchestration.master import cloop
    for loop in ("c", "python") if cloop.plan_module() is not None else ("python",):
        monkeypatch.setenv("MARINE_FMU_LOOP", loop)
        with pytest.raises(AssertionError, match="profiling wrappers built"):
            run_scenario(DEMO, stop=STOP, profile=True)


@pytest.mark.parametrize("no_fmi", [False, True])
def test_profile_has_every_block_and_the_master_share_within_the_run(fmus_built, no_fmi):
    res = run_scenario(DEMO, stop=STOP, profile=True, no_fmi=no_fmi)
    assert res.ok, res.error
    prof = res.profile
    assert list(prof) == COMPONENTS + [MASTER]
    for name in COMPONENTS:
        assert set(prof[name]) == {"set", "get", "step"}
        assert prof[name]["step"] > 0 and prof[name]["get"] > 0
    assert prof["ref"]["set"] == 0.0            # a source has no inputs to set
    assert prof[MASTER]["total"] >= 0.0
    per_step = sum(sum(d.values()) for d in prof.values())
    # The parts (and the master's share) are the loop's time; the run's wall time also holds set-up.
    assert per_step * res.steps <= res.wall_time


def test_profiled_run_gives_the_same_results(fmus_built):
    a = run_scenario(DEMO, stop=STOP)
    b = run_scenario(DEMO, stop=STOP, profile=True)
    assert np.array_equal(a.table, b.table)


def test_cli_profile_prints_the_table_and_writes_it_beside_the_results(fmus_built, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(DEMO), "--profile", "--stop", str(STOP), "--out", str(out), "--no-plot", "-q"]) == 0
    text = capsys.readouterr().out
    assert "FMU run, microseconds per base step" in text
    for name in COMPONENTS + ["(master loop)", "total per step"]:
        assert name in text
    rows = list(csv.DictReader(open(out / "profile.csv")))
    assert [r["component"] for r in rows] == COMPONENTS + [MASTER]
    assert set(rows[0]) == {"component", "set_s_per_step", "get_s_per_step", "dostep_s_per_step", "total_s_per_step"}
    info = json.loads((out / "run.json").read_text())
    assert set(info["profile_s_per_step"]) == set(COMPONENTS + [MASTER])


def test_cli_profile_with_no_fmi_shows_the_fmi_boundary_per_block(fmus_built, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(DEMO), "--profile", "--no-fmi", "--stop", str(STOP), "--out", str(out),
                 "--no-plot", "-q"]) == 0
    text = capsys.readouterr().out
    assert "FMU run" in text and "no-FMI run" in text and "FMI boundary" in text
    assert "OK (no-FMI)" in text
    assert json.loads((out / "run.json").read_text())["mode"] == "no-fmi"   # results: the no-FMI run
    rows = {r["component"]: r for r in csv.DictReader(open(out / "profile.csv"))}
    assert list(rows) == COMPONENTS + [MASTER]
    for name, r in rows.items():
        fmu, py, diff = (float(r[k]) for k in ("fmu_total_s_per_step", "nofmi_total_s_per_step", "boundary_s_per_step"))
        assert diff == fmu - py, name
        if name != MASTER:
            assert fmu > 0 and py > 0


def test_boundary_cost_is_fmu_minus_nofmi_per_operation():
    fmu = {"a": {"set": 3e-6, "get": 4e-6, "step": 2e-6}, MASTER: {"total": 5e-6}}
    py = {"a": {"set": 1e-6, "get": 1e-6, "step": 1e-6}, MASTER: {"total": 4e-6}}
    cost = boundary_cost(fmu, py)
    assert cost["a"]["fmu_total"] == pytest.approx(9e-6) and cost["a"]["nofmi_total"] == pytest.approx(3e-6)
    assert cost["a"]["boundary"] == pytest.approx(6e-6)
    assert cost[MASTER]["boundary"] == pytest.approx(1e-6)
    table = format_comparison(fmu, py)
    assert "    6.00      3.0" in table.splitlines()[3]   # boundary us/step, FMU/no-FMI ratio of block a


def test_the_bench_variants_are_one_loop_with_and_without_observers(fmus_built):
    """make bench's core case compares the loop with no observer, with the recorder (a normal
    run) and with the profiler too: attached by hand, the recorder records what execute does."""
    from orchestration.master.execution import Execution, execute, horizon
    from orchestration.master.recorder import Recorder

    st = check_scenario(DEMO)
    t_stop, n = horizon(st, STOP)
    bare = Execution(st, n, t_stop).run()
    assert bare.error is None and bare.ticks == n
    rec = Recorder(st.column_names(), None, st.scenario.output_interval)
    assert Execution(st, n, t_stop, [rec]).run().error is None
    a, b = execute(st, stop=STOP), execute(st, stop=STOP, profile=True)
    assert a.ok and b.ok and np.array_equal(a.table, rec.table) and np.array_equal(a.table, b.table)


def test_cli_profile_with_no_fmi_times_the_fmu_run_with_the_same_options(fmus_built, tmp_path, monkeypatch):
    """The timed FMU run is the no-FMI run's twin: same algorithm, same --strict."""
    import orchestration.master.api as api

    calls = []
    real = api.check_scenario   # every run is checked first: the no-FMI run by `run`, its twin by run_scenario
    signature = inspect.signature(real)

    def recording(*args, **kwargs):
        bound = signature.bind(*args, **kwargs)
        bound.apply_defaults()
        calls.append(bound.arguments)
        return real(*args, **kwargs)

    monkeypatch.setattr(api, "check_scenario", recording)
    assert main(["run", str(DEMO), "--profile", "--no-fmi", "--algorithm", "jacobi", "--strict", "--stop", str(STOP),
                 "--out", str(tmp_path), "--no-plot", "-q"]) == 0
    assert [(c["no_fmi"], c.get("algorithm"), c.get("strict")) for c in calls] == [(True, "jacobi", True),
                                                                                  (False, "jacobi", True)]
