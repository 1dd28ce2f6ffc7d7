"""How the planned runs reach the runners: serially in this process, or as Dask tasks.

Serially (``--workers 1``) one runner serves every run, without Dask. Otherwise each run is one
Dask task (fine-grained load balancing and progress) on a LocalCluster this sweep starts, or on an
existing cluster (``--scheduler``). The driver writes every file: the workers need no shared file
system, only the same checkout (same code hash, FMUs built; a mismatch fails the runs and says so).
"""
from __future__ import annotations

import re
import signal
import socket
import threading
from typing import Callable

from orchestration.errors import UsageError
from orchestration.sweep.key import scenario_ref
from orchestration.sweep.runner import blank_record, close_runners, execute_run
from orchestration.sweep.spec import Run, Sweep


def run_request(sw: Sweep, run: Run, isolate: bool = False) -> dict:
    """What a runner needs to execute one run (plain JSON: it travels to a worker and down a pipe)."""
    return {"run": run.index, "key": run.key, "scenario": scenario_ref(sw.scenario), "no_fmi": sw.no_fmi,
            "isolate": bool(isolate),
            "stop": run.params.get("stop", sw.stop), "overrides": run.overrides,
            "metrics": [m.to_dict() for m in sw.metrics], "source_hash": sw.source_hash,
            "runs_per_process": sw.runs_per_process, "timeout": sw.timeout}


def _lost(payload: dict, exc: BaseException) -> dict:
    return blank_record(payload, "crashed", f"the Dask task failed: {type(exc).__name__}: {exc}")


def run_serially(payloads: list[dict], on_result: Callable[[dict], None]) -> None:
    """Every run in this process, one after the other, through one runner."""
    done = False
    try:
        for p in payloads:
            on_result(execute_run(p))
        done = True
    finally:
        close_runners(kill=not done)


#: Dask settings of the LocalCluster a sweep starts. Every core runs a runner, so Dask's own
#: periodic work (event-loop tick monitor every 20 ms, system monitor every 0.5 s, memory monitor
#: every 0.1 s, the profiler sampling every 10 ms, work stealing every 0.1 s) takes CPU from the
#: runs: measured on an idle 2-worker cluster, about 0.33 CPU-s per 3.6 s with the defaults,
#: 0.07 with these. Runs last a fraction of a second or more, so nothing needs finer intervals.
QUIET_LOCAL_DASK = {"distributed.worker.profile.enabled": False, "distributed.admin.system-monitor.interval": "5s",
                    "distributed.admin.tick.interval": "1s", "distributed.worker.memory.monitor-interval": "2s",
                    "distributed.scheduler.work-stealing-interval": "1s"}


def local_cluster(workers: int):
    """The LocalCluster of a sweep: ``workers`` processes of one thread, quiet Dask settings."""
    import logging

    import dask
    from dask.distributed import LocalCluster

    # dashboard_address ":0": the scheduler's HTTP server (always started) on a free port, not on
    # 8787, which another cluster of this machine may hold. The worker processes are started
    # ignoring SIGINT (inherited): Ctrl-C in a terminal goes to the whole process group, and the
    # driver alone should handle it (stop, keep what is done). CRITICAL: a worker losing its
    # scheduler while the sweep is interrupted logs tracebacks that say nothing the sweep's report
    # does not.
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if _main_thread() else None
    try:
        with dask.config.set(QUIET_LOCAL_DASK):
            return LocalCluster(n_workers=workers, processes=True, threads_per_worker=1, dashboard_address=":0",
                                silence_logs=logging.CRITICAL)
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def _probe(address: str) -> None:
    """Fail at once on a scheduler that is not listening (Dask would retry until its timeout)."""
    m = re.match(r"^(?:tcp://)?\[?([^\]]+?)\]?:(\d+)$", address)
    if m is None:
        if address.startswith("tcp://") or "://" not in address:
            raise UsageError(f"--scheduler: expected tcp://host:port, got {address!r}")
        return  # another transport (tls://, ucx://, inproc://): Dask checks it
    try:
        socket.create_connection((m.group(1), int(m.group(2))), timeout=10).close()
    except OSError as exc:
        raise UsageError(f"--scheduler {address}: cannot connect: {exc}") from None


def run_on_dask(payloads: list[dict], on_result: Callable[[dict], None], scheduler: str | None,
                workers: int, on_start: Callable[[int], None]) -> None:
    """One Dask task per run, on ``scheduler``'s cluster or on a LocalCluster of ``workers``
    processes; ``on_start`` learns the number of worker threads, ``on_result`` gets each record as
    it comes. Every worker's runners are closed at the end (killed when interrupted)."""
    try:
        from dask.distributed import Client, as_completed
    except ImportError as exc:  # pragma: no cover - the sweep extra is installed by `make`
        raise UsageError(f"a distributed sweep needs dask[distributed] (pip install '.[sweep]'): {exc}") from None
    cluster = None
    if scheduler:
        _probe(scheduler)
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise UsageError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
    else:
        cluster = local_cluster(workers)
        client = Client(cluster)
    done = False
    try:
        on_start(sum(client.nthreads().values()))
        ac = as_completed()
        by_key = {}
        for i, p in enumerate(payloads):
            f = client.submit(execute_run, p, key=f"marine-sweep-{p['run']}-{p['key']}", pure=False,
                              priority=-i)
            by_key[f.key] = p
            ac.add(f)
        for fut in ac:
            try:
                rec = fut.result()
            except Exception as exc:  # noqa: BLE001 - KilledWorker and the like: recorded, the sweep goes on
                rec = _lost(by_key[fut.key], exc)
            fut.release()
            on_result(rec)
        done = True
    finally:
        try:
            client.run(close_runners, not done)
        except Exception:  # noqa: BLE001 - workers gone already
            pass
        client.close()
        if cluster is not None:
            cluster.close()
