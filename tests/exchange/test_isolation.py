"""Out-of-process components (``isolation = "process"``, ``isolate="each"``; orchestration/master/isolated.py).

An isolated component's FMU runs in a helper process of its own; the master talks to it through
shared memory. What is checked here:

* results are bit-identical to the in-process run (the demo loop, a multirate loop with a delayed
  edge, the native 3-FMU loop, AUV Case 1 shortened; the C loop and the Python loop);
* one round trip per tick for a component whose outputs are state only, two for a feedthrough one;
* a crafted C FMU (``c/isolate_crash.c``, built with gcc here) that segfaults, calls ``exit(3)`` or
  ``exit(0)`` in ``fmi2DoStep``, aborts in ``fmi2FreeInstance`` or hangs gives a SimulationError
  naming the component, the FMI call and the time; the rows before it are kept and this process
  (the test's, as a notebook's or a sweep's) goes on to the next run;
* ``check`` refuses a bad ``isolation`` value; ``run --isolate`` and ``check --isolate``.

``isolate="each"`` puts every FMU in a helper of its own; ``--isolate`` (``isolate=True``) runs the
whole run in one helper process, tested in test_isolation_grouped.py.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from orchestration import check_scenario, run_scenario
from orchestration.errors import ScenarioError, StuckCall
from orchestration.fmi.channel import unavailable
from orchestration.master.execution import Execution, horizon

from tests.core.helpers import api_budget_to_reach, scenario, write
from tests.exchange.cfmu import _md, build_c_fmu, build_init_mark, build_lag, build_pctrl, build_saturation_1

pytestmark = [pytest.mark.fmu, pytest.mark.skipif(unavailable() is not None, reason=str(unavailable()))]
PROJECT = Path(__file__).resolve().parents[2]
DEMO = PROJECT / "scenarios/demo/lag_loop.toml"
AUV = PROJECT / "scenarios/auv/case1_ic1.toml"
C_DIR = Path(__file__).resolve().parent / "c"


def assert_identical(a, b) -> None:
    assert a.ok and b.ok, (a.error, b.error)
    assert a.columns == b.columns and a.steps == b.steps
    assert np.array_equal(a.table, b.table, equal_nan=True)


@pytest.mark.parametrize("loop", ["c", "python"])
def test_the_demo_loop_isolated_is_bit_identical_to_in_process(fmus_built, monkeypatch, loop):
    monkeypatch.setenv("MARINE_FMU_LOOP", loop)
    a = run_scenario(DEMO, stop=1.0)
    b = run_scenario(DEMO, stop=1.0, isolate="each")
    assert b.loop == loop
    assert_identical(a, b)
    assert b.loop_callbacks is None      # the C loop calls the helpers' channel natively


@pytest.mark.parametrize("loop", ["c", "python"])
def test_multirate_jacobi_and_a_delayed_edge_isolated_are_bit_identical(fmus_built, monkeypatch, tmp_path, loop):
    monkeypatch.setenv("MARINE_FMU_LOOP", loop)
    for algorithm in ("gauss-seidel", "jacobi"):
        d = scenario({"src": {"fmu": "step", "parameters": {"t_step": 0.3, "y0": 0.0, "y1": 1.0}},
                      "plant": {"fmu": "lag", "step_multiple": 7, "parameters": {"T": 0.2, "K": 2.0}},
                      "err": {"fmu": "sum", "parameters": {"k1": 1.0, "k2": -1.0}, "isolation": "process"}},
                     [("src.y", "err.u1"), ("plant.y", "err.u2", {"delay": 1, "initial": 0.5}), ("err.y", "plant.u")],
                     stop=1.0, step=0.01, output={"interval": 3}, algorithm=algorithm)
        path = write(tmp_path, d, f"multirate_{algorithm}.toml")
        a = run_scenario(path)
        d["components"]["plant"]["isolation"] = "process"
        b = run_scenario(write(tmp_path, d, f"multirate_{algorithm}_isolated.toml"))
        c = run_scenario(path, isolate="each")
        assert_identical(a, b)
        assert_identical(a, c)


def _native_loop(tmp_path: Path, stop: float = 0.5) -> Path:
    from orchestration.bench.native import SCENARIO

    for build in (build_lag, build_pctrl, build_saturation_1):
        build(tmp_path)
    return write(tmp_path, SCENARIO.format(stop=stop, h=0.001, d=tmp_path), "native.toml")


def test_the_native_loop_isolated_is_bit_identical_with_one_round_trip_per_tick_per_helper(tmp_path):
    path = _native_loop(tmp_path)
    a = run_scenario(path)
    b = run_scenario(path, isolate="each")
    assert_identical(a, b)
    # the plant's output is state only: its step fetches its next get ("set u, doStep, get y");
    # ctrl and sat feed through and have no late inputs: their step runs in the exchange of their
    # get ("set, get, doStep")
    st = check_scenario(path, isolate="each")
    _stop, n = horizon(st)
    run = Execution(st, n, _stop)
    end = run.run()
    assert end.error is None
    trips = {a.name: a.round_trips for a in run.adapters}
    # one per tick, plus the get of initialisation mode and: the plant's of tick 0 (nothing stepped
    # before it), ctrl's and sat's of the last tick (nothing steps after it)
    assert trips == {"plant": n + 2, "ctrl": n + 2, "sat": n + 2}, trips


@pytest.mark.parametrize("loop", ["c", "python"])
def test_the_first_get_run_ahead_reads_the_helpers_values_of_tick_0(fmus_built, tmp_path, monkeypatch, loop):
    """A feedthrough component's step runs in its get's exchange: the master waits for the
    helper's answer to the get (part_seq), which the helper gives to such commands only. The
    first one after initialisation (whose last command had no split) did not wait, and tick 0
    kept the value got in initialisation mode: here u + 1000 instead of u."""
    monkeypatch.setenv("MARINE_FMU_LOOP", loop)
    build_init_mark(tmp_path)
    path = write(tmp_path, scenario({"src": {"fmu": "step", "parameters": {"t_step": 0.25, "y0": 2.0, "y1": 3.0}},
                                     "m": "init_mark_c.fmu"}, [("src.y", "m.u")], stop=0.5, step=0.125))
    a = run_scenario(path)
    b = run_scenario(path, isolate="each")
    np.testing.assert_array_equal(a.signal("m.y"), [2.0, 2.0, 3.0, 3.0, 3.0])   # independent: y = u
    assert_identical(a, b)


def test_auv_case1_feedthrough_components_make_one_round_trip_per_tick(fmus_built):
    st = check_scenario(AUV, stop=0.2, isolate="each")
    t_stop, n = horizon(st, 0.2)
    run = Execution(st, n, t_stop)
    assert run.run().error is None
    trips = {a.name: a.round_trips for a in run.adapters}
    # state only (prefetched by the step) or feedthrough without late inputs (the step in the
    # get's exchange): one per tick; plant and obs have inputs set both before their get (phase
    # A) and after it (phase B, late): "set, get", then "set, doStep"
    assert trips == {"ref": n + 2, "dist": n + 2, "plant": 2 * n + 2, "obs": 2 * n + 2, "comp": n + 2,
                     "ctrl": n + 2, "sat": n + 2}, trips


def test_auv_case1_shortened_isolated_is_bit_identical(fmus_built):
    a = run_scenario(AUV, stop=0.2)
    b = run_scenario(AUV, stop=0.2, isolate="each")
    assert_identical(a, b)


# ---- crashes -------------------------------------------------------------------------------------
CRASH_XML = _md("isolate_crash", "an integrator that fails on purpose (tests/exchange/c/isolate_crash.c)", "", """
    <ScalarVariable name="mode" valueReference="0" causality="parameter" variability="fixed"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="t_crash" valueReference="1" causality="parameter" variability="fixed"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="2" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="3" causality="output" variability="continuous" initial="exact"><Real start="0"/></ScalarVariable>""",
    """
    <Outputs><Unknown index="4" dependencies=""/></Outputs>
    <InitialUnknowns/>""")


@pytest.fixture
def crash_fmu(tmp_path) -> Path:
    """The crash model beside the test's scenarios (a scenario's FMU lies inside its folder)."""
    return build_c_fmu(C_DIR / "isolate_crash.c", tmp_path, "isolate_crash", CRASH_XML)


def _crash_loop(tmp_path: Path, fmu: Path, mode: int, isolation: str = "process") -> Path:
    """The crash model beside an in-process C lag that it drives: y feeds the lag's input."""
    lag = build_lag(tmp_path)
    d = scenario({"bad": {"fmu": str(fmu), "isolation": isolation, "parameters": {"mode": float(mode), "t_crash": 1.0},
                          "inputs": {"u": 1.0}},
                  "plant": {"fmu": str(lag), "parameters": {"T": 0.5, "K": 1.0}}},
                 [("bad.y", "plant.u")], stop=2.0, step=0.1, output={"variables": ["bad.y", "plant.y"]})
    return write(tmp_path, d, f"crash_{mode}_{isolation}.toml")


