"""How a run ends early: Ctrl-C (exit 130), ``--timeout`` (exit 1, also with an FMU stuck in doStep),
and a run far too long to record up front. Every case keeps the rows recorded so far.

The Ctrl-C and the stuck-FMU cases run the CLI in a child process (a signal, and a process that
ends itself, cannot be tested in-process).
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from orchestration import check_scenario, run_scenario
from orchestration.errors import EXIT_FAIL, EXIT_INTERRUPTED, RunInterrupted, RunTimeout
from orchestration.master.recorder import FIRST_ROWS, Recorder, read_csv
from tests.core.helpers import budget_to_reach, lag_step, write

pytestmark = pytest.mark.fmu
PROJECT = Path(__file__).resolve().parents[2]
LONG = 1.0e5        # s of simulated time at 1 ms: 1e8 ticks, hours of wall time
WAIT_S = 120.0      # s a child may take to start, answer or end on a loaded machine


def _long_scenario(tmp_path: Path, **kw) -> Path:
    return write(tmp_path, lag_step(stop=LONG, step=0.001, **kw))


def _child(args: list[str]) -> subprocess.Popen:
    # SIGINT at its default in the child: a test runner may start us with it ignored.
    return subprocess.Popen([sys.executable, "-m", "orchestration", *args], cwd=PROJECT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _wait_for_rows(csv: Path, proc: subprocess.Popen) -> None:
    """Until the child has flushed result rows (so it is inside the loop)."""
    t_end = time.monotonic() + WAIT_S
    while time.monotonic() < t_end:
        if proc.poll() is not None:
            pytest.fail(f"the run ended before it was interrupted: {proc.communicate()}")
        if csv.is_file() and csv.stat().st_size > 0 and len(csv.read_text().splitlines()) > 1:
            return
        time.sleep(0.1)
    proc.kill()
    pytest.fail("no result rows within the wait")


@pytest.mark.parametrize("no_fmi", [False, True], ids=["fmu", "no-fmi"])
def test_ctrl_c_reports_an_interruption_keeps_the_rows_and_exits_130(fmus_built, tmp_path, no_fmi):
    """Issue 15: in FMU mode the KeyboardInterrupt landed inside an FMU's embedded Python and was
    reported as that component's failure."""
    scen, out = _long_scenario(tmp_path), tmp_path / "out"
    proc = _child(["run", str(scen), "--out", str(out), "--no-plot", "-q"] + (["--no-fmi"] if no_fmi else []))
    _wait_for_rows(out / "scen.csv.partial", proc)
    proc.send_signal(signal.SIGINT)
    _stdout, err = proc.communicate(timeout=WAIT_S)
    assert proc.returncode == EXIT_INTERRUPTED == 130, err
    assert "error: interrupted by the user at t = " in err
    assert "KeyboardInterrupt" not in err and "failed" not in err and "Traceback" not in err
    assert "are on disk" in err and "scen.csv.partial" in err
    assert not (out / "scen.csv").exists()          # a file of that name is a whole run (issue 29)
    cols, data = read_csv(out / "scen.csv.partial")
    assert cols[0] == "time [s]" and data.shape[0] > 1
    info = json.loads((out / "run.json").read_text())
    assert not info["ok"] and info["error"]["message"] == "interrupted by the user"
    assert info["error"]["time"] >= data[-1, 0]


def test_ctrl_c_in_the_api_gives_a_run_interrupted_error_at_a_tick(fmus_built, tmp_path):
    """The signal handler only sets a flag; the loop stops at the next chunk boundary."""
    from orchestration.master.observers import Observer

    class CtrlCAfterRows(Observer):
        interval = 1

        def on_record(self, tick, t, values):
            if tick == 3000:
                os.kill(os.getpid(), signal.SIGINT)

    from orchestration.master.execution import execute

    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        pytest.skip("this test process does not have Python's default SIGINT handler")
    st = check_scenario(_long_scenario(tmp_path))
    res = execute(st, observers=[CtrlCAfterRows()], timeout=WAIT_S)   # the budget: never hours, whatever happens
    assert isinstance(res.error, RunInterrupted) and str(res.error).startswith("interrupted by the user at t = ")
    assert res.steps >= 3000 and res.table.shape[0] == res.steps      # every tick recorded up to the stop
    assert res.error.time == pytest.approx(res.steps * 0.001)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler   # the handler is put back


