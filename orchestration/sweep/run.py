"""Running (or resuming) a sweep, and the ``sweep`` command.

:func:`run_sweep` takes stock of the results folder (runs done are skipped, runs whose metrics
changed in the sweep file are re-evaluated from their stored tables, the rest are pending), runs
the pending ones serially or on Dask, stores each record as it arrives, and at the end writes the
summary and the plots. A failed run (``failed``, ``crashed``, ``timeout``) is recorded with its
message and does not stop the others; ``retry_failed`` runs them again.
"""
from __future__ import annotations

import json
import os
import signal
import sys
import threading
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from orchestration.errors import EXIT_FAIL, EXIT_INTERRUPTED, EXIT_OK, EXIT_TERMINATED, UsageError, counted
from orchestration.fmi.logs import check_level
from orchestration.files import folder_lock, write_text
from orchestration.master.api import output_dir_problems
from orchestration.master.owner import SWEEP_OWNER, clear_other, default_out, identity, owner_problem
from orchestration.master.resultfiles import parse_formats
from orchestration.paths import FMU_DIR
from orchestration.sweep.dispatch import run_on_dask, run_request, run_serially
from orchestration.sweep.load import load_sweep
from orchestration.sweep.plots import plot_sweep
from orchestration.sweep.spec import Run, Sweep
from orchestration.sweep.store import StoredRunError, read_done, reevaluate, store_run, write_index
from orchestration.sweep.summary import format_summary, summarize, write_summary

#: Seconds between rewrites of index.csv while runs come in (it is rewritten at the end anyway).
INDEX_EVERY_S = 2.0


@dataclass
class SweepResult:
    """What ``run_sweep`` did: every planned run's record, and what ran this time."""

    sweep: Sweep
    out_dir: Path
    records: list[dict]            # one per planned run, in plan order (status "pending" if not run)
    executed: list[int]            # plan indices simulated by this call
    reevaluated: list[int]         # plan indices whose metrics were recomputed from stored tables
    skipped: list[int]             # plan indices already done before this call
    wall_s: float
    index_path: Path
    summary_path: Path | None = None
    plots: list[Path] = field(default_factory=list)
    interrupted: bool = False
    workers: int = 1

    def count(self, status: str) -> int:
        return sum(1 for r in self.records if r["status"] == status)

    @property
    def ok(self) -> bool:
        return not self.interrupted and all(r["status"] == "ok" for r in self.records)


def run_sweep(path: str | Path, workers: int | None = None, scheduler: str | None = None,
              out_dir: str | Path | None = None, progress: bool | None = None, limit: int | None = None,
              retry_failed: bool = False, plots: bool = True, fmu_dir: Path = FMU_DIR,
              sweep: Sweep | None = None, isolate: bool = False, log: str = "warning",
              formats: Sequence[str] | str = ("npz",), overwrite: bool = False) -> SweepResult:
    """Run (or resume) a sweep. Raises :class:`SweepError` for a bad sweep file before anything runs.

    Parameters
    ----------
    workers : processes on this machine; ``None`` = one per core; 1 = serially, without Dask.
    scheduler : address of an existing Dask scheduler (``tcp://host:port``); its workers run the sweep.
    limit : run at most this many of the pending runs (start again later to continue).
    retry_failed : run again the runs recorded as failed, crashed or timed out.
    isolate : every run in a helper process of its own, every FMU and the tick loop (``--isolate``;
        results are the same bit for bit, so it is no part of a run's key).
    log : the FMUs' log messages each run prints on stderr (``--log``, see docs/master.md).
    formats : each run's table is ``runs/<key>.npz`` and also, for each other format named
        (``csv``, ``mat``, ``h5``; ``sweep --format``), ``runs/<key>.<format>``.
    overwrite : replace another sweep's results in ``out_dir`` (else refused: master/owner.py).
    """
    sw = sweep if sweep is not None else load_sweep(path, fmu_dir)
    _check_usage(workers, scheduler, limit)
    check_level(log)
    formats = parse_formats(formats)
    n_workers = workers if workers is not None else (os.cpu_count() or 1)
    out = Path(out_dir) if out_dir is not None else default_out(sw.source, "sweeps")
    problems = output_dir_problems(out, "--out") or _layout_problems(out)   # creates the folder; before any runner
    if problems:
        raise UsageError("; ".join(problems))
    with folder_lock(out):   # one sweep per results folder at a time: two would write one index
        owned = owner_problem(out, sw.source, sweep=True)
        if owned and not overwrite:
            raise UsageError(owned)
        if owned:
            clear_other(out, sw.source, sweep=True)
        write_text(out / SWEEP_OWNER, json.dumps(identity(sw.source, "sweep"), indent=2) + "\n")
        return _sweep_into(out, sw, scheduler, n_workers, progress, limit, retry_failed, plots, isolate, log,
                           formats)