@pytest.mark.parametrize("mode, how", [(1, r"was killed by signal 11 \(SIGSEGV\)"), (2, "exited with code 3"),
                                       (3, "exited with code 0")])
def test_a_helper_that_dies_in_dostep_is_a_named_error_and_the_rows_are_kept(tmp_path, crash_fmu, mode, how):
    res = run_scenario(_crash_loop(tmp_path, crash_fmu, mode), out_dir=tmp_path / "out")
    assert not res.ok
    assert res.error.component == "bad" and res.error.time == 1.0
    with pytest.raises(type(res.error), match=rf"^bad failed at t = 1 s: its helper process {how} in fmi2DoStep "):
        raise res.error
    # every row up to the failing step, in memory and on disk; the integrator's y = t
    assert res.time[-1] == 1.0 and len(res.time) == 11
    assert np.allclose(res.signal("bad.y"), np.arange(11) * 0.1, rtol=0, atol=1e-12)
    assert len((tmp_path / "out" / res.csv_path.name).read_text().splitlines()) == 12
    # this process goes on: the next run (in-process, the same FMU) is fine
    ok = run_scenario(_crash_loop(tmp_path, crash_fmu, 0, "none"))
    assert ok.ok and ok.time[-1] == 2.0


def test_an_abort_in_free_instance_fails_the_run_after_every_row(tmp_path, crash_fmu):
    res = run_scenario(_crash_loop(tmp_path, crash_fmu, 4))
    assert not res.ok and res.time[-1] == 2.0 and len(res.time) == 21
    with pytest.raises(type(res.error), match=r"^bad failed at t = 2 s: its helper process was killed by signal 6 "
                                              r"\(SIGABRT\) in fmi2FreeInstance "):
        raise res.error


