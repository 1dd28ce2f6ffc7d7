"""The FMPy-based co-simulation master: Scenario -> SystemStructure -> Execution -> Recorder.

    from orchestration import run_scenario
    res = run_scenario("scenarios/demo/lag_loop.toml", no_fmi=False, out_dir="results/demo")
    res.ok, res.error, res.time, res.signal("plant.y")
"""
from orchestration.master.api import check_scenario, run_scenario
from orchestration.errors import ScenarioError, SimulationError, UsageError
from orchestration.master.execution import RunResult, exit_process
from orchestration.master.scenario import load as load_scenario

__all__ = ["check_scenario", "run_scenario", "load_scenario", "RunResult", "ScenarioError",
           "SimulationError", "UsageError", "exit_process"]
