"""The master's Python API: check and run a scenario file.

``check`` is load + resolve (nothing is instantiated); ``run`` is check + execute + record.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

from orchestration.errors import ScenarioError, UsageError
from orchestration.fmi.logs import DEFAULT_LEVEL, check_level
from orchestration.master.execution import RunResult, execute, horizon
from orchestration.master.resultfiles import parse_formats
from orchestration.master.scenario import Scenario, grid_problems, load_raw, tick_count
from orchestration.files import folder_lock
from orchestration.master.checks import output_dir_problems  # callers import the --out check from here too
from orchestration.master.checks import run_output_problems
from orchestration.master.isolating import isolate_all
from orchestration.master.structure import (SystemStructure, load_interfaces, resolve,
                                            variable_step_problems)
from orchestration.paths import FMU_DIR

ISOLATE = ("group", "each")   # check_scenario's isolate: one helper for the run, or one per FMU


def check_scenario(path: str | Path, no_fmi: bool = False, overrides: dict[str, Any] | None = None,
                   swaps: dict[str, str] | None = None, fmu_dir: Path = FMU_DIR, *, stop: float | None = None,
                   algorithm: str | None = None, strict: bool = False,
                   isolate: bool | str = False, record: list[str] | None = None,
                   fmu_path: Sequence[str | Path] = (), maps: dict[str, dict[str, str]] | None = None,
                   need_stop: bool = True) -> SystemStructure:
    """Load and resolve a scenario; raises :class:`ScenarioError` listing *every* problem.
    ``stop`` is the stop time of a configuration without one (OSP), ``algorithm`` replaces the
    file's, ``strict`` refuses an FMU whose model description does not conform (see
    ``scenario.load_raw``). ``isolate``: True or "group" (``--isolate``) runs every FMU and the
    tick loop in one helper process; "each" runs every FMU in a helper process of its own
    (``isolation = "process"`` on every component); see docs/master.md, "Isolation".
    ``record``: ``"comp.var"`` recorded besides the file's ``[output].variables`` (``--record``);
    ``fmu_path``: more folders to find FMUs in (``--fmu-path``, master/fmupath.py); ``maps``:
    a swapped component's port names (``--map``, master/portmap.py); ``need_stop=False``
    (``check``): a configuration without a stop time is not a problem (``run`` needs one)."""
    problems: list[str] = []
    how = "group" if isolate is True else isolate
    if how and how not in ISOLATE:
        raise UsageError(f"isolate: expected True, False, 'group' or 'each', got {isolate!r}")
    scen = load_raw(path, problems, fmu_dir, swaps=swaps, stop=stop, algorithm=algorithm, strict=strict,
                    fmu_path=fmu_path, maps=maps)
    if scen is not None and record:
        scen.record = record_refs(record, problems)
    st = check_loaded(scen, problems, path, no_fmi, overrides, need_stop=need_stop)
    if how:
        problems = isolate_all(st, str(how))
        if problems:
            raise ScenarioError(problems, str(path))
    return st


def record_refs(refs: list[str], problems: list[str]) -> list[str]:
    """The ``--record`` references of the form ``comp.var`` (the others reported)."""
    from orchestration.master.scenario import split_ref

    bad = [r for r in refs if split_ref(r) is None]
    problems += [f"--record: {r!r} is not of the form 'component.variable'" for r in bad]
    return [r for r in refs if r not in bad]


def check_loaded(scen: Scenario | None, problems: list[str], path: str | Path, no_fmi: bool = False,
                 overrides: dict[str, Any] | None = None, *, need_stop: bool = True) -> SystemStructure:
    """Resolve a scenario already read by ``load_raw`` (with the problems it found), so a caller
    that needs the Scenario too (the swap report) reads the file once per variant."""
    problems = list(problems)
    if scen is None:
        raise ScenarioError(problems or ["incomplete scenario"], str(path))
    if need_stop and scen.stop_note:
        problems.append(scen.stop_note)
    if scen.blocks and not no_fmi:    # the user's blocks (docs/user-blocks.md), built where the scenario looks
        from orchestration.master.userblocks import build_scenario_blocks
        build_scenario_blocks(scen, problems)
    itfs = load_interfaces(scen, no_fmi, problems)
    st = resolve(scen, itfs, no_fmi, problems, overrides)
    if problems or st is None:
        raise ScenarioError(problems, str(path))
    return st


def run_scenario(path: str | Path, no_fmi: bool = False, stop: float | None = None,
                 out_dir: str | Path | None = None, overrides: dict[str, Any] | None = None,
                 progress: bool | None = False, profile: bool = False,
                 swaps: dict[str, str] | None = None, fmu_dir: Path = FMU_DIR,
                 timeout: float | None = None, algorithm: str | None = None, strict: bool = False,
                 timeout_from: float | None = None, isolate: bool | str = False,
                 log: str = DEFAULT_LEVEL, record: list[str] | None = None,
                 formats: Sequence[str] | None = None, fmu_path: Sequence[str | Path] = (),
                 maps: dict[str, dict[str, str]] | None = None) -> RunResult:
    """Check, then run a scenario. Raises ScenarioError on bad input; a simulation failure is
    returned as ``RunResult.ok == False`` with ``RunResult.error`` (results up to it are kept).
    ``log``: what the FMUs' log messages print on stderr, ``error``, ``warning`` (the default),
    ``info`` or ``debug`` (every message, every log category enabled); see docs/master.md.
    ``formats``: the files written into ``out_dir``, from ``csv``, ``npz``, ``mat``, ``h5``
    (default csv and npz; master/resultfiles.py);
    ``fmu_path`` and ``maps`` as :func:`check_scenario`'s."""
    check_level(log)
    formats = parse_formats(formats)
    st = check_scenario(path, no_fmi, overrides, swaps, fmu_dir, stop=stop, algorithm=algorithm, strict=strict,
                        isolate=isolate, record=record, fmu_path=fmu_path, maps=maps)
    return run_structure(st, stop, out_dir, progress, profile, timeout, timeout_from=timeout_from, log=log,
                         formats=formats)