def test_an_fmu_error_in_the_helper_is_the_in_process_error(tmp_path, crash_fmu):
    a = run_scenario(_crash_loop(tmp_path, crash_fmu, 6, "none"))
    b = run_scenario(_crash_loop(tmp_path, crash_fmu, 6))
    assert not a.ok and not b.ok
    assert str(a.error) == str(b.error) == "bad failed at t = 1 s: the crash model fails on purpose at t = 1"
    assert np.array_equal(a.table, b.table)


@pytest.mark.parametrize("loop", ["c", "python"])
def test_a_request_to_end_the_run_from_a_step_run_ahead_ends_it_as_in_process(tmp_path, crash_fmu, monkeypatch, loop):
    # bad feeds through ("set u, get y") with no late input: its step runs in its get's exchange
    monkeypatch.setenv("MARINE_FMU_LOOP", loop)
    a = run_scenario(_crash_loop(tmp_path, crash_fmu, 7, "none"))
    b = run_scenario(_crash_loop(tmp_path, crash_fmu, 7))
    assert a.ok and b.ok and a.terminated is not None and b.terminated is not None
    assert (b.terminated.component, b.terminated.time) == (a.terminated.component, a.terminated.time) == ("bad", 1.0)
    assert_identical(a, b)
    assert a.time[-1] == pytest.approx(1.1)


def test_a_hang_in_the_helper_ends_at_the_timeout_naming_the_call(tmp_path, crash_fmu):
    path = _crash_loop(tmp_path, crash_fmu, 5)
    budget = api_budget_to_reach(path, 0.9, 3)     # room to reach the hang at t = 1 s on a loaded machine
    t0 = time.perf_counter()
    res = run_scenario(path, timeout=budget)
    wall = time.perf_counter() - t0
    assert isinstance(res.error, StuckCall)
    with pytest.raises(StuckCall, match=r"^bad failed at t = 1 s: fmi2DoStep had not returned when the wall-clock "
                                        rf"budget of {budget} s ran out \(--timeout\); its helper process was killed$"):
        raise res.error
    assert res.time[-1] == res.error.time == 1.0
    assert wall < budget + 1.0 + res.setup_time, wall


