"""Supervised runs (issue 24): the command line's ``run`` executes in a child process that its parent
watches, so that how a run ended is known even when native code inside an FMU kills its process.

The parent forks before anything is loaded and then only waits. The child runs the command as
ever, keeping its status record (:mod:`orchestration.runstatus`: which component, which FMI
function, which tick) in memory shared with the parent, and writes its verdict (its exit code)
there just before it exits. The recorder writes the rows at every chunk boundary of the loop (at
most ``CHUNK_MAX_S`` apart) and before the instances are released. So when the child ends
without a verdict - a segfault, ``abort()`` or ``exit()`` inside an FMU - the parent prints one
line naming the component, the FMI function, the simulation time, the signal or exit code and
where the rows are, writes ``run.json``, and exits 1: an ``exit(0)`` inside an FMU is a failure,
never a success.

Signals: the child runs in its own process group, so a Ctrl-C at the terminal reaches the parent
only, which forwards each first SIGINT or SIGTERM to the child once: the run ends at its next
chunk boundary, rows kept, exit 130 or 143. A second signal asks the child (through a pipe that a
thread of the child listens on) to save the rows of a run stuck inside an FMU call and exit; if
it has not within ``KILL_AFTER_S`` (an FMU holding the interpreter's lock), the parent kills it
and reports from the status record. ``--timeout``'s own watchdog works in the child; the parent
kills a child still alive ``BACKSTOP_S`` after the watchdog's deadline.

``MARINE_FMU_SUPERVISE=0`` runs in-process (a debugger, a profiler of the whole process); so do
the Python API and ``cli.main()`` called as a function (see docs/command-line.md).
"""
from __future__ import annotations

import json
import mmap
import os
import select
import signal
import sys
import threading
import time as _time
from pathlib import Path
from typing import Callable

from orchestration.errors import EXIT_FAIL
from orchestration.runstatus import MASTER, SIZE, VERDICT, RunStatus, StatusView, install, rescue

SUPERVISE_ENV = "MARINE_FMU_SUPERVISE"
#: Seconds a child has, after a second signal, to save its rows and exit before it is killed.
KILL_AFTER_S = 1.0
#: Seconds after the timeout watchdog's deadline (limit + grace) before the parent kills the child.
BACKSTOP_S = 0.4
#: Seconds more a child that has written its verdict gets to finish its exit.
EXITING_S = 2.0
POLL_S = 0.05
#: Bytes of the block the C loop writes each chunk's rows into (virtual memory: only the pages a
#: chunk's rows touch are ever allocated); a larger chunk's rows stay private.
ROWS_SIZE = 64 << 20
FORWARDED = (signal.SIGINT, signal.SIGTERM)


def wanted() -> bool:
    """Whether a command's run is supervised here (a platform with fork, not switched off)."""
    return hasattr(os, "fork") and os.environ.get(SUPERVISE_ENV, "1") != "0"


def supervise(work: Callable[[], int]) -> int:
    """``work()`` (the command; returns its exit code) in a supervised child; the exit code the
    parent decides on. In-process where :func:`wanted` says no."""
    if not wanted():
        return work()
    record = RunStatus(mmap.mmap(-1, SIZE), rows=mmap.mmap(-1, ROWS_SIZE))
    r, w = os.pipe()
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    parent = os.getpid()
    pid = os.fork()
    if pid == 0:   # the child: never returns into the parent's code
        code = EXIT_FAIL
        try:
            os.close(w)
            code = _child(record, r, work, parent)
        except BaseException:  # noqa: BLE001 - a bug: shown as an unsupervised command shows it
            import traceback

            traceback.print_exc()
        finally:
            _exit(record, code)
    os.close(r)
    try:
        return _parent(pid, record, w)
    finally:
        os.close(w)


# -- the child -------------------------------------------------------------------------------------
def _child(record: RunStatus, r: int, work: Callable[[], int], parent: int) -> int:
    if not _tostop():
        try:
            os.setpgid(0, 0)   # a Ctrl-C at the terminal reaches the parent, which forwards it once
        except OSError:
            pass
    _die_with_parent(parent)
    install(record)
    threading.Thread(target=_listen, args=(record, r), name="marine-fmu supervisor", daemon=True).start()
    return work()


