"""Runner processes: each run of a sweep executes in a fresh Python subprocess that serves runs one
at a time over a pipe.

The runner (``python -m orchestration.sweep --runner``) is started from this checkout, loads its own
FMUs (FMU objects do not pickle) and is replaced after ``runs_per_process`` runs. Why a subprocess
rather than recycling Dask's own workers (worker lifetime, a restart plugin): it works unchanged on
any existing cluster (nothing to configure on it); an FMU that crashes its process (PythonFMU
defect A (docs/fmi-notes.md)) kills only the runner (the run is recorded as ``crashed`` and a new runner takes the next
one, while the Dask worker and its other tasks carry on); a hung run can be killed (``timeout``);
and the leak of PythonFMU's instantiations (docs/fmi-notes.md, defect C) is bounded by recycling. Every
thread that calls :func:`execute_run` (the serial driver, or each Dask worker thread) keeps its own
runner.

The runner keeps its status record (orchestration/runstatus.py: which component, which FMI call,
which tick) in a file of its temporary folder that the parent maps too, so a runner that dies
inside an FMU (a segfault, ``exit()``) or does not answer is reported with what it was doing.

The protocol: the runner writes one JSON line (``hello``: pid, host, code hash) when it is ready;
then for each JSON request line it answers one JSON line followed by ``nbytes`` of an NPZ holding
the run's table.
"""
from __future__ import annotations

import io
import json
import os
import select
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time as _time
from pathlib import Path
from typing import IO, Any

import numpy as np

from orchestration.errors import ScenarioError
from orchestration.paths import PROJECT
from orchestration.runstatus import MASTER, SIZE
from orchestration.sweep.key import code_hash
from orchestration.sweep.metrics import compute_metrics
from orchestration.sweep.spec import MetricSpec

#: Seconds a runner may take to start (import numpy, scipy, fmpy, the project) before it counts
#: as broken; generous because the machine may be loaded.
RUNNER_START_TIMEOUT = 120.0
#: Seconds a runner waits for its next run before it exits by itself.
RUNNER_IDLE_S = 600.0
#: The runner's status record, a file of SIZE bytes in its temporary folder (runstatus.py).
STATUS_ENV = "MARINE_FMU_STATUS"


def _run_one(req: dict) -> tuple[dict, np.ndarray | None, list[str], list[str]]:
    """Execute one run (inside the runner): (reply, table, column names, their units)."""
    from orchestration.master.api import run_scenario

    ref = Path(req["scenario"])
    path = ref if ref.is_absolute() else PROJECT / ref
    specs = [MetricSpec.from_dict(d) for d in req["metrics"]]
    reply: dict[str, Any] = {"status": "failed", "error": None, "metrics": {}, "steps": 0, "sim_time": 0.0}
    table, labels, units = None, [], []
    t0 = _time.perf_counter()
    try:
        res = run_scenario(path, no_fmi=req["no_fmi"], stop=req["stop"], out_dir=None,
                           overrides=req["overrides"], progress=False, isolate=req.get("isolate", False),
                           log=req.get("log", "warning"))
        table, labels, units = res.table, res.columns, [res.units.get(c, "") for c in res.columns]
        reply.update(steps=res.steps, sim_time=res.sim_time)
        if not res.ok:
            reply["error"] = str(res.error)
        else:
            try:
                reply["metrics"] = compute_metrics(res.columns, res.table, specs)
                reply["status"] = "ok"
            except ValueError as exc:
                reply["error"] = str(exc)
    except ScenarioError as exc:
        reply["error"] = str(exc)
    except Exception as exc:  # noqa: BLE001 - a bug in one run must not stop the sweep
        reply["error"] = f"{type(exc).__name__}: {exc}"
    reply["wall_s"] = _time.perf_counter() - t0
    return reply, table, labels, units