def _layout_problems(out: Path) -> list[str]:
    """The sweep's files must be able to take their names in ``out``: files not folders, folders not files."""
    files = [n for n in ("index.csv", "summary.csv") if (out / n).is_dir()]
    folders = [n for n in ("runs", "plots") if (out / n).exists() and not (out / n).is_dir()]
    return ([f"--out {out}: {n} is a folder there, where the sweep writes a file of that name" for n in files]
            + [f"--out {out}: {n} is a file there, where the sweep keeps a folder of that name" for n in folders])


def _sweep_into(out: Path, sw: Sweep, scheduler: str | None, n_workers: int, progress: bool | None,
                limit: int | None, retry_failed: bool, plots: bool, isolate: bool = False,
                log: str = "warning", formats: Sequence[str] = ("npz",)) -> SweepResult:
    t0 = _time.perf_counter()

    records, todo, skipped, reevaluated = _take_stock(out, sw, retry_failed)
    if limit is not None:
        todo = todo[:limit]
    index_path = out / "index.csv"
    write_index(index_path, sw, records)
    collector = _Collector(out, sw, records, index_path, n_workers, formats)
    if progress is None:
        progress = sys.stderr.isatty()
    if progress and todo:
        collector.open_bar()
    interrupted = False
    try:
        if todo:
            payloads = [dict(run_request(sw, r, isolate), log=log) for r in todo]
            if scheduler or n_workers > 1:
                run_on_dask(payloads, collector.on_result, scheduler, n_workers, collector.on_start)
            else:
                run_serially(payloads, collector.on_result)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        collector.close_bar()
        write_index(index_path, sw, records)
    n = collector.workers
    result = SweepResult(sw, out, records, collector.executed, reevaluated, skipped, _time.perf_counter() - t0,
                         index_path, interrupted=interrupted, workers=1 if not (scheduler or n > 1) else n)
    if not interrupted and sw.metrics:
        _write_summary(result, plots)
    return result


def _check_usage(workers: int | None, scheduler: str | None, limit: int | None) -> None:
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise UsageError(f"--workers: expected a positive integer, got {workers!r}")
    if scheduler and workers is not None:
        raise UsageError("--workers sizes the local cluster; with --scheduler the cluster's own workers run "
                         "the sweep: give one or the other")
    if limit is not None and limit < 0:
        raise UsageError(f"--limit: expected an integer >= 0, got {limit!r}")


def _take_stock(out: Path, sw: Sweep, retry_failed: bool) -> tuple[list[dict], list[Run], list[int], list[int]]:
    """(a record per planned run, the runs to do, the runs done before, the runs re-evaluated):
    a run done before is kept as it is unless the sweep file's metrics changed since (then they
    are recomputed from its stored table) or it failed and ``retry_failed`` asks for it again."""
    records: list[dict] = []
    todo: list[Run] = []
    skipped, reevaluated = [], []
    for run in sw.runs:
        rec = read_done(out, run)
        if rec is not None and (rec["status"] == "ok" or not retry_failed):
            if rec.get("metrics_key") != sw.metrics_key and rec.get("result"):
                try:
                    rec = reevaluate(out, sw, run, rec)
                except StoredRunError:   # its table is broken (a truncated file): the run is done again
                    rec = None
                else:
                    reevaluated.append(run.index)
            else:
                skipped.append(run.index)
        if rec is not None and (rec["status"] == "ok" or not retry_failed):
            records.append(rec)
        else:
            records.append({"run": run.index, "key": run.key, "status": "pending", "metrics": {}, "error": None})
            todo.append(run)
    return records, todo, skipped, reevaluated


