"""Crash-proof runs (issue 24): a native FMU that crashes, exits or hangs is a named error, never a
silent death, and every row up to it stays on disk.

Each case runs the command line (``python -m orchestration run``, supervised: the run in a child
process, orchestration/supervise.py) on an FMU of the catalogue in ``bad_fmus.py``, built with gcc,
and checks the exit code, the one line that names the component, the FMI function, the time and
the signal or exit code, and the rows in the CSV against that line.
"""
from __future__ import annotations

import json
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from orchestration.errors import EXIT_FAIL, EXIT_INTERRUPTED, EXIT_TERMINATED
from orchestration.master.recorder import read_csv
from tests.core.helpers import budget_to_reach, scenario, write

from .bad_fmus import build_bad_cs, build_python_hang

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc to build the C test FMUs")
PROJECT = Path(__file__).resolve().parents[2]
WAIT_S = 120.0        # s a child may take to start, answer or end on a loaded machine
ROWS = re.compile(r"results up to t = ([0-9.e+-]+) s are on disk")


def _scenario(d: Path, fault: str, stop: float = 2.0, step: float = 0.001, t_bad: float = 0.5) -> Path:
    build_bad_cs(d, fault)
    data = scenario({"plant": {"fmu": f"bad_{fault}.fmu", "parameters": {"T": 0.5, "t_bad": t_bad},
                               "inputs": {"u": 1.0}}},
                    stop=stop, step=step, output={"interval": 1})
    return write(d, data, f"{fault}.toml")


