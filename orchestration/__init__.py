"""The FMPy-based co-simulation master: Scenario -> SystemStructure -> Execution -> Recorder.

    from orchestration import run_scenario
    res = run_scenario("scenarios/demo/lag_loop.toml", no_fmi=False, out_dir="results/demo")
    res.ok, res.error, res.time, res.signal("plant.y")
"""
import time as _time

#: When the package was first imported (``time.monotonic()``): the command line's ``--timeout``
#: counts from here, so its limit is the command's wall time, imports and loading included.
STARTED = _time.monotonic()

from orchestration.master.api import check_scenario, run_scenario  # noqa: E402
from orchestration.errors import ScenarioError, SimulationError, UsageError  # noqa: E402
from orchestration.master.execution import RunResult, exit_process  # noqa: E402
from orchestration.master.scenario import load as load_scenario  # noqa: E402

__all__ = ["check_scenario", "run_scenario", "load_scenario", "RunResult", "ScenarioError",
           "SimulationError", "UsageError", "exit_process"]