class _Collector:
    """Receives each finished run: stores it, updates ``records`` (in place), rewrites index.csv
    now and then and moves the progress bar."""

    def __init__(self, out: Path, sw: Sweep, records: list[dict], index_path: Path, workers: int,
                 formats: Sequence[str] = ("npz",)) -> None:
        self.out, self.sw, self.records, self.index_path = out, sw, records, index_path
        self.formats = formats
        self.workers = workers     # the cluster's thread count once it has started
        self.executed: list[int] = []
        self.failed = sum(r["status"] not in ("ok", "pending") for r in records)
        self.last_index = _time.perf_counter()
        self.bar: Any = None    # a tqdm bar while the sweep runs

    def open_bar(self) -> None:
        try:
            from tqdm import tqdm
        except ImportError:  # pragma: no cover
            return
        n = len(self.sw.runs)
        self.bar = tqdm(total=n, initial=n - sum(r["status"] == "pending" for r in self.records),
                        unit="run", desc=self.sw.source.stem, file=sys.stderr, dynamic_ncols=True)
        self.bar.set_postfix(failed=self.failed)

    def close_bar(self) -> None:
        if self.bar is not None:
            self.bar.close()

    def on_start(self, n: int) -> None:
        self.workers = n

    def on_result(self, rec: dict) -> None:
        run = self.sw.runs[rec["run"]]
        rec = store_run(self.out, self.sw, run, rec, self.formats)
        self.records[run.index] = rec
        self.executed.append(run.index)
        if rec["status"] != "ok":
            self.failed += 1
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix(failed=self.failed, refresh=False)
        if _time.perf_counter() - self.last_index > INDEX_EVERY_S:
            write_index(self.index_path, self.sw, self.records)
            self.last_index = _time.perf_counter()


def _write_summary(result: SweepResult, plots: bool) -> None:
    sw, records = result.sweep, result.records
    try:
        rows = summarize(sw, records)
        result.summary_path = result.out_dir / "summary.csv"
        write_summary(result.summary_path, rows)
        if plots and any(r["status"] == "ok" for r in records):
            result.plots = plot_sweep(sw, records, result.out_dir / "plots")
    except KeyboardInterrupt:  # every run is stored; starting again writes the summary and plots
        result.interrupted = True


def cmd_sweep(args) -> int:
    """``python -m orchestration sweep``: exit 0 when every run is ok, 1 when a run failed, 130 when the
    sweep was interrupted (Ctrl-C) and 143 when it was terminated (SIGTERM; in both cases the runs
    done are kept, the runners killed and their temporary folders removed: start again to resume), 2
    for a bad sweep file or usage."""
    sw = load_sweep(args.sweep)
    got: list[int] = []

    def terminate(signum, frame):
        # SIGTERM (a batch scheduler, `timeout`) ends the sweep as Ctrl-C does: the runners are
        # killed and their folders removed, what is done is kept (without this the process died
        # at once and left every runner's temporary folder behind)
        if got:
            return         # once: a second SIGTERM must not cut the clean-up short
        got.append(signum)
        raise KeyboardInterrupt

    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, terminate) if main_thread and \
        signal.getsignal(signal.SIGTERM) is signal.SIG_DFL else None
    try:
        res = run_sweep(sw.source, workers=args.workers, scheduler=args.scheduler, out_dir=args.out,
                        progress=False if args.quiet else None, limit=args.limit, retry_failed=args.retry_failed,
                        plots=not args.no_plot, sweep=sw, isolate=getattr(args, "isolate", False), log=args.log,
                        formats=getattr(args, "formats", "npz"), overwrite=getattr(args, "overwrite", False))
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    where = f"Dask at {args.scheduler}" if args.scheduler else (
        f"{res.workers} local processes (Dask)" if res.workers > 1 else "serially (no Dask)")
    pending = res.count("pending")
    print(f"{sw.source}: {counted(len(sw.runs), 'run')} of {sw.scenario.name} ({'no-FMI' if sw.no_fmi else 'FMU'}), {where}: "
          f"{len(res.executed)} run now, {len(res.skipped)} done before"
          + (f", {len(res.reevaluated)} re-evaluated" if res.reevaluated else "")
          + f", {pending} pending; {res.wall_s:.1f} s")
    print(format_summary(sw, res.records, summarize(sw, res.records) if sw.metrics else []))
    bad = [r for r in res.records if r["status"] not in ("ok", "pending")]
    print(f"  index:   {res.index_path}")
    if res.summary_path:
        print(f"  summary: {res.summary_path}")
    for p in res.plots:
        print(f"  plot:    {p}")
    for r in bad[:10]:
        print(f"error: run {r['run']} {r['status']}: {r['error']}", file=sys.stderr)
    if len(bad) > 10:
        print(f"  ... {len(bad) - 10} more runs not ok (see index.csv)", file=sys.stderr)
    if res.interrupted:
        how = "terminated by SIGTERM" if got else "interrupted"
        print(f"{how}: {pending} runs pending; start the same command again to resume", file=sys.stderr)
        return EXIT_TERMINATED if got else EXIT_INTERRUPTED
    if bad:
        return EXIT_FAIL
    if pending:
        print(f"  {pending} runs pending (--limit): start the same command again to continue")
    return EXIT_OK