def _tostop() -> bool:
    """Whether the terminal stops a background process that writes to it (``stty tostop``): the
    child then stays in the parent's process group (it gets a terminal's Ctrl-C directly as well as
    forwarded, which a supervised run's guard takes as one)."""
    try:
        import termios

        for stream in (sys.stderr, sys.stdout):
            if stream.isatty():
                return bool(termios.tcgetattr(stream.fileno())[3] & termios.TOSTOP)
    except (ImportError, OSError, ValueError):
        pass
    return False


def _exit(record: RunStatus, code: int) -> None:
    from orchestration.fmi.loader import exit_process

    record.set_verdict(code)
    exit_process(code, force=True)


def _die_with_parent(parent: int) -> None:
    """Linux: the child gets SIGKILL if the parent dies (kill -9 of the command)."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))   # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:         # it died before the request took effect
        os._exit(EXIT_FAIL)


def _listen(record: RunStatus, r: int) -> None:
    """The parent's second signal: save the rows of the run and end (runstatus.rescue)."""
    data = os.read(r, 1)
    if not data:
        return                         # the parent is gone (PR_SET_PDEATHSIG ends us)
    signum = data[0]
    if not rescue(signum):             # no run under way (loading, writing the results)
        print(f"error: {_signal_text(signum)} (a second time): the command was ended", file=sys.stderr)
        _exit(record, 128 + signum)


# -- the parent ------------------------------------------------------------------------------------
def _parent(pid: int, record: RunStatus, w: int) -> int:
    got: list[int] = []

    def handler(signum, frame):
        got.append(signum)
        try:
            if len(got) == 1:
                os.kill(pid, signum)
            elif len(got) == 2:
                os.write(w, bytes([got[0]]))
        except OSError:
            pass

    def suspend(signum, frame):   # Ctrl-Z: the child stops with the parent, and goes on with it
        for who in (pid, os.getpid()):
            try:
                os.kill(who, signal.SIGSTOP)
            except OSError:
                pass

    def resume(signum, frame):
        try:
            os.kill(pid, signal.SIGCONT)
        except OSError:
            pass

    previous = {s: signal.signal(s, handler) for s in FORWARDED
                if signal.getsignal(s) in (signal.default_int_handler, signal.SIG_DFL)}
    for s, h in ((signal.SIGTSTP, suspend), (signal.SIGCONT, resume)):
        if signal.getsignal(s) is signal.SIG_DFL:
            previous[s] = signal.signal(s, h)
    try:
        status, killed = _wait(pid, record, got)
    finally:
        for s, old in previous.items():
            signal.signal(s, old)
    return _verdict(status, record, got, killed)


def _wait(pid: int, record: RunStatus, got: list[int]) -> tuple[int, str | None]:
    """Wait for the child; kill it when a second signal or the time budget's backstop says so.
    (wait status, why it was killed or None)."""
    try:
        pidfd = os.pidfd_open(pid)
    except (AttributeError, OSError):
        pidfd = None
    kill_at, killed = None, None
    try:
        while True:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                return status, killed
            now = _time.monotonic()
            if len(got) >= 2 and kill_at is None:
                kill_at = now + KILL_AFTER_S
            deadline = record.deadline()
            if record.cells[VERDICT] > 0:       # it is ending as it chose: give it time to finish
                deadline = deadline and deadline + EXITING_S
            if killed is None and deadline and now > deadline + BACKSTOP_S:
                killed = "timeout"
            elif killed is None and kill_at is not None and now > kill_at:
                killed = "signal"
            if killed is not None:
                try:
                    os.kill(pid, signal.SIGKILL)
                except OSError:
                    pass
                _, status = os.waitpid(pid, 0)
                return status, killed
            if pidfd is not None:
                select.select([pidfd], [], [], POLL_S)
            else:
                _time.sleep(POLL_S / 5)
    finally:
        if pidfd is not None:
            os.close(pidfd)


def _signal_text(signum: int) -> str:
    return "interrupted by the user" if signum == signal.SIGINT else f"terminated by {signal.Signals(signum).name}"


def _name(signum: int) -> str:
    try:
        return signal.Signals(signum).name
    except ValueError:
        return "unknown signal"