def _start(scen: Path, out: Path, *extra: str) -> subprocess.Popen:
    # SIGINT at its default in the child: a test runner may start us with it ignored.
    return subprocess.Popen([sys.executable, "-m", "orchestration", "run", str(scen), "--out", str(out), "--no-plot",
                             "-q", *extra], cwd=PROJECT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _end(proc: subprocess.Popen) -> str:
    """The child's stderr once it has ended; a child that does not end within WAIT_S is killed
    (and the test fails), never left running."""
    try:
        return proc.communicate(timeout=WAIT_S)[1]
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail(f"the command did not end within {WAIT_S:g} s")


def _wait_for_rows(csv: Path, proc: subprocess.Popen, after: float = 0.0) -> None:
    """Until the child has flushed result rows later than ``after`` (so it is inside the loop)."""
    t_end = time.monotonic() + WAIT_S
    while time.monotonic() < t_end:
        if proc.poll() is not None:
            pytest.fail(f"the run ended before it was interrupted: {proc.communicate()}")
        if csv.is_file():
            lines = csv.read_text().splitlines()
            if len(lines) > 1 and lines[-1].count(",") and float(lines[-1].split(",")[0]) > after:
                return
        time.sleep(0.05)
    proc.kill()
    pytest.fail("no result rows within the wait")


def _last_row(csv: Path) -> float:
    _cols, data = read_csv(csv)
    return float(data[-1, 0])


@pytest.mark.parametrize("fault, call, end", [
    ("segv_step", "fmi2DoStep", r"signal 11, SIGSEGV"),
    ("exit0_step", "fmi2DoStep", r"exit code 0, before the run reached its stop time"),
    ("abort_free", "fmi2FreeInstance", r"signal 6, SIGABRT"),
])
def test_a_crash_or_exit_inside_an_fmu_is_exit_1_naming_the_component_call_time_and_rows(tmp_path, fault, call,
                                                                                          end):
    """Before: signal 11 without a message; exit code 0 with a header-only CSV (success reported,
    the data lost); signal 6."""
    scen, out = _scenario(tmp_path, fault), tmp_path / "out"
    proc = _start(scen, out)
    err = _end(proc)
    assert proc.returncode == EXIT_FAIL, err
    lines = [ln for ln in err.splitlines() if ln.startswith("error:")]
    assert len(lines) == 1, err
    t_crash = "2" if fault == "abort_free" else "0.5"
    verb = "crashed in" if "signal" in end else "ended the process in"
    assert re.match(rf"error: plant {verb} {call} at t = {t_crash} s \({end}\); results up to t = [0-9.]+ s are "
                    rf"on disk: .*{fault}\.csv\.partial$", lines[0]), lines[0]
    assert "Traceback" not in err
    shown = float(ROWS.search(lines[0]).group(1))
    csv = out / f"{fault}.csv.partial"
    assert _last_row(csv) == pytest.approx(shown)          # the line tells the truth about the file
    # every row up to the last completed step: the tick of the crash's row (taken before its
    # doStep), from the chunk the C loop was in too; every row of a complete run when the crash is
    # in fmi2FreeInstance
    assert shown == (2.0 if fault == "abort_free" else 0.5)
    _cols, data = read_csv(csv)
    assert np.array_equal(data[:, 0], np.arange(data.shape[0]) * 0.001)     # no row lost or doubled
    info = json.loads((out / "run.json").read_text())
    assert not info["ok"] and info["error"]["component"] == "plant" and info["error"]["call"] == call
    assert info["error"]["time"] == pytest.approx(float(t_crash)) and info["last_row_time"] == pytest.approx(shown)


def test_exit_in_fmi2_instantiate_is_exit_1_before_the_first_row(tmp_path):
    """Before: exit code 3 and no message."""
    scen, out = _scenario(tmp_path, "exit3_instantiate"), tmp_path / "out"
    proc = _start(scen, out)
    err = _end(proc)
    assert proc.returncode == EXIT_FAIL, err
    assert re.search(r"^error: plant ended the process in fmi2Instantiate at t = 0 s \(exit code 3\); it ended "
                     r"before the first result row \(.*exit3_instantiate\.csv\.partial holds the header only\)$", err, re.M), err


@pytest.mark.parametrize("loop", ["c", "python"])
@pytest.mark.parametrize("sig, code, text", [(signal.SIGINT, EXIT_INTERRUPTED, "interrupted by the user"),
                                             (signal.SIGTERM, EXIT_TERMINATED, "terminated by SIGTERM")])
def test_a_signal_to_a_run_whose_fmu_turned_slow_is_answered_at_once_with_its_rows(tmp_path, monkeypatch, loop,
                                                                                   sig, code, text):
    """An FMU fast for 20 s of simulated time (the chunks grow to thousands of ticks), then 20 ms
    per step. Before: Ctrl-C waited for the chunk sized for fast steps (minutes), and SIGTERM
    killed the process (signal 15, no message)."""
    monkeypatch.setenv("MARINE_FMU_LOOP", loop)
    scen, out = _scenario(tmp_path, "slow_step", stop=1000.0, t_bad=20.0), tmp_path / "out"
    proc = _start(scen, out)
    _wait_for_rows(out / "slow_step.csv.partial", proc, after=20.0)
    time.sleep(0.3)
    sent = time.monotonic()
    proc.send_signal(sig)
    err = _end(proc)
    answered = time.monotonic() - sent
    assert proc.returncode == code, err
    assert f"error: {text} at t = " in err and "Traceback" not in err and "KeyboardInterrupt" not in err
    assert answered < 2.0, f"{answered:.2f} s from the signal to the end"   # a chunk is <= 0.1 s of wall time
    assert _last_row(out / "slow_step.csv.partial") == pytest.approx(float(ROWS.search(err).group(1)))
    assert not json.loads((out / "run.json").read_text())["ok"]


def test_timeout_ends_a_hung_do_step_within_a_second_naming_it_at_the_last_row(tmp_path):
    """Before: ``--timeout 5`` ended after 7.7 s, named no component, and its time disagreed with
    the last row."""
    scen, out = _scenario(tmp_path, "hang_step", stop=10.0), tmp_path / "out"
    budget = budget_to_reach(scen, 0.45, tmp_path / "probe", 6)   # counted from the command's start: room to load
    started = time.monotonic()
    proc = _start(scen, out, "--timeout", str(budget))
    err = _end(proc)
    wall = time.monotonic() - started
    assert proc.returncode == EXIT_FAIL, err
    assert re.search(rf"error: timed out at t = 0\.5 s: the run exceeded its wall-clock budget of {budget} s "
                     r"\(--timeout\); plant in fmi2DoStep did not return", err), err
    assert "results up to t = 0.5 s are on disk" in err
    assert _last_row(out / "hang_step.csv.partial") == 0.5          # the time of the message is the last row's
    assert wall < budget + 1.0, f"{wall:.2f} s for a {budget} s budget"


def _stderr_lines(proc: subprocess.Popen) -> tuple[list[str], threading.Thread]:
    """The child's stderr lines as they come (read by a thread, joined by the caller)."""
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stderr), daemon=True)
    reader.start()
    return lines, reader


