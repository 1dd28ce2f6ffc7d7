"""A component whose FMU runs in a helper process of its own (``isolation = "process"``, ``--isolate``).

A native FMU that segfaults, calls ``exit()`` or ``abort()``, or never returns takes down only its
helper process; the master names the component, the FMI call and the time, and goes on (the rows
so far are kept, the other components are released, a notebook or a sweep carries on).

:class:`IsolatedComponent` is the master's adapter. It offers the loop what an in-process instance
offers (``make_set`` / ``make_get`` / ``make_step``, ``exit_initialization``, ``close``, the String
operations), so the loop cannot tell the two apart. The helper process
(:mod:`orchestration.master.isolated_helper`) opens the FMU with the in-process code
(:func:`~orchestration.fmi.instance.open_fmu`) and runs the same operations on it, so values,
statuses and messages are those of an in-process run, bit for bit.

**Protocol.** The two processes share one memory file (``memfd``): a header of sequence numbers,
a queue of calls and their statuses, then the values of every set and get (doubles), then the
error records. Per tick and component:

* a set copies its values into the shared memory and queues the call (no round trip);
* ``doStep`` queues the step, and after it the component's gets that come next in the tick order
  with no set before them (the outputs of a component whose phase-A operations start with a get:
  state-only outputs, every component under Jacobi); then it wakes the helper and waits. The
  helper runs the queued sets, the step and the gets, and answers: **one round trip per tick**;
* such a get then just copies the prefetched values; a get after a set in the same tick (a
  feedthrough component evaluated mid-tick) is a round trip of its own ("set, get"), so a
  feedthrough component costs two round trips per tick.

The three calls are C functions with the FMI 2.0 signatures (``orchestration/fmi/_fmiiso.c``): the
C tick loop calls them through plain function pointers like any native FMU's. How the processes
wake each other (a short spin, then a futex) and what that costs is in docs/master.md.
Definitions (which variables a set or get slot holds), String values, initialisation, release
and the FMU's opening go through a socket as pickled control messages.

**Failures.** While the master waits it watches the helper's pidfd, the run's wall-clock budget
(``--timeout``) and the signal handlers (a second Ctrl-C): a helper that died is named with its
signal or exit code and the call it was running; one past the budget or interrupted is killed.
A helper that dies while its FMU is released (``fmi2FreeInstance`` aborting) makes the run fail
with that error once every row is written (:attr:`IsolatedComponent.release_error`).
"""
from __future__ import annotations

import contextlib
import ctypes
import math
import mmap
import os
import signal
import socket
import subprocess
import sys
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any, Callable

import numpy as np

from orchestration.errors import ModelTerminated, SimulationError, StuckCall
from orchestration.fmi.calls import GET, SET, STEP, PlanCall
from orchestration.fmi.describe import MODEL_EXCHANGE
from orchestration.fmi.logs import PySink

from orchestration.fmi.channel import _fmiiso, unavailable  # noqa: F401 - unavailable: re-exported

IT_SET, IT_GET, IT_STEP = 1, 2, 3
CMD_TICK, CMD_CONTROL = 1, 2
ISO_DEAD, ISO_TIMEOUT, ISO_INTERRUPTED, ISO_QUEUE, ISO_GROUP, ISO_AHEAD = 16, 17, 18, 19, 20, 21
HEADER = 4096           # bytes before the values (the C header is smaller)
MARK = 64               # the header's last bytes: the FMI call the helper is in outside a tick
RECORDS = 1 << 16       # bytes of error records after the values
SPIN_ENV = "MARINE_FMU_ISOLATE_SPIN_US"
#: Microseconds each side spins before it sleeps on the futex (docs/master.md: measured).
SPIN_US = 500.0


def spin_seconds() -> float:
    text = os.environ.get(SPIN_ENV)
    if text is None:
        return SPIN_US * 1e-6
    try:
        us = float(text)
    except ValueError:
        us = -1.0
    if not (0 <= us < 1e6):
        from orchestration.errors import UsageError
        raise UsageError(f"{SPIN_ENV}: expected microseconds between 0 and 1e6, got {text!r}")
    return us * 1e-6