def _verdict(status: int, record: RunStatus, got: list[int], killed: str | None) -> int:
    """The exit code of a run whose child ended with wait status ``status``; prints and records
    why when the child did not say so itself."""
    now = record.read()
    if now.verdict is not None:
        return now.verdict             # the child ended as it chose, and said why
    where = f"{now.component} in {now.call}" if now.component != MASTER and now.call else "the master"
    at = f"at t = {now.time:.6g} s"
    if killed == "timeout":
        head, code = (f"timed out {at}: the run exceeded its wall-clock budget (--timeout); {where} did not "
                      f"return and the process was killed"), EXIT_FAIL
    elif killed == "signal":
        head, code = (f"{_signal_text(got[0])} {at}: {where} did not return after a second signal and the "
                      f"process was killed"), 128 + got[0]
    elif os.WIFSIGNALED(status) and got and os.WTERMSIG(status) == got[0]:
        head, code = f"{_signal_text(got[0])} {at} ({where})", 128 + got[0]
    elif os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        verb = f"{now.component} crashed in {now.call}" if where != "the master" else "the run crashed in the master"
        head, code = f"{verb} {at} (signal {sig}, {_name(sig)})", EXIT_FAIL
    else:
        ex = os.WEXITSTATUS(status)
        verb = (f"{now.component} ended the process in {now.call}" if where != "the master"
                else "the run's process ended in the master")
        early = ", before the run reached its stop time" if ex == 0 else ""
        head, code = f"{verb} {at} (exit code {ex}{early})", EXIT_FAIL
    rows = _rows_on_disk(now.csv, record)
    print(f"error: {head}; {rows[1]}", file=sys.stderr)
    _write_run_json(now, head, rows[0], code, status)
    return code


def _rows_on_disk(csv: str | None, record: RunStatus) -> tuple[float | None, str]:
    """(time of the last complete row, how to say where the rows are). A half-written last line
    (the process died inside a write) is cut off; the rows the C loop had written in the chunk it
    died in are appended (where they follow the file's last row)."""
    if not csv:
        return None, "it ended before any result was written"
    path = Path(csv)
    try:
        with open(path, "rb+") as fh:
            fh.seek(0, os.SEEK_END)
            size = fh.tell()
            fh.seek(max(0, size - 65536))
            tail = fh.read()
            if tail and not tail.endswith(b"\n"):
                cut = tail.rfind(b"\n")
                fh.truncate(size - len(tail) + cut + 1 if cut >= 0 else 0)
                tail = tail[:cut + 1] if cut >= 0 else b""
            lines = tail.splitlines()
            t = _row_time(lines[-1] if lines else b"")
            more = _chunk_lines(record, t)
            if more:
                fh.seek(0, os.SEEK_END)
                fh.write(b"".join(more))
                t = _row_time(more[-1])
    except OSError:
        return None, f"no result file was written ({path})"
    if t is None:
        return None, f"it ended before the first result row ({path} holds the header only)"
    return t, f"results up to t = {t:g} s are on disk: {path}"


def _row_time(line: bytes) -> float | None:
    try:
        return float(line.split(b",")[0])
    except ValueError:
        return None


def _chunk_lines(record: RunStatus, t_last: float | None) -> list[bytes]:
    """The CSV lines of the C loop's rows of its last chunk that follow the file's last row at
    ``t_last`` without a gap, formatted as the recorder formats them (17 significant digits)."""
    ticks, rows, t0, h, interval = record.chunk_rows()
    kept = [(k, row) for k, row in zip(ticks, rows) if k % interval == 0 and (t_last is None or row[0] > t_last)]
    if not kept or h <= 0:
        return []
    expected = 0 if t_last is None else int(round((t_last - t0) / h)) + interval
    if kept[0][0] != expected:
        return []
    return [(",".join("%.17g" % v for v in row) + "\n").encode() for _k, row in kept]


def _write_run_json(now: StatusView, message: str, last_row: float | None, code: int, status: int) -> None:
    """run.json beside the rows, so it never describes an earlier run of the same folder."""
    if not now.csv:
        return
    path = Path(now.csv).with_name("run.json")
    info = {"ok": False, "csv": Path(now.csv).name, "last_row_time": last_row, "exit_code": code,
            "error": {"component": now.component, "time": now.time, "variable": None, "call": now.call,
                      "message": message},
            "ended": ({"signal": os.WTERMSIG(status)} if os.WIFSIGNALED(status)
                      else {"exit_code": os.WEXITSTATUS(status)}),
            "supervisor": "the run's process ended without its verdict (orchestration/supervise.py)"}
    tmp = path.with_name(".run.json.part")
    try:
        tmp.write_text(json.dumps(info, indent=2) + "\n", encoding="utf-8")
        os.replace(tmp, path)
    except OSError:
        pass
