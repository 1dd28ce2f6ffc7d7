"""The master's Python API: check and run a scenario file.

``check`` is load + resolve (nothing is instantiated); ``run`` is check + execute + record.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from orchestration.errors import ScenarioError
from orchestration.master.execution import RunResult, execute
from orchestration.master.scenario import FMU_DIR, load_raw
from orchestration.master.structure import SystemStructure, load_interfaces, resolve


def check_scenario(path: str | Path, no_fmi: bool = False, overrides: dict[str, Any] | None = None,
                   swaps: dict[str, str] | None = None, fmu_dir: Path = FMU_DIR) -> SystemStructure:
    """Load and resolve a scenario; raises :class:`ScenarioError` listing *every* problem."""
    problems: list[str] = []
    scen = load_raw(path, problems, fmu_dir, swaps=swaps)
    if scen is None:
        raise ScenarioError(problems or ["incomplete scenario"], str(path))
    itfs = load_interfaces(scen, no_fmi, problems)
    st = resolve(scen, itfs, no_fmi, problems, overrides)
    if problems or st is None:
        raise ScenarioError(problems, str(path))
    return st


def run_scenario(path: str | Path, no_fmi: bool = False, stop: float | None = None,
                 out_dir: str | Path | None = None, overrides: dict[str, Any] | None = None,
                 progress: bool | None = False, profile: bool = False,
                 swaps: dict[str, str] | None = None, fmu_dir: Path = FMU_DIR) -> RunResult:
    """Check, then run a scenario. Raises ScenarioError on bad input; a simulation failure is
    returned as ``RunResult.ok == False`` with ``RunResult.error`` (results up to it are kept)."""
    st = check_scenario(path, no_fmi, overrides, swaps, fmu_dir)
    if stop is not None and not (stop > st.scenario.start):
        raise ScenarioError([f"--stop: expected a time after start ({st.scenario.start} s), got {stop}"], str(path))
    if stop is not None and stop < st.scenario.stop:
        from orchestration.master.structure import variable_step_problems
        n = int(round((stop - st.scenario.start) / st.scenario.step))
        problems = variable_step_problems(st.components, n, st.scenario.step, where="--stop - start")
        if problems:
            raise ScenarioError(problems, str(path))
    return execute(st, Path(out_dir) if out_dir is not None else None, progress, stop, profile)
