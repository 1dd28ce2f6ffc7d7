"""The master's exceptions: every problem is specific and names its culprit.

``ScenarioError`` collects *all* problems found while loading and resolving a scenario (before any
FMU code runs); ``SimulationError`` is one failure during a run, with the component, the variable
where it applies, the simulation time and the FMU's own log message.
"""
from __future__ import annotations

# Exit codes of every command (CLI, reports, bench, sweep runners).
EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2
# A run interrupted by the user (Ctrl-C): 128 + SIGINT, as shells report it.
EXIT_INTERRUPTED = 130


def counted(n: int, noun: str) -> str:
    """``n`` and ``noun``, the noun in the singular for exactly one: "1 input", "0 inputs", "3 inputs"."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


class ScenarioError(ValueError):
    """A scenario (or the FMUs it names) is wrong; ``problems`` lists every problem found."""

    def __init__(self, problems: list[str], source: str = "") -> None:
        self.problems = list(problems)
        self.source = source
        head = f"{source}: " if source else ""
        n = len(self.problems)
        lines = "\n".join(f"  - {p}" for p in self.problems)
        super().__init__(f"{head}{counted(n, 'problem')}:\n{lines}")


class SimulationError(RuntimeError):
    """A component failed during a run (error/discard status, NaN/Inf output, Python exception)."""

    def __init__(self, component: str, time: float, message: str, variable: str | None = None) -> None:
        self.component = component
        self.time = time
        self.message = message
        self.variable = variable
        where = f"{component}.{variable}" if variable else component
        super().__init__(f"{where} failed at t = {time:.6g} s: {message}")


class ModelTerminated(SimulationError):
    """An FMU asked to end the simulation (FMI 3 ``terminateSimulation``, FMI 2 a Discard with
    ``fmi2Terminated``, a model-exchange FMU's ``terminateSimulation``): not a failure. The master
    ends the run there cleanly (exit EXIT_OK, every row kept, the note in ``RunResult.terminated``);
    ``time`` is the start of the step that asked."""


class RunInterrupted(SimulationError):
    """The user interrupted the run (Ctrl-C); rows up to ``time`` are kept (exit EXIT_INTERRUPTED)."""

    def __init__(self, time: float) -> None:
        super().__init__("(master)", time, "interrupted by the user")

    def __str__(self) -> str:
        return f"interrupted by the user at t = {self.time:.6g} s"


class RunTimeout(SimulationError):
    """The run exceeded its wall-clock budget (``run --timeout``); rows up to ``time`` are kept.
    ``stuck``: an FMU call had not returned when the budget (and a grace period) ran out."""

    def __init__(self, time: float, budget: float, stuck: bool = False) -> None:
        why = "; an FMU call did not return" if stuck else ""
        super().__init__("(master)", time, f"exceeded its wall-clock budget of {budget:g} s (--timeout){why}")
        self.budget, self.stuck = budget, stuck

    def __str__(self) -> str:
        return f"timed out at t = {self.time:.6g} s: the run {self.message}"


class StuckCall(RunTimeout):
    """An isolated component's FMI call had not returned when the run's wall-clock budget ran out
    (``run --timeout``): its helper process was killed, the run ends there with every row kept."""

    def __init__(self, component: str, call: str, time: float, budget: float) -> None:
        super().__init__(time, budget, stuck=True)
        self.component = component
        self.message = (f"{call} had not returned when the wall-clock budget of {budget:g} s ran out "
                        f"(--timeout); its helper process was killed")

    def __str__(self) -> str:
        return f"{self.component} failed at t = {self.time:.6g} s: {self.message}"


class UsageError(ValueError):
    """A command-line or API argument is wrong (exit code 2)."""