def runner_main() -> int:
    """The runner's loop: JSON request lines on stdin; replies on the original stdout.

    Anything the FMUs or blocks print goes to stderr: fd 1 is redirected there, so the protocol
    cannot be corrupted. SIGINT is ignored: the process that started the runner decides.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    status_file = os.environ.get(STATUS_ENV)
    if status_file:
        import mmap

        from orchestration.runstatus import RunStatus, install

        with open(status_file, "r+b") as fh:
            install(RunStatus(mmap.mmap(fh.fileno(), SIZE)))
    proto = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    hello = {"ready": True, "pid": os.getpid(), "host": socket.gethostname(), "source_hash": code_hash(),
             "project": str(PROJECT)}
    proto.write((json.dumps(hello) + "\n").encode())
    proto.flush()
    while True:
        # One request is in flight at a time (the parent waits for each reply), so Python's stdin
        # buffer is empty whenever select() runs. An idle runner exits: if the driver died without
        # closing it (kill -9, a lost network), it must not hold its FMUs on a shared cluster's
        # worker for ever. A later run starts a new one.
        ready, _, _ = select.select([sys.stdin], [], [], RUNNER_IDLE_S)
        if not ready:
            break
        line = sys.stdin.readline()
        if not line:
            break
        if not line.strip():
            continue
        req = json.loads(line)
        if req.get("quit"):
            break
        reply, table, labels, units = _run_one(req)
        buf = b""
        if table is not None:
            bio = io.BytesIO()
            np.savez(bio, columns=np.array(labels), units=np.array(units), data=table)
            buf = bio.getvalue()
        reply["nbytes"] = len(buf)
        proto.write((json.dumps(reply) + "\n").encode())
        proto.write(buf)
        proto.flush()
    return 0


class RunnerDied(RuntimeError):
    def __init__(self, status: str, message: str):
        self.status = status       # "crashed" | "timeout"
        super().__init__(message)


class _Runner:
    """The parent's handle on one runner subprocess (used by one thread at a time; ``kill`` may
    come from another thread, so every method works on a local reference to the process)."""

    def __init__(self) -> None:
        self.proc: subprocess.Popen | None = None
        self.count = 0
        self.hello: dict = {}
        self._err: IO[bytes] | None = None
        self._tmp: str | None = None
        self._status = None           # the runner's status record (runstatus.RunStatus), mapped here too

    def start(self) -> None:
        self._remove_tmp()         # a runner that exited idle left its (empty) folder
        if self._err is not None:
            self._err.close()
        self._err = tempfile.TemporaryFile()
        # The runner's temporary files (FMU extractions, several MB per FMU) go to a folder the
        # parent owns and removes once the runner is gone: a killed runner (timeout, crash,
        # interrupt) cannot clean up after itself.
        self._tmp = tempfile.mkdtemp(prefix="marine-sweep-runner-")
        env = dict(os.environ)
        env["TMPDIR"] = self._tmp
        self._status = self._status_file(Path(self._tmp) / "status.bin")
        env[STATUS_ENV] = str(Path(self._tmp) / "status.bin")
        env["PYTHONPATH"] = os.pathsep.join([str(PROJECT)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
        self.proc = subprocess.Popen([sys.executable, "-m", "orchestration.sweep", "--runner"], cwd=PROJECT,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._err, env=env)
        self.count = 0
        self.hello = json.loads(self._readline(self.proc, RUNNER_START_TIMEOUT, "starting"))

    @staticmethod
    def _status_file(path: Path):
        import mmap

        from orchestration.runstatus import RunStatus

        with open(path, "w+b") as fh:
            fh.truncate(SIZE)
            return RunStatus(mmap.mmap(fh.fileno(), SIZE))

    def _doing(self) -> str:
        """What the runner was doing, from its status record: ``"; plant in fmi2DoStep at t = 0.5 s"``."""
        record = getattr(self, "_status", None)
        if record is None:
            return ""
        now = record.read()
        if now.component == MASTER or not now.call:
            return ""
        return f"; {now.doing()} at t = {now.time:.6g} s"

    def alive(self) -> bool:
        proc = self.proc
        return proc is not None and proc.poll() is None

    def _stderr_tail(self, n: int = 12) -> str:
        try:
            self._err.seek(0)
            lines = self._err.read().decode(errors="replace").strip().splitlines()
            return "\n".join(lines[-n:])
        except Exception:  # noqa: BLE001 - the tail only decorates the message
            return ""

    def _died(self, proc: subprocess.Popen, doing: str) -> RunnerDied:
        code = proc.wait()
        sig = f" ({signal.Signals(-code).name})" if code < 0 and -code in signal.Signals._value2member_map_ else ""
        tail = self._stderr_tail()
        what = self._doing()
        self.proc = None
        self._remove_tmp()
        return RunnerDied("crashed", f"the runner process exited with code {code}{sig} while {doing}{what}"
                                     + (f"; its last output:\n{tail}" if tail else ""))

    def _readline(self, proc: subprocess.Popen, timeout: float | None, doing: str) -> bytes:
        ready, _, _ = select.select([proc.stdout], [], [], timeout)
        if not ready:
            what = self._doing()
            self.kill()
            raise RunnerDied("timeout", f"no answer from the runner process after {timeout:g} s ({doing}{what}); "
                                        f"it was killed")
        line = proc.stdout.readline()
        if not line:
            raise self._died(proc, doing)
        return line

    def run(self, req: dict, timeout: float | None) -> tuple[dict, np.ndarray | None, list[str], list[str]]:
        for attempt in (1, 2):
            if not self.alive():
                self.start()
            proc = self.proc
            try:
                proc.stdin.write((json.dumps(req) + "\n").encode())
                proc.stdin.flush()
                line = self._readline(proc, timeout, "running")
                break
            except (BrokenPipeError, OSError):
                exc = self._died(proc, "receiving the run")
            except RunnerDied as died:
                exc = died
            # Exit code 0 before an answer: the runner had just exited idle (RUNNER_IDLE_S), it
            # never saw the run; a new runner takes it once.
            if attempt == 2 or proc.returncode != 0:
                raise exc
        self.count += 1
        reply = json.loads(line)
        n = reply.pop("nbytes")
        table, labels, units = None, [], []
        if n:
            buf = proc.stdout.read(n)
            if len(buf) < n:
                raise self._died(proc, "sending the results")
            with np.load(io.BytesIO(buf)) as z:
                table, labels, units = z["data"], [str(c) for c in z["columns"]], [str(u) for u in z["units"]]
        return reply, table, labels, units

    def kill(self) -> None:
        proc, self.proc = self.proc, None
        if proc is not None:
            proc.kill()
            proc.wait()
        self._remove_tmp()

    def _remove_tmp(self) -> None:
        tmp, self._tmp = self._tmp, None
        self._status = None
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)

    def close(self, kill: bool = False) -> None:
        proc = self.proc
        if kill:
            self.kill()
        elif proc is not None and proc.poll() is None:
            try:
                proc.stdin.write(b'{"quit": true}\n')
                proc.stdin.close()
                proc.wait(timeout=10)
            except Exception:  # noqa: BLE001 - a runner that does not quit is killed
                proc.kill()
                proc.wait()
        self.proc = None
        self._remove_tmp()
        if self._err is not None:
            self._err.close()
            self._err = None


_RUNNERS: dict[int, _Runner] = {}
_RUNNERS_LOCK = threading.Lock()


def close_runners(kill: bool = False) -> int:
    """Stop every runner of this process (the driver calls it on every Dask worker at the end;
    ``kill`` when interrupted, so a long run does not delay the exit)."""
    with _RUNNERS_LOCK:
        runners = list(_RUNNERS.values())
        _RUNNERS.clear()
    for r in runners:
        r.close(kill)
    return len(runners)


def blank_record(payload: dict, status: str = "failed", error: str | None = None) -> dict:
    """The record of a run that produced nothing (yet): what :func:`execute_run` fills in."""
    return {"run": payload["run"], "key": payload["key"], "status": status, "error": error, "metrics": {},
            "wall_s": 0.0, "steps": 0, "sim_time": 0.0, "worker": "", "table": None, "columns": [],
            "units": []}


def execute_run(payload: dict) -> dict:
    """One run, in whichever process calls it (a Dask worker or the serial driver), through this
    thread's runner. Returns the run's record plus ``table``, ``columns`` and ``units``; never raises for a
    failure of the run."""
    tid = threading.get_ident()
    with _RUNNERS_LOCK:
        runner = _RUNNERS.setdefault(tid, _Runner())
    rec = blank_record(payload)
    try:
        if not runner.alive():
            runner.start()
        h = runner.hello
        rec["worker"] = f"{h.get('host')}:{h.get('pid')}"
        if h.get("source_hash") != payload["source_hash"]:
            rec["error"] = (f"the worker's checkout ({h.get('project')} on {h.get('host')}) has components source "
                            f"hash {h.get('source_hash')}, expected {payload['source_hash']} (the driver's): "
                            f"run the cluster from the same checkout")
            return rec
        reply, table, labels, units = runner.run(payload, payload.get("timeout"))
        rec.update(reply)
        rec["table"], rec["columns"], rec["units"] = table, labels, units
    except RunnerDied as exc:
        rec["status"], rec["error"] = exc.status, str(exc)
    except (OSError, ValueError) as exc:  # a garbled reply: the runner is not trusted with more runs
        runner.kill()
        rec["status"], rec["error"] = "crashed", f"the runner's reply could not be read: {type(exc).__name__}: {exc}"
    finally:
        if runner.count >= payload["runs_per_process"] or not runner.alive():
            runner.close()
    return rec
