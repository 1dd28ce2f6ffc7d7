"""Parameter sweeps and Monte Carlo runs of one scenario, serially or on Dask.

``python -m orchestration sweep SWEEP.toml [--workers N] [--scheduler ADDRESS] [--out DIR]``

A sweep file names a scenario, the parameters to vary (grid axes and random draws) and the metrics
to collect; docs/sweeps.md describes the format, the results folder and the determinism rules.
The package, each module importing only modules listed before it (none imports this file,
which only re-exports their public names):

- ``spec``: the plain data (:class:`Sweep`, :class:`Axis`, :class:`MetricSpec`, :class:`Run`);
- ``key``: what identifies a run's results (resume, skip, re-evaluate) and the code hash;
- ``metrics``: a run's metrics from its table;
- ``load``: reading and checking a sweep file, every problem at once, and planning its runs;
- ``runner``: the subprocess that executes runs one at a time (``python -m orchestration.sweep
  --runner``), and the parent's handle on it;
- ``dispatch``: the runs sent to a runner serially or as Dask tasks;
- ``store``: the results folder (one table and record per run, ``index.csv``);
- ``summary`` and ``plots``: ``summary.csv``, the printed table, ``plots/<metric>.png``;
- ``run``: :func:`run_sweep` and the ``sweep`` command.

Determinism: a run's table and metrics depend only on its parameters, never on the process that
ran it, the worker count or the order (a test compares serial and distributed bit by bit).
"""
from orchestration.sweep.dispatch import QUIET_LOCAL_DASK, local_cluster
from orchestration.sweep.key import code_hash, run_key
from orchestration.sweep.load import check_sweep_file, is_sweep_file, load_sweep
from orchestration.sweep.metrics import METRICS, compute_metrics
from orchestration.sweep.run import SweepResult, cmd_sweep, run_sweep
from orchestration.sweep.runner import RUNNER_IDLE_S, RunnerDied, close_runners, execute_run
from orchestration.sweep.spec import (RUNS_PER_PROCESS, STATUSES, Axis, MetricSpec, Run, Sweep, SweepError,
                                      SweepOptions)
from orchestration.sweep.store import load_run_table, read_index, write_index
from orchestration.sweep.summary import format_summary, summarize, write_summary

__all__ = ["QUIET_LOCAL_DASK", "local_cluster", "code_hash", "run_key", "check_sweep_file", "is_sweep_file",
           "load_sweep", "METRICS", "compute_metrics", "SweepResult", "cmd_sweep", "run_sweep", "RUNNER_IDLE_S",
           "RunnerDied", "close_runners", "execute_run", "RUNS_PER_PROCESS", "STATUSES", "Axis", "MetricSpec",
           "Run", "Sweep", "SweepError", "SweepOptions", "load_run_table", "read_index", "write_index",
           "format_summary", "summarize", "write_summary"]