def _wait_for_line(lines: list[str], proc: subprocess.Popen, text: str) -> None:
    """Until the child has written a line holding ``text`` (a hanging FMU says where it hangs)."""
    t_end = time.monotonic() + WAIT_S
    while not any(text in x for x in lines):
        if proc.poll() is not None or time.monotonic() > t_end:
            proc.kill()
            pytest.fail(f"the child did not write {text!r}: {''.join(lines)}")
        time.sleep(0.05)


def _two_ctrl_c(proc: subprocess.Popen, lines: list[str], reader: threading.Thread) -> tuple[str, float]:
    """Ctrl-C, then Ctrl-C again once the first was taken (a second signal sent before the
    supervisor's handler ran merges with the first: on a loaded machine a fixed pause between the
    two was not always enough); (stderr, seconds from the second to the end)."""
    from .test_isolation import wait_signal_handled

    proc.send_signal(signal.SIGINT)
    wait_signal_handled(proc.pid, signal.SIGINT, WAIT_S)
    time.sleep(0.5)
    assert proc.poll() is None                               # the first one waits for a chunk boundary
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=WAIT_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail(f"the command did not end within {WAIT_S:g} s of the second Ctrl-C")
    answered = time.monotonic() - sent
    reader.join(WAIT_S)
    return "".join(lines), answered


def test_a_second_ctrl_c_ends_a_hung_native_do_step_keeping_its_rows(tmp_path):
    """Before: two Ctrl-C could not stop a native hang."""
    scen, out = _scenario(tmp_path, "hang_step", stop=10.0), tmp_path / "out"
    proc = _start(scen, out)
    lines, reader = _stderr_lines(proc)
    _wait_for_line(lines, proc, "fmi2DoStep hangs from t = 0.5")
    err, _answered = _two_ctrl_c(proc, lines, reader)
    assert proc.returncode == EXIT_INTERRUPTED, err
    assert ("error: interrupted by the user at t = 0.5 s (plant in fmi2DoStep did not return; the run was ended "
            "there)") in err, err
    assert _last_row(out / "hang_step.csv.partial") == 0.5


@pytest.mark.parametrize("how", ["ctrl-c", "timeout"])
def test_a_python_fmu_whose_do_step_loops_for_ever_can_still_be_stopped(fmus_built, tmp_path, how):
    """Before: a PythonFMU block looping in do_step ignored Ctrl-C (no exit 20 s after SIGINT)."""
    build_python_hang(tmp_path)
    data = scenario({"src": {"fmu": "step", "parameters": {"t_step": 0.0, "y0": 0.0, "y1": 1.0}},
                     "p": {"fmu": "py_hang.fmu", "parameters": {"t_hang": 0.5}}}, [("src.y", "p.u")],
                    stop=5.0, step=0.001, output={"interval": 1})
    scen, out = write(tmp_path, data, "py_hang.toml"), tmp_path / "out"
    budget = budget_to_reach(scen, 0.45, tmp_path / "probe", 10) if how == "timeout" else 0
    started = time.monotonic()
    proc = _start(scen, out, *(["--timeout", str(budget)] if how == "timeout" else []))
    if how == "ctrl-c":
        lines, reader = _stderr_lines(proc)
        _wait_for_line(lines, proc, "do_step hangs from t = 0.5")
        err, answered = _two_ctrl_c(proc, lines, reader)
    else:
        err = _end(proc)
    if how == "ctrl-c":
        assert proc.returncode == EXIT_INTERRUPTED, err
        assert "error: interrupted by the user at t = 0.5 s (p in fmi2DoStep did not return" in err, err
        assert answered < 5.0
    else:
        assert proc.returncode == EXIT_FAIL, err
        assert "error: timed out at t = 0.5 s" in err and "p in fmi2DoStep did not return" in err, err
        assert time.monotonic() - started < budget + 1.5   # the PythonFMU's interpreter competes for the GIL
    assert _last_row(out / "py_hang.csv.partial") == 0.5


