"""The helper process of an isolated component (see :mod:`orchestration.master.isolated`).

``python -m orchestration.master.isolated_helper SOCKET_FD MEMFD SIZE PARENT_PID SPIN_S``: started by
the master, one per isolated component. It opens the component's FMU with the in-process code
(:func:`~orchestration.fmi.instance.open_fmu`, its own loader and extraction), builds the same
set/get/step operations the master would build in-process, on the shared memory, and runs what the
master queues there until the master says ``close`` (or goes away: the helper never outlives it).

The queued calls run as the C plan of those operations (``_fmiplan.Plan.run_items``), with no
Python between them. Every set it runs is made: the master skipped the unchanged ones already,
exactly where an in-process run skips them (a model-exchange component's sets, which decide
themselves, are its Python closures). An operation's exception goes back as a record (its kind,
message, variable and whether the instance turned Fatal), which the master raises with its own
time, so the message is an in-process run's.
"""
from __future__ import annotations

import ctypes
import json
import mmap
import os
import signal
import sys
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

IT_SET, IT_GET, IT_STEP = 1, 2, 3
CMD_TICK, CMD_CONTROL = 1, 2


def _die_with_parent(parent: int) -> None:
    """The kernel kills this process when the master dies (also by SIGKILL), which no handler sees."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL, 0, 0, 0)     # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:                      # the master died before prctl
        os._exit(0)


class Helper:
    """The helper process's side of one isolated component: its FMU, the channel, the plan."""

    # Set by _plan when the FMU is open: the first tick's plan, the C functions' addresses and
    # calls, the progress counter and the status record.
    first: Any
    addrs: Any
    calls: Any
    progress: Any
    record: Any

    def __init__(self, conn: Connection, mm: mmap.mmap, size: int, parent: int, spin: float):
        from orchestration.fmi import _fmiiso
        from orchestration.master.isolated import HEADER, RECORDS

        self.iso = _fmiiso
        self.conn, self.mm, self.parent, self.spin = conn, mm, parent, spin
        lay = _fmiiso.layout()
        self.addr = ctypes.addressof(ctypes.c_char.from_buffer(mm))
        hdr = np.frombuffer(mm, dtype=np.int32, count=HEADER // 4)
        self.n_items = hdr[lay["n_items"] // 4: lay["n_items"] // 4 + 1]
        self.cur = hdr[lay["cur_item"] // 4: lay["cur_item"] // 4 + 1]
        self.fail = hdr[lay["fail_item"] // 4: lay["fail_item"] // 4 + 1]
        m = lay["max_items"]
        self.items = hdr[lay["items"] // 4: lay["items"] // 4 + m]
        self.status = hdr[lay["status"] // 4: lay["status"] // 4 + m]
        self.split = hdr[lay["split"] // 4: lay["split"] // 4 + 1]
        self.t = np.frombuffer(mm, dtype=np.float64, count=2, offset=lay["t"])
        capacity = (size - HEADER - RECORDS) // 8
        self.data = np.frombuffer(mm, dtype=np.float64, count=capacity, offset=HEADER)
        self.rec_off = HEADER + 8 * capacity
        self.rec_len = np.frombuffer(mm, dtype=np.int32, count=1, offset=self.rec_off)
        self.inst: Any = None
        self.ops: list = []
        self.kinds: list[int] = []
        self.plan = None
        self.strings: dict = {}

    # -- records of failures --------------------------------------------------------------------
    def _record(self, exc: BaseException) -> tuple:
        from orchestration.errors import ModelTerminated, SimulationError

        fatal = bool(getattr(self.inst, "fatal", False))
        if isinstance(exc, ModelTerminated):
            return ("terminated", exc.message, exc.variable, fatal)
        if isinstance(exc, SimulationError):
            return ("error", exc.message, exc.variable, fatal)
        return ("error", f"{type(exc).__name__}: {exc}", None, fatal)

    def _write_records(self, recs: list) -> None:
        raw = json.dumps(recs).encode("utf-8")
        room = len(self.mm) - self.rec_off - 4
        if len(raw) > room:
            raw = json.dumps([[i, k, m[:200], v, f] for i, k, m, v, f in recs]).encode("utf-8")[:room]
        self.mm[self.rec_off + 4: self.rec_off + 4 + len(raw)] = raw
        self.rec_len[0] = len(raw)

    # -- a queued tick --------------------------------------------------------------------------
    def _plan(self):
        """The C plan of every operation defined so far (rebuilt after a definition): a queued
        item runs as its primitives, without Python in between (orchestration/fmi/_fmiplan.c)."""
        if self.plan is not None:
            return self.plan
        from orchestration.fmi import _fmiplan
        from orchestration.master.cloop import _encode, _plans

        prims, first, calls = [], [0], []
        for kind, op in zip(self.kinds, self.ops):
            plan, plan0, _why = _plans(op, op, {IT_SET: "set", IT_GET: "get", IT_STEP: "step"}[kind])
            for pc, pc0 in zip(plan, plan0):
                prims.append(_encode(pc, pc0, 1) + (0, int(kind == IT_SET)))
                calls.append(pc)
            first.append(len(prims))
        self.first = np.array(first, dtype=np.int32)
        # numpy's .ctypes costs microseconds: the addresses are taken once
        self.addrs = (self.items.ctypes.data, self.first.ctypes.data, self.status.ctypes.data, self.cur.ctypes.data)
        self.calls = calls
        release_all = not any(pc.hold_gil for pc in calls)
        none = np.zeros(1, dtype=np.intp)
        self.progress = np.zeros(2, dtype=np.int64)
        # the plan's status record (which call runs, at what time): this process's own, unread
        self.record = np.zeros(8)
        keep = (self.data, none, self.progress, self.first, calls, list(self.ops), self.record)
        self.plan = _fmiplan.Plan(tuple(prims), 0, self.data.ctypes.data, 0, 1, 0.0, 1.0, 1, none.ctypes.data, 0,
                                  none.ctypes.data, none.ctypes.data, 0, release_all, False,
                                  self.progress.ctypes.data, None, keep, self.record.ctypes.data, 0.0)
        return self.plan

    def run_items(self) -> list:
        """Run the queued calls in order; stop at the first failure (an FMU's request to end the
        simulation is none: the gets after its step still run, as in-process)."""
        plan = self.plan if self.plan is not None else self._plan()
        n = self.n_items.item()
        t, dt = self.t.tolist()
        items, first, status, cur = self.addrs
        split = self.split.item()
        if split:    # a step run ahead: the items before it are answered first (_fmiiso.c, iso_get)
            r = plan.run_items(items, split, first, status, cur, 0, t, dt)
            recs = self._failed(plan, r, split, t, dt) if r is not None else []
            self.iso.part(self.addr)
            if recs:
                return recs
            r = plan.run_items(items, n, first, status, cur, split, t, dt)
            return self._failed(plan, r, n, t, dt) if r is not None else []
        r = plan.run_items(items, n, first, status, cur, 0, t, dt)
        if r is None:
            return []
        return self._failed(plan, r, n, t, dt)

    def _failed(self, plan, r, n: int, t: float, dt: float) -> list:
        """The records of the items that failed (``r``: the first), the queue run on after an
        FMU's request to end the simulation."""
        from orchestration.errors import ModelTerminated
        from orchestration.master.cloop import raise_call_error

        recs = []
        items, first, status, cur = self.addrs
        while r is not None:
            i, (reason, _k, op, status, elem, exc) = r
            try:
                raise_call_error(self.calls[op], reason, t, status, elem, exc, "in an isolated component's helper")
                raise RuntimeError(f"call {self.calls[op].call} stopped without an error")
            except ModelTerminated as err:
                self.status[i] = 2
                recs.append([i, *self._record(err)])
                r = plan.run_items(items, n, first, self.addrs[2], cur, i + 1, t, dt) if i + 1 < n else None
            except BaseException as err:  # noqa: BLE001 - every failure goes back to the master
                self.status[i] = 4 if getattr(self.inst, "fatal", False) else 3
                recs.append([i, *self._record(err)])
                self.fail[0] = i
                break
        self._write_records(recs)
        return recs

    # -- control messages -----------------------------------------------------------------------
    def control(self, msg: tuple):
        what = msg[0]
        if what == "open":
            from orchestration.fmi.instance import open_fmu
            from orchestration.fmi.loader import default_loader

            _cs, t0, stop = msg[1:]
            opened: list = []
            try:
                self.inst = open_fmu(_cs, default_loader(), t0, stop, opened)
            finally:
                if opened:
                    self.inst = opened[0]
            return None
        if what == "define":
            kind, slot, names, off = msg[1:]
            if slot != len(self.ops):
                raise RuntimeError(f"operation {slot} defined out of order (expected {len(self.ops)})")
            n = len(names)
            if kind == IT_SET:
                op = self.inst.make_set(names, self.data, np.arange(off, off + n, dtype=np.intp))
            elif kind == IT_GET:
                op = self.inst.make_get(names, self.data, off, off + n)
            else:
                op = self.inst.make_step()
            self.ops.append(op)
            self.kinds.append(kind)
            self.plan = None
            plan = getattr(op, "plan", None)
            calls = []
            for pc in plan or []:
                if pc.call and pc.call not in calls:
                    calls.append(pc.call)
            verb = {IT_SET: "set", IT_GET: "get", IT_STEP: "step"}[kind]
            return "/".join(calls) if calls else f"its {verb} operation"
        if what == "exit_init":
            self.inst.exit_initialization(msg[1])
            return None
        if what == "get_strings":
            names, t = msg[1], msg[2]
            key = ("get", tuple(names))
            if key not in self.strings:
                from orchestration.fmi.typed import make_get_strings
                self.strings[key] = make_get_strings(self.inst, names)
            return self.strings[key](t)
        if what == "set_strings":
            names, texts, t = msg[1:]
            key = ("set", tuple(names))
            if key not in self.strings:
                from orchestration.fmi.typed import make_set_strings
                self.strings[key] = make_set_strings(self.inst, names)
            self.strings[key](texts, t)
            return None
        if what == "close":
            if self.inst is not None:
                self._watch_release()
                self.inst.close(msg[1])
            return None
        raise RuntimeError(f"unknown control message {what!r}")

    def _mark(self, call: str) -> None:
        """Name the FMI call this process is in, where the master reads it if the process dies."""
        from orchestration.master.isolated import HEADER, MARK

        raw = call.encode("utf-8")[:MARK - 1]
        self.mm[HEADER - MARK: HEADER] = raw + b"\0" * (MARK - len(raw))

    def _watch_release(self) -> None:
        """Terminate and FreeInstance mark themselves (an FMU that aborts there is named so).
        The marked function keeps the ctypes function's ``restype`` and ``argtypes``: a
        model-exchange component's table is FMPy's own, whose calls read them."""
        f = getattr(self.inst, "_f", None)
        prefix = getattr(self.inst, "prefix", None)
        if not isinstance(f, dict) or prefix is None:
            return
        for name in (f"{prefix}Terminate", f"{prefix}FreeInstance"):
            fn = f.get(name)
            if fn is None:
                continue

            def marked(*args, fn=fn, name=name):
                self._mark(name)
                return fn(*args)
            for attr in ("restype", "argtypes", "argnames"):
                if hasattr(fn, attr):
                    setattr(marked, attr, getattr(fn, attr))
            f[name] = marked

    def _next(self, seq: int) -> tuple:
        """The next command the tick loop in C does not answer itself (_fmiiso.serve_ticks)."""
        if not self.ops:
            return self.iso.wait_command(self.addr, seq, self.parent, self.spin)
        plan = self.plan if self.plan is not None else self._plan()
        return self.iso.serve_ticks(self.addr, seq, self.parent, self.spin, plan, *self.addrs)

    def _tick_failed(self, failure, stage: int) -> None:
        """A queued call failed in the C tick loop: its records, then the answers it owes."""
        n, split = self.n_items.item(), self.split.item()
        t, dt = self.t.tolist()
        self._failed(self.plan, failure, split if stage == 0 else n, t, dt)
        if stage == 0:
            self.iso.part(self.addr)
        self.iso.done(self.addr)

    def serve(self) -> None:
        seq = 0
        while True:
            got = self._next(seq)
            cmd, seq = got[0], got[1]
            if cmd == -1:
                return                       # the master is gone
            if cmd == -2:
                self._tick_failed(got[2], got[3])
                continue
            if cmd == CMD_TICK:
                self.run_items()
                self.iso.done(self.addr)
                continue
            msg = self.conn.recv()
            try:
                if int(self.n_items[0]):   # the sets queued before a control message run first
                    recs = self.run_items()
                    if recs and recs[-1][1] == "error":
                        raise _Queued(recs[-1][1:])
                reply = ("ok", self.control(msg))
            except _Queued as q:
                reply = ("error", q.record)
            except BaseException as exc:  # noqa: BLE001 - any failure of a call goes back to the master as its status
                reply = ("error", self._record(exc))
            self.iso.done(self.addr)
            self.conn.send(reply)
            if msg[0] == "close":
                return


class _Queued(Exception):
    def __init__(self, record):
        super().__init__(record)
        self.record = tuple(record)


def main(argv: list[str]) -> int:
    sock_fd, mem_fd, size, parent = (int(x) for x in argv[:4])
    spin = float(argv[4])
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # Ctrl-C is the master's: it stops the run
    _die_with_parent(parent)
    conn = Connection(sock_fd)
    mm = mmap.mmap(mem_fd, size)
    Helper(conn, mm, size, parent, spin).serve()
    return 0


if __name__ == "__main__":
    code = main(sys.argv[1:])
    sys.stdout.flush()
    sys.stderr.flush()
    # as every command of the project ends once FMU libraries are loaded (loader.exit_process)
    os._exit(code)