# ---- check and the command line ------------------------------------------------------------------
def test_check_refuses_a_bad_isolation_value(tmp_path):
    d = scenario({"src": {"fmu": "step", "isolation": "thread"}})
    with pytest.raises(ScenarioError, match=r"\[components\.src\]\.isolation: expected one of 'none', 'process' "
                                            r"\(\"process\": its FMU runs in a helper process of its own\), "
                                            r"got 'thread'"):
        check_scenario(write(tmp_path, d))


def test_isolation_does_not_apply_to_no_fmi_blocks(fmus_built, tmp_path):
    d = scenario({"src": {"fmu": "step", "isolation": "process"}})
    st = check_scenario(write(tmp_path, d), no_fmi=True)
    assert st.components[0].isolation == "none"
    assert any("does not apply with --no-fmi" in n for n in st.notes)


def test_run_and_check_take_isolate(fmus_built, tmp_path, capsys):
    from orchestration.cli import main

    assert main(["check", str(DEMO), "--isolate"]) == 0
    assert main(["run", str(DEMO), "--isolate", "--stop", "0.2", "--out", str(tmp_path), "-q", "--no-plot"]) == 0
    a = run_scenario(DEMO, stop=0.2)
    from orchestration.master.recorder import read_csv
    _cols, table = read_csv(tmp_path / "lag_loop.csv")
    assert np.array_equal(table, a.table)


def wait_signal_handled(pid: int, signum: int, within: float = 120.0) -> None:
    """Until process ``pid`` (single-threaded: the supervisor) has taken signal ``signum`` and
    gone back to sleep, i.e. its handler ran. A second signal sent before that merges with the
    first (the kernel keeps one pending signal of a kind, Python one call of its handler): on a
    loaded machine, a fixed pause between two Ctrl-C was not enough."""
    bit = 1 << (signum - 1)
    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        fields = dict(line.split(":", 1) for line in Path(f"/proc/{pid}/status").read_text().splitlines()
                      if ":" in line)
        pending = int(fields["SigPnd"], 16) | int(fields["ShdPnd"], 16)
        if not pending & bit and fields["State"].split()[0] == "S":
            return
        time.sleep(0.01)
    pytest.fail(f"process {pid} did not take signal {signum} within {within:g} s")


def test_a_second_ctrl_c_ends_a_run_hung_in_an_isolated_fmu(tmp_path, crash_fmu):
    import os
    import signal
    import subprocess
    import sys
    import threading

    path = _crash_loop(tmp_path, crash_fmu, 5)
    out = tmp_path / "out"
    # SIGINT at its default in the child: a test runner (or a shell's background job) may start
    # us with it ignored, which the command would inherit
    proc = subprocess.Popen([sys.executable, "-m", "orchestration", "run", str(path), "--out", str(out), "-q",
                             "--no-plot"], cwd=PROJECT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(PROJECT)},
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stderr), daemon=True)
    reader.start()
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None and not any("hangs from t = 1" in x for x in lines):
            time.sleep(0.05)
        assert proc.poll() is None, lines
        proc.send_signal(signal.SIGINT)       # the first stops the run at the next chunk boundary: none comes
        wait_signal_handled(proc.pid, signal.SIGINT)    # forwarded to the run, not merged with the second
        time.sleep(0.5)
        assert proc.poll() is None
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=20)
    finally:
        proc.kill()
    reader.join(5)
    stderr = "".join(lines)
    assert proc.returncode == 130, stderr
    assert time.monotonic() - t0 < 5.0
    assert "interrupted by the user at t = 1 s" in stderr, stderr
    # the header and the rows t = 0 .. 1 s (a tick's row is written before its step)
    # an interrupted run's rows keep the partial name (orchestration/files.py)
    assert len((out / "crash_5_process.csv.partial").read_text().splitlines()) == 12