def test_timeout_stops_a_long_run_at_a_chunk_boundary_keeping_its_rows(fmus_built, tmp_path):
    out = tmp_path / "out"
    t0 = time.perf_counter()
    res = run_scenario(_long_scenario(tmp_path), out_dir=out, timeout=1.0)
    wall = time.perf_counter() - t0
    assert isinstance(res.error, RunTimeout) and not res.error.stuck
    assert "timed out at t = " in str(res.error) and "wall-clock budget of 1 s (--timeout)" in str(res.error)
    assert wall < 1.0 + WAIT_S / 4
    assert res.csv_path == out / "scen.csv.partial" and res.npz_path == out / "scen.npz.partial"
    _cols, data = read_csv(out / "scen.csv.partial")
    assert data.shape[0] == res.table.shape[0] > 0 and np.array_equal(data, res.table)


def test_a_run_is_never_recorded_into_a_table_sized_for_the_whole_run(fmus_built, tmp_path):
    """Issue 15: ``stop = 1e12`` died in the recorder allocating every row up front. The table
    starts at FIRST_ROWS rows and doubles as rows come."""
    from orchestration.master.execution import execute

    st = check_scenario(_long_scenario(tmp_path))
    rec = Recorder(st.column_names(), None, st.scenario.output_interval)
    assert rec._rows.shape[0] == FIRST_ROWS
    res = execute(st, timeout=0.5, observers=[rec])
    assert isinstance(res.error, RunTimeout) and rec.n == res.table.shape[0]
    assert rec._rows.shape[0] <= max(FIRST_ROWS, 2 * rec.n)          # 1e8 ticks asked, rows as recorded


def test_timeout_is_a_positive_number_of_seconds(fmus_built):
    from orchestration.errors import UsageError

    for bad in (0, -1.0, float("nan"), float("inf")):
        with pytest.raises(UsageError, match="--timeout: expected a positive number of seconds"):
            run_scenario(PROJECT / "scenarios/demo/lag_loop.toml", stop=0.01, timeout=bad)


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc to build the C test FMU")
def test_timeout_ends_a_run_stuck_inside_a_native_do_step(fmus_built, tmp_path):
    """A doStep that never returns reaches no chunk boundary: the watchdog flushes the rows and
    ends the process with exit 1 and the reason."""
    from tests.exchange.cfmu import build_hanging_lag

    build_hanging_lag(tmp_path)
    # It hangs in the doStep from t = 0.501 s (the first step starting at or after 0.5005 s), after
    # that tick's row is recorded.
    scen, out = write(tmp_path, lag_step(stop=10.0, step=0.001, fmu="lag_hang.fmu", t_hang=0.5005)), tmp_path / "out"
    budget = budget_to_reach(scen, 0.5, tmp_path / "probe", 6)   # room to reach the hang on a loaded machine
    proc = _child(["run", str(scen), "--out", str(out), "--no-plot", "-q", "--timeout", str(budget)])
    _stdout, err = proc.communicate(timeout=WAIT_S)
    assert proc.returncode == EXIT_FAIL, err
    assert "error: timed out at t = 0.501 s" in err and "plant in fmi2DoStep did not return" in err, err
    assert "results up to t = 0.501 s are on disk" in err and "Traceback" not in err
    _cols, data = read_csv(out / "scen.csv.partial")
    assert data.shape[0] == 502 and data[-1, 0] == pytest.approx(0.501)   # every tick before the hang


def test_the_installed_command_ends_through_exit_process(monkeypatch, capsys):
    # pyproject's script once pointed at cli.main, which the wrapper ends with sys.exit: a run
    # that loaded PythonFMU libraries could then abort in their destructors at exit (exit 134)
    from orchestration import cli, toml_read
    from orchestration.fmi import loader
    from orchestration.paths import PROJECT

    scripts = toml_read.loads((PROJECT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts["marine-fmu"] == "orchestration.cli:script"
    ended = []
    monkeypatch.setattr(loader, "exit_process", lambda code, force=False: ended.append(code))
    monkeypatch.setattr(sys, "argv", ["marine-fmu"])      # no command: usage, exit 2
    assert cli.script() == 2
    assert ended == [2]
    assert "usage" in capsys.readouterr().out.lower()