class _Master(ctypes.Structure):
    _fields_ = [("ch", ctypes.c_void_p), ("data", ctypes.c_void_p), ("pidfd", ctypes.c_int64),
                ("deadline", ctypes.c_double), ("spin", ctypes.c_double), ("failure", ctypes.c_int64),
                ("failed_item", ctypes.c_int64), ("round_trips", ctypes.c_int64), ("group", ctypes.c_void_p),
                ("index", ctypes.c_int32), ("pending", ctypes.c_int32), ("pending_op", ctypes.c_void_p),
                ("step_item", ctypes.c_int64), ("tcell", ctypes.c_void_p), ("t0", ctypes.c_double),
                ("h", ctypes.c_double), ("n_ticks", ctypes.c_int64), ("multiple", ctypes.c_int64),
                ("eager_off", ctypes.c_int32), ("split", ctypes.c_int32)]


class _Group(ctypes.Structure):
    _fields_ = [("n", ctypes.c_int32), ("failed", ctypes.c_int32), ("failed_status", ctypes.c_int32),
                ("pad", ctypes.c_int32), ("t0", ctypes.c_double), ("h", ctypes.c_double),
                ("members", ctypes.POINTER(ctypes.c_void_p)), ("multiple", ctypes.POINTER(ctypes.c_int64))]


class _IsoOp(ctypes.Structure):
    pass


_IsoOp._fields_ = [("m", ctypes.c_void_p), ("kind", ctypes.c_int32), ("slot", ctypes.c_int32),
                   ("off", ctypes.c_int32), ("n", ctypes.c_int32), ("ready", ctypes.c_int32),
                   ("status", ctypes.c_int32), ("item", ctypes.c_int32), ("n_pre", ctypes.c_int32),
                   ("pre", ctypes.POINTER(ctypes.POINTER(_IsoOp))), ("eager", ctypes.POINTER(_IsoOp)),
                   ("et", ctypes.c_double), ("edt", ctypes.c_double)]


def kill_helper(proc: subprocess.Popen | None) -> None:
    """Kill a helper process that still runs and reap it (at most 5 s); one already gone is left."""
    if proc is not None and proc.poll() is None:
        with contextlib.suppress(OSError):
            proc.kill()
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(timeout=5)


def describe_exit(code: int | None) -> str:
    """A helper's end as the user reads it: "was killed by signal 11 (SIGSEGV)", "exited with code 3"."""
    if code is None:
        return "ended"
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = "unknown signal"
        return f"was killed by signal {-code} ({name})"
    return f"exited with code {code}"


class _OpView:
    """What the C loop's failure path reads of one operation's instance (cloop.CTicks._raise):
    its name, its log's error counter (always 0: errors come back as statuses) and ``check``."""

    def __init__(self, comp: "IsolatedComponent", op: _IsoOp, call: str):
        self.comp, self.op, self.call = comp, op, call
        self.name = comp.name
        self.log = comp.log

    def check(self, status: int, call: str, t: float, variable: str | None = None) -> None:
        self.comp._fail(self.op, status, self.call, t)

    def call_failed(self, exc: BaseException, call: str, t: float) -> SimulationError:
        return SimulationError(self.name, t, f"{call} raised {type(exc).__name__}: {exc}")