def test_a_sweep_with_isolate_records_a_crashing_run_as_failed_and_goes_on(tmp_path, crash_fmu):
    from orchestration.sweep import run_sweep

    _crash_loop(tmp_path, crash_fmu, 0, "none")        # crash_0_none.toml: the crash model, in-process
    sweep = tmp_path / "sweep.toml"
    sweep.write_text("""
[sweep]
scenario = "crash_0_none.toml"
[parameters]
bad.mode = { values = [1.0, 0.0, 6.0] }
[metrics]
y_final = { fn = "final", signal = "bad.y" }
""", encoding="utf-8")
    res = run_sweep(sweep, workers=1, out_dir=tmp_path / "sweep", progress=False, plots=False, isolate=True)
    status = [r["status"] for r in sorted(res.records, key=lambda r: r["run"])]
    assert status == ["failed", "ok", "failed"], [r["error"] for r in res.records]
    errors = [r["error"] for r in sorted(res.records, key=lambda r: r["run"])]
    assert "bad failed at t = 1 s: its helper process was killed by signal 11 (SIGSEGV) in fmi2DoStep" in errors[0]
    assert "bad failed at t = 1 s: the crash model fails on purpose at t = 1" in errors[2]
    assert [r["metrics"]["y_final"] for r in res.records if r["status"] == "ok"] == [pytest.approx(2.0)]


# ---- FMI 3, typed values, Strings, an FMU's request to end the run -------------------------------
REFMUS = Path(__file__).resolve().parents[1] / "data" / "refmus"


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_typed_values_and_strings_along_isolated_reference_fmus_are_the_in_process_ones(tmp_path, version):
    import shutil

    shutil.copy(REFMUS / version / "Feedthrough.fmu", tmp_path / "ft.fmu")
    d = scenario({"a": {"fmu": "ft.fmu", "inputs": {"String_input": "héllo", "Int32_input": 7}},
                  "b": {"fmu": "ft.fmu", "isolation": "process"}, "c": "ft.fmu"},
                 [("a.String_output", "b.String_input"), ("b.String_output", "c.String_input"),
                  ("a.Int32_output", "b.Int32_input"), ("b.Int32_output", "c.Int32_input"),
                  ("a.Boolean_output", "b.Boolean_input"), ("b.Float64_continuous_output", "c.Float64_continuous_input")],
                 stop=0.3, step=0.1, output={"variables": ["c.String_output", "c.Int32_output", "b.Boolean_output",
                                                            "c.Float64_continuous_output"]})
    a = run_scenario(write(tmp_path, d))
    b = run_scenario(write(tmp_path, d), isolate="each")
    assert_identical(a, b)
    assert a.strings == b.strings and b.strings["c.String_output"] == [(0.0, "héllo")]
    assert b.signal("c.Int32_output")[-1] == 7


@pytest.mark.parametrize("loop", ["c", "python"])
def test_an_isolated_fmus_request_to_end_the_run_ends_it_as_in_process(fmus_built, tmp_path, monkeypatch, loop):
    import shutil

    monkeypatch.setenv("MARINE_FMU_LOOP", loop)
    shutil.copy(REFMUS / "fmi3" / "Stair.fmu", tmp_path / "Stair3.fmu")
    d = scenario({"s": "Stair3.fmu", "p1": {"fmu": "lag", "parameters": {"T": 0.5, "K": 1.0}},
                  "p2": {"fmu": "lag", "parameters": {"T": 0.3, "K": 2.0}}},
                 [("s.counter", "p1.u"), ("p1.y", "p2.u")], stop=10.0, step=0.2)
    a = run_scenario(write(tmp_path, d, "a.toml"))
    # the stopper and the last component isolated, the one between them in-process: the stopper's
    # request is learnt at the last one's wait, after p1 took its step, as in-process
    d["components"]["s"]["isolation"] = d["components"]["p2"]["isolation"] = "process"
    b = run_scenario(write(tmp_path, d, "b.toml"))
    assert a.ok and b.ok and b.terminated is not None
    assert (b.terminated.component, b.terminated.time) == (a.terminated.component, a.terminated.time) == ("s", 8.8)
    assert_identical(a, b)
    assert b.time[-1] == pytest.approx(9.0)