def run_structure(st: SystemStructure, stop: float | None = None, out_dir: str | Path | None = None,
                  progress: bool | None = False, profile: bool = False,
                  timeout: float | None = None, *, timeout_from: float | None = None,
                  log: str = DEFAULT_LEVEL, formats: Sequence[str] | None = None) -> RunResult:
    """Run a checked structure (from :func:`check_scenario`, or a swap report's), so a caller that
    has one does not read the scenario again. ``timeout``: wall-clock budget in seconds (see
    :func:`~orchestration.master.execution.execute`), counted from ``timeout_from`` (a
    ``time.monotonic()``; default: the start of the run); ``formats`` as :func:`run_scenario`'s."""
    if timeout is not None and not (isinstance(timeout, (int, float)) and 0 < timeout < math.inf):
        raise UsageError(f"--timeout: expected a positive number of seconds, got {timeout!r}")
    check_level(log)
    formats = parse_formats(formats)
    if not st.scenario.timed:   # a structure checked without a stop time (an OSP configuration, `check`)
        raise ScenarioError([st.scenario.stop_note or "no stop time: expected --stop T"], str(st.scenario.source))
    problems = stop_problems(st, stop) if stop is not None else []
    if out_dir is not None:
        problems += output_dir_problems(Path(out_dir), "--out") or run_output_problems(Path(out_dir), st)
    if problems:
        raise ScenarioError(problems, str(st.scenario.source))
    _t_stop, n = horizon(st, stop)
    if out_dir is None:
        return execute(st, None, progress, stop, profile, ticks=n, timeout=timeout, timeout_from=timeout_from, log=log,
                       formats=formats)
    with folder_lock(out_dir):   # before anything is written; execute takes it again (re-entrant)
        return execute(st, Path(out_dir), progress, stop, profile, ticks=n, timeout=timeout,
                       timeout_from=timeout_from, log=log, formats=formats)


def stop_problems(st: SystemStructure, stop: float, *, later: bool = False) -> list[str]:
    """A stop time from the command line (``--stop``) is checked as the file's: after start, on
    the step grid, and the last step of every component one its FMU can take. ``run`` and
    ``check`` only shorten a run: a later stop is refused rather than quietly cut back to the
    file's; an export (``later``) writes the stop time it is given, so there it may be later."""
    scen = st.scenario
    if not (stop > scen.start):
        return [f"--stop: expected a time after start ({scen.start} s), got {stop}"]
    if stop == scen.stop:
        return []
    if stop > scen.stop and not later:
        return [f"--stop: expected a time up to the scenario's stop ({scen.stop:.10g} s), got {stop:.10g}: "
                f"--stop shortens a run; for a longer one raise [simulation].stop"]
    grid = grid_problems(scen.start, stop, scen.step, "--stop")
    if grid:
        return grid
    n = tick_count(scen.start, stop, scen.step)
    return variable_step_problems(st.components, n, scen.step, where="--stop - start")