class IsolatedComponent:
    """The master's adapter of one component whose FMU runs in a helper process."""

    # Set when the helper process starts (_start) and as the run goes on: the channel's layout,
    # its shared memory and addresses, the helper's pidfd, the master's side of the channel, the
    # step group, the queued items and the operations' C functions.
    _lay: dict
    mm: Any
    _memfd: int
    _base: int
    pidfd: int
    master: Any
    group: Any
    _maddr: int
    _items: Any
    _t: Any
    _next: Any
    fns: Any
    step_call: Any

    def __init__(self, cs, t0: float, stop: float, deadline: tuple[float, float] | None = None):
        self.name = cs.name
        self.cs = cs
        self.fatal = False
        self.log = PySink(cs.name)        # stays empty: the helper's errors come back as statuses
        self.model_exchange = cs.interface == MODEL_EXCHANGE
        self.prefix = "fmi3" if cs.itf.fmi_version.startswith("3") else "fmi2"
        self.release_error: SimulationError | None = None
        self.proc: subprocess.Popen | None = None
        self.conn: Connection | None = None
        self._closed = False
        self._ops: list[_IsoOp] = []          # alive as long as the C plan may call them
        self._keep: list = []
        self._slots: list[tuple[int, str]] = []   # slot -> (kind, call name) for messages
        self._gets: dict[int, _IsoOp] = {}
        self._strings = False                   # String operations made (control messages in the tick)
        self._steps: list[_IsoOp] = []
        self._budget = deadline[1] if deadline else None
        self.t_last = t0
        n_vals = sum(1 for _ in cs.itf.of("input")) + sum(1 for _ in cs.itf.of("output"))
        self.capacity = 16 * n_vals + 4096
        self.size = HEADER + 8 * self.capacity + RECORDS
        self._start(deadline[0] if deadline else 0.0)

    def open(self, t0: float, stop: float) -> None:
        """Open the FMU in the helper and enter initialisation mode (the helper may still be
        starting: the request waits for it)."""
        self._request(("open", self.cs, t0, stop), t0, "its FMU's opening (extraction, instantiation, parameters)")

    # -- the helper process ---------------------------------------------------------------------
    def _start(self, deadline: float) -> None:
        lay = _fmiiso.layout()
        if lay["size"] > HEADER - MARK:
            raise RuntimeError(f"the channel header needs {lay['size']} bytes, HEADER is {HEADER}")
        self._lay = lay
        fd = os.memfd_create(f"marine-fmu-{self.name}", 0)
        os.ftruncate(fd, self.size)
        self.mm = mmap.mmap(fd, self.size)
        self._memfd = fd
        base = ctypes.addressof(ctypes.c_char.from_buffer(self.mm))
        self._base = base
        ours, theirs = socket.socketpair()
        for s in (ours, theirs):
            s.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 22)
        root = str(Path(__file__).resolve().parents[2])
        env = dict(os.environ)
        env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        cmd = [sys.executable, "-m", "orchestration.master.isolated_helper", str(theirs.fileno()), str(fd),
               str(self.size), str(os.getpid()), repr(spin_seconds())]
        self.proc = subprocess.Popen(cmd, pass_fds=(theirs.fileno(), fd), env=env, stdin=subprocess.DEVNULL)
        theirs.close()
        self.conn = Connection(ours.detach())
        self.pidfd = os.pidfd_open(self.proc.pid)
        self.master = _Master(base, base + HEADER, self.pidfd, deadline, spin_seconds(), 0, -1, 0, None, 0, 0,
                              None, -1, None, 0.0, 0.0, 0, 1, 0, 0)
        self.group: Group | None = None
        self._maddr = ctypes.addressof(self.master)
        hdr = np.frombuffer(self.mm, dtype=np.int32, count=HEADER // 4)
        self._items = hdr[lay["items"] // 4: lay["items"] // 4 + lay["max_items"]]
        self._t = np.frombuffer(self.mm, dtype=np.float64, count=2, offset=lay["t"])
        self._next = 0
        self.fns = _fmiiso.addresses()

    def _request(self, msg: tuple, t: float, what: str):
        """One control message and its answer; a failure of the helper or of the FMU raises."""
        if self.master.failure:
            raise self._channel_error(int(self.master.failure), what, t)
        self.conn.send(msg)
        r = _fmiiso.control(self._maddr)
        if r:
            raise self._channel_error(r, what, t)
        try:
            reply = self.conn.recv()
        except (EOFError, OSError):
            self.master.failure = ISO_DEAD
            raise self._channel_error(ISO_DEAD, what, t) from None
        if reply[0] == "error":
            raise self._rebuild(reply[1], t)
        return reply[1]

    def _channel_error(self, failure: int, call: str, t: float) -> BaseException:
        """The error of a round trip that ended without the helper's answer."""
        if failure == ISO_AHEAD:
            return SimulationError(self.name, t, f"{call}: the step run ahead in its get's exchange had another "
                                                 f"time or step size (a bug of orchestration/master/isolated.py)")
        if failure == ISO_QUEUE:
            return SimulationError(self.name, t, f"{call}: more calls queued for its helper process than the "
                                                 f"channel holds (a bug of orchestration/master/isolated.py)")
        item = int(self.master.failed_item)
        mark = bytes(self.mm[HEADER - MARK: HEADER]).split(b"\0", 1)[0].decode("utf-8", "replace")
        if item < 0 and mark:
            call = mark
        elif 0 <= item < len(self._items):
            word = int(self._items[item])
            slot = word & 0xFFFF
            if slot < len(self._slots):
                call = self._slots[slot][1]
        if failure == ISO_DEAD:
            code = self._reap()
            return SimulationError(self.name, t, f"its helper process {describe_exit(code)} in {call} "
                                                 f"(isolation = \"process\"; pid {self.proc.pid})")
        self._kill()
        if failure == ISO_TIMEOUT:
            return StuckCall(self.name, call, t, self._budget or 0.0)
        return KeyboardInterrupt(f"{self.name}: {call} interrupted")

    def _reap(self) -> int | None:
        try:
            return self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self._kill()
            return self.proc.returncode

    def _kill(self) -> None:
        kill_helper(self.proc)
        self.master.failure = self.master.failure or ISO_DEAD

    def _rebuild(self, rec: tuple, t: float) -> SimulationError:
        """The helper's exception as the master raises it (the master's time; the helper's message)."""
        kind, message, variable, fatal = rec
        if fatal:
            self.fatal = True
        if kind == "terminated":
            return ModelTerminated(self.name, t, message, variable)
        return SimulationError(self.name, t, message, variable)

    def _records(self) -> dict[int, tuple]:
        off = HEADER + 8 * self.capacity
        n = int(np.frombuffer(self.mm, dtype=np.int32, count=1, offset=off)[0])
        if n <= 0:
            return {}
        import json
        raw = json.loads(bytes(self.mm[off + 4: off + 4 + n]).decode("utf-8"))
        return {int(i): tuple(r) for i, *r in raw}

    def _fail(self, op: _IsoOp | None, status: int, call: str, t: float) -> None:
        """Raise the error of an operation whose C call returned ``status`` > 1 (``op`` None: the
        last step posted)."""
        if status == ISO_GROUP:       # the steps' wait: the first component that failed in it
            try:
                self.group.raise_failure()
            except ModelTerminated as exc:
                exc.stopped_in = self.name  # type: ignore[attr-defined]    # where the loop stopped: the steps before it are taken
                raise
        if status >= ISO_DEAD:
            raise self._channel_error(status, call, t)
        item = int(op.item) if op is not None else int(self.master.step_item)
        rec = self._records().get(item)
        if rec is None:
            raise SimulationError(self.name, t, f"{call} returned status {status} in its helper process")
        raise self._rebuild(rec, t)

    # -- definitions ----------------------------------------------------------------------------
    def _define(self, kind: int, names: list[str]) -> tuple[_IsoOp, str]:
        n = len(names)
        if self._next + n > self.capacity:
            raise SimulationError(self.name, 0.0, "more values than its helper process's shared memory holds "
                                                  "(a bug of orchestration/master/isolated.py)")
        off = self._next
        self._next += n
        slot = len(self._slots)
        if slot >= 0xFFFF:
            raise SimulationError(self.name, 0.0, "more operations than its helper process can number")
        call = self._request(("define", kind, slot, list(names), off), self.t_last,
                             "the definition of an operation")
        self._slots.append((kind, call))
        op = _IsoOp(self._maddr, kind, slot, off, n, 0, 0, -1, 0, None, None, 0.0, 0.0)
        self._ops.append(op)
        return op, call

    def make_set(self, names: list[str], ext: np.ndarray, src: np.ndarray) -> Callable[[float], None]:
        # A model-exchange slot decides itself whether a batch changed (an input event): every set
        # goes to it. Any other set is skipped here where it would be skipped in-process.
        op, call = self._define(IT_SET, names)
        n = len(names)
        buf = np.zeros(n)
        addr, baddr = ctypes.addressof(op), buf.ctypes.data
        last: list = [None]
        take, c_call, skip = ext.take, _fmiiso.call, not self.model_exchange
        fail = self._fail

        def set_op(t: float) -> None:
            take(src, None, buf)
            if skip:
                key = buf.tobytes()
                if key == last[0]:
                    return
                last[0] = key
            st = c_call(IT_SET, addr, baddr)
            if st > 1:
                fail(op, st, call, t)
        if self.model_exchange:
            set_op.python_only = "model exchange"  # type: ignore[attr-defined]  # an operation carries its plan
        else:
            set_op.plan = [PlanCall(SET, 2, "Float64", self.fns[0], addr, vrs=(ctypes.c_uint * max(n, 1))(), n=n,  # type: ignore[attr-defined]  # an operation carries its plan
                                    src=src, buf=buf, hold_gil=False, inst=_OpView(self, op, call), call=call,
                                    names=tuple(names))]
        self._keep.append(buf)
        return set_op

    def make_get(self, names: list[str], ext: np.ndarray, lo: int, hi: int) -> Callable[[float], None]:
        op, call = self._define(IT_GET, names)
        view = ext[lo:hi]
        addr, vaddr = ctypes.addressof(op), view.ctypes.data
        c_call, fail = _fmiiso.call, self._fail
        self._gets[id(op)] = op

        def get_op(t: float) -> None:
            st = c_call(IT_GET, addr, vaddr)
            if st > 1:
                fail(op, st, call, t)
        get_op.iso_op = op  # type: ignore[attr-defined]  # an operation carries its plan
        if self.model_exchange:
            get_op.python_only = "model exchange"  # type: ignore[attr-defined]  # an operation carries its plan
        else:
            get_op.plan = [PlanCall(GET, 2, "Float64", self.fns[1], addr, vrs=(ctypes.c_uint * max(len(names), 1))(),  # type: ignore[attr-defined]  # an operation carries its plan
                                    n=len(names), buf=view, hold_gil=False, inst=_OpView(self, op, call), call=call,
                                    names=tuple(names))]
        return get_op

    def make_step(self) -> Callable[[float, float], None]:
        op, call = self._define(IT_STEP, [])
        self.step_call = call
        addr, c_call, fail = ctypes.addressof(op), _fmiiso.call, self._fail
        self._steps.append(op)

        def step_op(t: float, dt: float) -> None:
            st = c_call(IT_STEP, addr, 0, t, dt)
            if st > 1:
                fail(op, st, call, t)
        step_op.iso_op = op  # type: ignore[attr-defined]  # an operation carries its plan
        if self.model_exchange:
            step_op.python_only = "model exchange"  # type: ignore[attr-defined]  # an operation carries its plan
        else:
            step_op.plan = [PlanCall(STEP, 2, "Float64", self.fns[2], addr, hold_gil=False,  # type: ignore[attr-defined]  # an operation carries its plan
                                     inst=_OpView(self, op, call), call=call)]
        return step_op

    def prefetch(self, ops, ci: int) -> None:
        """Link every step to the gets that come next in ``ops`` (a tick's operations, the later
        ticks') with no set of this component before them: the step's round trip fetches them."""
        gets = []
        for cj, kind, op in ops.a:
            if cj != ci:
                continue
            if kind == "set":
                break
            iso = getattr(op, "iso_op", None)
            if iso is None:
                break       # a String get: a control message, after which nothing is prefetched
            gets.append(iso)
        arr = (ctypes.POINTER(_IsoOp) * max(len(gets), 1))(*[ctypes.pointer(g) for g in gets])
        self._keep.append(arr)
        for st in self._steps:
            st.n_pre, st.pre = len(gets), ctypes.cast(arr, ctypes.POINTER(ctypes.POINTER(_IsoOp)))

    def run_ahead(self, ops, ci: int, setter, step, grid: tuple[float, float, int, int], tcell: int) -> bool:
        """Run the tick's step in the exchange of the component's last get (one round trip per tick
        for a feedthrough component): where its phase-A operations start with a set (no get of
        it is prefetched), end with a get and nothing is set between that get and the step (no
        late inputs). ``grid``: (t0, h, ticks of the run, step multiple); ``tcell``: the address of
        the run's status record's time cell, the tick being run. Whether it applies."""
        mine = [(kind, op) for cj, kind, op in ops.a if cj == ci]
        iso_step = getattr(step, "iso_op", None)
        # String operations are control messages, also at other components' places in the tick
        # (a String output read by another component): none may come after its step
        if (self.model_exchange or self._strings or setter is not None or iso_step is None or len(mine) < 2 or mine[0][0] != "set"
                or mine[-1][0] != "get" or any(getattr(op, "plan", None) is None for _k, op in mine)):
            return False
        last = getattr(mine[-1][1], "iso_op", None)
        if last is None:
            return False
        last.eager = ctypes.pointer(iso_step)
        self._keep.append(last.eager)
        m = self.master
        m.t0, m.h, m.n_ticks, m.multiple = float(grid[0]), float(grid[1]), int(grid[2]), max(1, int(grid[3]))
        m.tcell = tcell
        return True

    def end_ahead(self) -> None:
        """No step runs ahead any more (the run ends early: phase A of its last tick only)."""
        self.master.eager_off = 1

    # -- Strings, initialisation, release -------------------------------------------------------
    def make_get_strings(self, names: list[str]) -> Callable[[float], list[str]]:
        names = list(names)
        self._strings = True

        def op(t: float) -> list[str]:
            return self._request(("get_strings", names, t), t, f"{self.prefix}GetString")
        return op

    def make_set_strings(self, names: list[str]) -> Callable[[list[str], float], None]:
        names = list(names)
        self._strings = True

        def op(texts: list[str], t: float) -> None:
            self._request(("set_strings", names, list(texts), t), t, f"{self.prefix}SetString")
        return op

    def exit_initialization(self, t0: float) -> None:
        self._request(("exit_init", t0), t0, f"{self.prefix}ExitInitializationMode")

    @property
    def round_trips(self) -> int:
        """Tick commands this component's helper answered so far (control messages not counted)."""
        return int(self.master.round_trips)

    def settle(self) -> int:
        """Wait for a step posted and not waited for (a run that stopped between the posting and
        the group's wait); its status."""
        return _fmiiso.settle_one(self._maddr)

    def close(self, failed: bool) -> None:
        if getattr(self, "_closed", True):
            return
        self._closed = True
        if getattr(self, "master", None) is not None and self.master.pending and failed:
            self._kill()        # a failed run does not wait for a step still running in a helper
        t = float(self._t[0] + self._t[1]) if self._steps else self.t_last
        try:
            if self.proc is not None and self.proc.poll() is None and not self.master.failure:
                self.master.deadline = 0.0     # releasing is not bounded by the budget of the run
                try:
                    self._request(("close", failed), t, f"{self.prefix}Terminate/{self.prefix}FreeInstance")
                except SimulationError as exc:
                    self.release_error = exc
                except KeyboardInterrupt:
                    pass
                if self.proc.poll() is None:
                    try:
                        self.proc.wait(timeout=5)
                    except subprocess.TimeoutExpired:
                        pass
        finally:
            self._kill()
            for f in (self.conn,):
                try:
                    f.close()
                except Exception:  # noqa: BLE001 - closing a channel whose helper may be gone
                    pass
            for fd in (self.pidfd, self._memfd):
                try:
                    os.close(fd)
                except OSError:
                    pass


def start_helpers(components: list, t0: float, stop: float, started: list,
                  deadline: tuple[float, float] | None = None, every: bool = False) -> dict[str, IsolatedComponent]:
    """Start the helper process of every isolated component (``every``: of every FMU) at once
    (they import and start in parallel while the master opens the others); each is appended to
    ``started`` so that it is ended whatever happens next. {component name: adapter}."""
    out = {}
    for cs in components:
        if cs.isolation == "process" or (every and cs.itf.fmi_version != "python"):
            comp = IsolatedComponent.__new__(IsolatedComponent)
            started.append(comp)
            comp.__init__(cs, t0, stop, deadline)  # type: ignore[misc]  # made first, so that one failing to start is still stopped
            out[cs.name] = comp
    return out


class Group:
    """The run's isolated components in phase-B order (see _fmiiso.c): their steps are posted
    without waiting, and the last one due in a tick waits for all of them in that order, so the
    helpers step in parallel and the failure reported is the first in phase-B order, as in-process."""

    def __init__(self, members: list[tuple[IsolatedComponent, int]], t0: float, h: float):
        self.comps = [c for c, _m in members]
        n = len(members)
        self._members = (ctypes.c_void_p * max(n, 1))(*[c._maddr for c, _m in members])
        self._mult = (ctypes.c_int64 * max(n, 1))(*[int(m) for _c, m in members])
        self.g = _Group(n, -1, 0, 0, float(t0), float(h), ctypes.cast(self._members, ctypes.POINTER(ctypes.c_void_p)),
                        ctypes.cast(self._mult, ctypes.POINTER(ctypes.c_int64)))
        self.addr = ctypes.addressof(self.g)
        for i, c in enumerate(self.comps):
            c.master.group, c.master.index, c.group = self.addr, i, self

    def raise_failure(self, t: float | None = None) -> None:
        """Raise the error of the first component whose step failed in the last wait, at the
        time of that step."""
        i, status = int(self.g.failed), int(self.g.failed_status)
        self.g.failed = -1
        comp = self.comps[i]
        comp._fail(None, status, comp.step_call, float(comp._t[0]))

    def settle(self) -> BaseException | None:
        """Wait for every step posted; the first failure among them (phase-B order), or None."""
        if _fmiiso.settle(self.addr) != ISO_GROUP:
            return None
        try:
            self.raise_failure()
        except BaseException as exc:  # noqa: BLE001 - returned, for the caller to prefer
            return exc
        return None


def link_group(members: list[tuple[IsolatedComponent, int]], t0: float, h: float) -> Group | None:
    """Group the run's isolated components (phase-B order, with their step multiples); None when
    there are none."""
    return Group(members, t0, h) if members else None


def run_deadline(observers) -> tuple[float, float] | None:
    """(the run's wall-clock deadline as the channel's CLOCK_MONOTONIC seconds, the budget), which
    the round trips watch; None without ``--timeout``."""
    from orchestration.master.observers import TimeBudget

    for o in observers:
        if isinstance(o, TimeBudget) and math.isfinite(getattr(o, "deadline", math.inf)):
            return o.deadline, o.seconds       # a time.monotonic() reading, as the channel's clock
    return None


def posted_failure(group: Group | None) -> SimulationError | None:
    """The run stopped after some isolated components posted their steps of this tick and before
    they were waited for: the first of them that failed precedes the stop in phase B (as
    in-process, where the components after a failing step never step)."""
    err = group.settle() if group is not None else None
    return err if isinstance(err, SimulationError) else None


def release_error(adapters) -> SimulationError | None:
    """The first isolated component whose helper died while its FMU was released (an ``abort()``
    in ``fmi2FreeInstance``): the run fails with it, every row kept."""
    return next((a.release_error for a in adapters if getattr(a, "release_error", None) is not None), None)
