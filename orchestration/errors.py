"""The master's exceptions: every problem is specific and names its culprit.

``ScenarioError`` collects *all* problems found while loading and resolving a scenario (before any
FMU code runs); ``SimulationError`` is one failure during a run, with the component, the variable
where it applies, the simulation time and the FMU's own log message.
"""
from __future__ import annotations

import difflib
from typing import Iterable

# Exit codes of every command (CLI, reports, bench, sweep runners).
EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2
# A run interrupted by the user (Ctrl-C): 128 + SIGINT, as shells report it; by SIGTERM (a batch
# scheduler, `timeout`): 128 + SIGTERM. The rows so far are kept in both cases.
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143


def closest(name: str, choices: Iterable[str], n: int = 3, cutoff: float = 0.6) -> list[str]:
    """The ``n`` names of ``choices`` nearest to ``name`` (difflib's ratio of at least ``cutoff``),
    best first: the "did you mean" of every message that names something unknown. ``cutoff=0``
    always names the nearest few, where a short name is the useful hint ("u" -> "u_in")."""
    return difflib.get_close_matches(name, list(choices), n=n, cutoff=cutoff)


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


class StepDiscarded(SimulationError):
    """A co-simulation FMU's doStep returned Discard: the step was refused (not done). A failure,
    unless ``[simulation].step_retry`` rolls every component back and retries a shorter step
    (master/retry.py)."""


class ModelTerminated(SimulationError):
    """An FMU asked to end the simulation (FMI 3 ``terminateSimulation``, FMI 2 a Discard with
    ``fmi2Terminated``, a model-exchange FMU's ``terminateSimulation``): not a failure. The master
    ends the run there cleanly (exit EXIT_OK, every row kept, the note in ``RunResult.terminated``);
    ``time`` is the start of the step that asked."""


class RunInterrupted(SimulationError):
    """The user interrupted the run (Ctrl-C, SIGINT: exit EXIT_INTERRUPTED) or the process was asked
    to end (SIGTERM: exit EXIT_TERMINATED); rows up to ``time`` are kept. ``doing``: what the run
    was stuck in when it had to be ended from outside (``"plant in fmi2DoStep"``), else None."""

    def __init__(self, time: float, signum: int = 2, doing: str | None = None) -> None:
        self.signum, self.doing = int(signum), doing
        super().__init__("(master)", time, "interrupted by the user" if self.signum == 2 else "terminated by SIGTERM")

    @property
    def exit_code(self) -> int:
        return EXIT_INTERRUPTED if self.signum == 2 else 128 + self.signum

    def __str__(self) -> str:
        stuck = f" ({self.doing} did not return; the run was ended there)" if self.doing else ""
        return f"{self.message} at t = {self.time:.6g} s{stuck}"


class RunTimeout(SimulationError):
    """The run exceeded its wall-clock budget (``run --timeout``); rows up to ``time`` are kept.
    ``stuck``: an FMU call had not returned when the budget (and a grace period) ran out."""

    def __init__(self, time: float, budget: float, stuck: bool = False, doing: str | None = None) -> None:
        if doing == "the master":    # no FMU call under way: loading, or a block's Python (--no-fmi)
            why = "; it had not reached a chunk boundary (in the master's own code)"
        else:
            why = (f"; {doing} did not return" if doing else "; an FMU call did not return") if stuck else ""
        super().__init__("(master)", time, f"exceeded its wall-clock budget of {budget:g} s (--timeout){why}")
        self.budget, self.stuck, self.doing = budget, stuck, doing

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
