"""``--isolate``: the whole run - every FMU and the tick loop - in one helper process
(orchestration/master/grouped.py, grouped_helper.py).

What is checked here:

* results are bit-identical to the in-process run (the demo loop, a multirate loop with a delayed
  edge in Gauss-Seidel and Jacobi, the native 3-FMU loop, AUV Case 1 shortened, typed values and
  Strings, an FMU's request to end the run; the C loop and the Python loop), with no helper per
  component and fewer exchanges than ticks (one per chunk);
* the crafted C FMU of tests/exchange/test_isolation.py that segfaults, calls ``exit(3)`` or
  ``exit(0)`` in ``fmi2DoStep``, aborts in ``fmi2FreeInstance`` or hangs: a SimulationError naming
  the component, the FMI call and the time, every row up to the failing step kept, in memory and
  on disk, and this process (a notebook's, a sweep's) going on;
* the command line: ``run --isolate`` of a crashing FMU exits 1 with the named error; a second
  Ctrl-C ends a run whose FMU hangs in the helper; ``--profile`` falls back to a helper per
  component.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from orchestration import check_scenario, run_scenario
from orchestration.errors import StuckCall
from orchestration.fmi.channel import unavailable
from orchestration.master.execution import Execution, horizon

from tests.core.helpers import api_budget_to_reach, scenario, write
from tests.exchange.test_isolation import (AUV, C_DIR, CRASH_XML, DEMO, PROJECT, REFMUS, _crash_loop, _native_loop,
                                           assert_identical, wait_signal_handled)
from tests.exchange.cfmu import build_c_fmu

pytestmark = [pytest.mark.fmu, pytest.mark.skipif(unavailable() is not None, reason=str(unavailable()))]
WHAT = r"\(--isolate: every FMU of the run in one helper process; pid \d+\)"


@pytest.fixture
def crash_fmu(tmp_path) -> Path:
    return build_c_fmu(C_DIR / "isolate_crash.c", tmp_path, "isolate_crash", CRASH_XML)


def _grouped(path: Path, stop: float | None = None) -> Execution:
    """A run of ``path`` under --isolate, as the bench makes it (the Execution, to count)."""
    st = check_scenario(path, isolate=True)
    t_stop, n = horizon(st, stop)
    run = Execution(st, n, t_stop)
    end = run.run()
    assert end.error is None, end.error
    return run


@pytest.mark.parametrize("loop", ["c", "python"])
def test_the_demo_loop_under_isolate_is_bit_identical_in_one_helper(fmus_built, monkeypatch, loop):
    monkeypatch.setenv("MARINE_FMU_LOOP", loop)
    a = run_scenario(DEMO, stop=1.0)
    b = run_scenario(DEMO, stop=1.0, isolate=True)
    assert b.loop == loop and b.loop_callbacks == a.loop_callbacks
    assert_identical(a, b)
    run = _grouped(DEMO, 1.0)
    assert run.grouped is not None and run.adapters == []     # no helper per component, no FMU here
    assert 0 < run.grouped.round_trips < run.n_ticks          # one exchange per chunk, not per tick


@pytest.mark.parametrize("loop", ["c", "python"])
def test_multirate_jacobi_and_a_delayed_edge_under_isolate_are_bit_identical(fmus_built, monkeypatch, tmp_path,
                                                                             loop):
    monkeypatch.setenv("MARINE_FMU_LOOP", loop)
    for algorithm in ("gauss-seidel", "jacobi"):
        d = scenario({"src": {"fmu": "step", "parameters": {"t_step": 0.3, "y0": 0.0, "y1": 1.0}},
                      "plant": {"fmu": "lag", "step_multiple": 7, "parameters": {"T": 0.2, "K": 2.0}},
                      "err": {"fmu": "sum", "parameters": {"k1": 1.0, "k2": -1.0}, "isolation": "process"}},
                     [("src.y", "err.u1"), ("plant.y", "err.u2", {"delay": 1, "initial": 0.5}), ("err.y", "plant.u")],
                     stop=1.0, step=0.01, output={"interval": 3}, algorithm=algorithm)
        path = write(tmp_path, d, f"multirate_{algorithm}.toml")
        a = run_scenario(path)
        assert_identical(a, run_scenario(path, isolate=True))


def test_the_native_loop_and_auv_under_isolate_are_bit_identical(fmus_built, tmp_path):
    path = _native_loop(tmp_path)
    assert_identical(run_scenario(path), run_scenario(path, isolate=True))
    assert_identical(run_scenario(AUV, stop=0.3), run_scenario(AUV, stop=0.3, isolate=True))


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_typed_values_strings_and_logs_under_isolate_are_the_in_process_ones(tmp_path, version):
    import shutil

    shutil.copy(REFMUS / version / "Feedthrough.fmu", tmp_path / "ft.fmu")
    d = scenario({"a": {"fmu": "ft.fmu", "inputs": {"String_input": "héllo", "Int32_input": 7}}, "b": "ft.fmu"},
                 [("a.String_output", "b.String_input"), ("a.Int32_output", "b.Int32_input"),
                  ("a.Float64_continuous_output", "b.Float64_continuous_input")],
                 stop=0.3, step=0.1, output={"variables": ["b.String_output", "b.Int32_output",
                                                            "b.Float64_continuous_output"]})
    a = run_scenario(write(tmp_path, d))
    b = run_scenario(write(tmp_path, d), isolate=True)
    assert_identical(a, b)
    assert a.strings == b.strings and b.strings["b.String_output"] == [(0.0, "héllo")]
    assert a.log == b.log


@pytest.mark.parametrize("loop", ["c", "python"])
def test_an_fmus_request_to_end_the_run_under_isolate_ends_it_as_in_process(fmus_built, tmp_path, monkeypatch,
                                                                            loop):
    import shutil

    monkeypatch.setenv("MARINE_FMU_LOOP", loop)
    shutil.copy(REFMUS / "fmi3" / "Stair.fmu", tmp_path / "Stair3.fmu")
    d = scenario({"s": "Stair3.fmu", "p1": {"fmu": "lag", "parameters": {"T": 0.5, "K": 1.0}}},
                 [("s.counter", "p1.u")], stop=10.0, step=0.2)
    a = run_scenario(write(tmp_path, d))
    b = run_scenario(write(tmp_path, d), isolate=True)
    assert a.ok and b.ok and b.terminated is not None
    assert (b.terminated.component, b.terminated.time, b.terminated.message) == \
        (a.terminated.component, a.terminated.time, a.terminated.message) == ("s", 8.8, a.terminated.message)
    assert_identical(a, b)


# ---- crashes -------------------------------------------------------------------------------------
@pytest.mark.parametrize("loop", ["c", "python"])
@pytest.mark.parametrize("mode, how", [(1, r"was killed by signal 11 \(SIGSEGV\)"), (2, "exited with code 3"),
                                       (3, "exited with code 0")])
def test_a_crash_in_the_helper_of_the_run_is_a_named_error_with_every_row(tmp_path, crash_fmu, monkeypatch, loop,
                                                                          mode, how):
    monkeypatch.setenv("MARINE_FMU_LOOP", loop)
    res = run_scenario(_crash_loop(tmp_path, crash_fmu, mode, "none"), out_dir=tmp_path / "out", isolate=True)
    assert not res.ok
    assert res.error.component == "bad" and res.error.time == 1.0
    with pytest.raises(type(res.error), match=rf"^bad failed at t = 1 s: its helper process {how} in fmi2DoStep "
                                              rf"{WHAT}$"):
        raise res.error
    # every row up to the failing step (a tick's row is taken before its step), in memory and on
    # disk, though the helper died inside the C loop's chunk; the integrator's y = t
    assert len(res.time) == 11 and res.time[-1] == 1.0
    assert np.allclose(res.signal("bad.y"), np.arange(11) * 0.1, rtol=0, atol=1e-12)
    assert len(res.csv_path.read_text().splitlines()) == 12
    ok = run_scenario(_crash_loop(tmp_path, crash_fmu, 0, "none"), isolate=True)    # this process goes on
    assert ok.ok and ok.time[-1] == 2.0


def test_an_abort_in_free_instance_under_isolate_fails_the_run_after_every_row(tmp_path, crash_fmu):
    res = run_scenario(_crash_loop(tmp_path, crash_fmu, 4, "none"), isolate=True)
    assert not res.ok and res.time[-1] == 2.0 and len(res.time) == 21
    with pytest.raises(type(res.error), match=rf"^bad failed at t = 2 s: its helper process was killed by signal 6 "
                                              rf"\(SIGABRT\) in fmi2FreeInstance {WHAT}$"):
        raise res.error


def test_an_fmu_error_under_isolate_is_the_in_process_error(tmp_path, crash_fmu):
    a = run_scenario(_crash_loop(tmp_path, crash_fmu, 6, "none"))
    b = run_scenario(_crash_loop(tmp_path, crash_fmu, 6, "none"), isolate=True)
    assert not a.ok and not b.ok
    assert str(a.error) == str(b.error) == "bad failed at t = 1 s: the crash model fails on purpose at t = 1"
    assert np.array_equal(a.table, b.table)


def test_a_hang_under_isolate_ends_at_the_timeout_naming_the_call(tmp_path, crash_fmu):
    path = _crash_loop(tmp_path, crash_fmu, 5, "none")
    budget = api_budget_to_reach(path, 0.9, 3, isolate=True)   # room to reach the hang at t = 1 s when loaded
    res = run_scenario(path, timeout=budget, isolate=True)
    assert isinstance(res.error, StuckCall)
    with pytest.raises(StuckCall, match=r"^bad failed at t = 1 s: fmi2DoStep had not returned when the wall-clock "
                                        rf"budget of {budget} s ran out \(--timeout\); its helper process was killed$"):
        raise res.error
    assert res.time[-1] == res.error.time == 1.0


def test_profile_under_isolate_takes_a_helper_per_component(fmus_built):
    a = run_scenario(DEMO, stop=0.5)
    b = run_scenario(DEMO, stop=0.5, isolate=True, profile=True)
    assert_identical(a, b)
    assert b.profile      # timed in this process: every FMU in a helper of its own


# ---- the command line ----------------------------------------------------------------------------
def _cli(*args: str) -> subprocess.Popen:
    # SIGINT at its default in the child: a test runner may start us with it ignored.
    return subprocess.Popen([sys.executable, "-m", "orchestration", *args], cwd=PROJECT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": str(PROJECT)},
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def test_run_isolate_of_a_crashing_fmu_exits_1_naming_it(tmp_path, crash_fmu):
    out = tmp_path / "out"
    proc = _cli("run", str(_crash_loop(tmp_path, crash_fmu, 1, "none")), "--isolate", "--out", str(out), "-q",
                "--no-plot")
    _out, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, err
    assert "error: bad failed at t = 1 s: its helper process was killed by signal 11 (SIGSEGV) in fmi2DoStep" in err
    assert "Traceback" not in err
    assert len((out / "crash_1_none.csv.partial").read_text().splitlines()) == 12


def test_a_second_ctrl_c_ends_a_run_hung_in_the_helper_of_the_run(tmp_path, crash_fmu):
    out = tmp_path / "out"
    proc = _cli("run", str(_crash_loop(tmp_path, crash_fmu, 5, "none")), "--isolate", "--out", str(out), "-q",
                "--no-plot")
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stderr), daemon=True)
    reader.start()
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None and not any("hangs from t = 1" in x for x in lines):
            time.sleep(0.05)
        assert proc.poll() is None, lines
        proc.send_signal(signal.SIGINT)       # the first stops the run at the next chunk boundary: none comes
        wait_signal_handled(proc.pid, signal.SIGINT)
        time.sleep(0.5)
        assert proc.poll() is None
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
    finally:
        proc.kill()
    reader.join(5)
    stderr = "".join(lines)
    assert proc.returncode == 130, stderr
    assert "interrupted by the user at t = 1 s (bad in fmi2DoStep did not return" in stderr, stderr
    assert len((out / "crash_5_none.csv.partial").read_text().splitlines()) == 12


def test_an_fmus_request_to_end_the_run_in_the_helper_of_the_run_ends_it_as_in_process(tmp_path, crash_fmu):
    a = run_scenario(_crash_loop(tmp_path, crash_fmu, 7, "none"))
    b = run_scenario(_crash_loop(tmp_path, crash_fmu, 7, "none"), isolate=True)
    assert a.ok and b.ok and (b.terminated.component, b.terminated.time) == (a.terminated.component, 1.0)
    assert_identical(a, b)


def test_an_algebraic_loop_under_isolate_is_solved_as_in_process(fmus_built, tmp_path):
    from tests.exchange.test_loops import _sum_gain

    path = write(tmp_path, _sum_gain())
    a = run_scenario(path)
    b = run_scenario(path, isolate=True)
    assert_identical(a, b)
    assert b.coupling == a.coupling and b.coupling["algebraic_loops"]["solves"] == 102    # the helper's count
