"""The FMPy-based co-simulation master: Scenario -> SystemStructure -> Execution -> Recorder.

    from orchestration import exit_process, run_scenario
    res = run_scenario("scenarios/demo/lag_loop.toml", no_fmi=False, out_dir="results/demo")
    res.ok, res.error, res.time, res.signal("plant.y")
    exit_process(0 if res.ok else 1)

``__all__`` is the public API (docs/python-api.md): what a script needs to check and run a
scenario, read its result, tell the failures apart and end the process. Everything else is
reachable by its module path but may change without notice.
"""
import time as _time

#: When the package was first imported (``time.monotonic()``): the command line's ``--timeout``
#: counts from here, so its limit is the command's wall time, imports and loading included.
STARTED = _time.monotonic()

# E402: the imports below come after STARTED, which must be read before they run.
from components import __version__  # noqa: E402 - after STARTED
from orchestration.errors import (EXIT_FAIL, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE, ModelTerminated,  # noqa: E402 - after STARTED
                                  RunInterrupted, RunTimeout, ScenarioError, SimulationError, UsageError)
from orchestration.fmi.loader import exit_process  # noqa: E402 - after STARTED
from orchestration.master.api import check_scenario, run_scenario  # noqa: E402 - after STARTED
from orchestration.master.result import RunResult  # noqa: E402 - after STARTED
from orchestration.master.scenario import load as load_scenario  # noqa: E402 - after STARTED

__all__ = [
    "__version__",
    # check and run
    "check_scenario", "run_scenario", "load_scenario", "RunResult",
    # errors: bad input (exit 2) and a failed run (exit 1, also returned in RunResult.error)
    "ScenarioError", "UsageError", "SimulationError", "ModelTerminated", "RunInterrupted", "RunTimeout",
    # ending a process that loaded FMUs, with the command line's exit codes
    "exit_process", "EXIT_OK", "EXIT_FAIL", "EXIT_USAGE", "EXIT_INTERRUPTED",
]
