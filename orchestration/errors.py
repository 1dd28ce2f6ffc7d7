"""The master's exceptions: every problem is specific and names its culprit.

``ScenarioError`` collects *all* problems found while loading and resolving a scenario (before any
FMU code runs); ``SimulationError`` is one failure during a run, with the component, the variable
where it applies, the simulation time and the FMU's own log message.
"""
from __future__ import annotations

# Exit codes of every command (CLI, reports, bench, sweep runners).
EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2


class ScenarioError(ValueError):
    """A scenario (or the FMUs it names) is wrong; ``problems`` lists every problem found."""

    def __init__(self, problems: list[str], source: str = "") -> None:
        self.problems = list(problems)
        self.source = source
        head = f"{source}: " if source else ""
        n = len(self.problems)
        lines = "\n".join(f"  - {p}" for p in self.problems)
        super().__init__(f"{head}{n} problem{'s' if n != 1 else ''}:\n{lines}")


class SimulationError(RuntimeError):
    """A component failed during a run (error/discard status, NaN/Inf output, Python exception)."""

    def __init__(self, component: str, time: float, message: str, variable: str | None = None) -> None:
        self.component = component
        self.time = time
        self.message = message
        self.variable = variable
        where = f"{component}.{variable}" if variable else component
        super().__init__(f"{where} failed at t = {time:.6g} s: {message}")


class UsageError(ValueError):
    """A command-line or API argument is wrong (exit code 2)."""