def test_the_supervisor_names_what_it_killed(tmp_path, capsys):
    """The parent's own verdicts, where the child could not give one: killed after a second signal
    or past the time budget's backstop; a signal of its own; a crash in the master's code."""
    from orchestration import runstatus, supervise

    csv = tmp_path / "scen.csv"
    csv.write_text("time [s],plant.y\n0,0\n0.001,0.5\n0.002,0.7")      # a half-written last row
    rec = runstatus.RunStatus()
    rec.note(csv=str(csv))
    rec.at("plant", "fmi2DoStep", 0.002)
    killed = 9        # a wait status: killed by SIGKILL
    assert supervise._verdict(killed, rec, [signal.SIGINT, signal.SIGINT], "signal") == EXIT_INTERRUPTED
    err = capsys.readouterr().err
    assert err == ("error: interrupted by the user at t = 0.002 s: plant in fmi2DoStep did not return after a "
                   f"second signal and the process was killed; results up to t = 0.001 s are on disk: {csv}\n")
    assert csv.read_text().endswith("0.001,0.5\n")                       # the half row is cut off
    assert supervise._verdict(killed, rec, [], "timeout") == EXIT_FAIL
    assert "timed out at t = 0.002 s: the run exceeded its wall-clock budget (--timeout); plant in fmi2DoStep " \
           "did not return and the process was killed" in capsys.readouterr().err
    assert supervise._verdict(signal.SIGTERM, rec, [signal.SIGTERM], None) == EXIT_TERMINATED
    assert "error: terminated by SIGTERM at t = 0.002 s (plant in fmi2DoStep)" in capsys.readouterr().err
    rec.at(runstatus.MASTER, "", 0.001)
    assert supervise._verdict(signal.SIGSEGV, rec, [], None) == EXIT_FAIL
    assert "error: the run crashed in the master at t = 0.001 s (signal 11, SIGSEGV)" in capsys.readouterr().err
    rec.set_verdict(2)
    assert supervise._verdict(signal.SIGSEGV, rec, [], None) == 2   # a verdict stands
    assert capsys.readouterr().err == ""


def test_the_supervisor_appends_the_rows_of_the_chunk_the_process_died_in(tmp_path):
    """The C loop writes a chunk's rows into memory shared with the supervisor; after a death the
    rows that follow the file's last row are appended as the recorder writes them, and only those
    (no gap, no row twice)."""
    import mmap

    from orchestration import runstatus, supervise

    csv = tmp_path / "scen.csv"
    csv.write_text("time [s],plant.y\n0,0\n0.001,0.5\n", encoding="utf-8")
    rec = runstatus.RunStatus(rows=mmap.mmap(-1, 1 << 16))
    rec.note(csv=str(csv))
    rec.recording(1, 0.0, 0.001)
    rows = rec.rows_array(4, 2)
    rows[:3] = [[0.001, 0.5], [0.002, 0.7], [0.003, 1.0 / 3.0]]    # the chunk from tick 1
    rec.chunk(1, 1, True)
    rec.progress()[0] = 3
    assert supervise._rows_on_disk(str(csv), rec)[0] == 0.003
    assert csv.read_text().splitlines()[1:] == ["0,0", "0.001,0.5", "0.002,0.69999999999999996",
                                                "0.0030000000000000001,0.33333333333333331"]
    rec.chunk(5, 1, True)                   # a chunk that does not follow the file's last row
    assert supervise._rows_on_disk(str(csv), rec)[0] == 0.003
