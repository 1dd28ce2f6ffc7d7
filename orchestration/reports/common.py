"""What the seed reports share: their command line, matplotlib without a display, saving a figure."""
from __future__ import annotations

import argparse
import functools
import sys
from pathlib import Path

from orchestration.errors import EXIT_FAIL, EXIT_USAGE, ScenarioError, SimulationError, UsageError
from orchestration.files import checked_stdout, replacing, say, silence_stdout, write_failure
from orchestration.paths import PROJECT


def report_parser(seed: str, doc: str) -> argparse.ArgumentParser:
    """The options of every seed report: ``--out`` (default ``results/<seed>/``) and ``--no-fmi``;
    a report adds its own."""
    ap = argparse.ArgumentParser(prog=f"python -m orchestration.reports.{seed}", description=doc.splitlines()[0])
    ap.add_argument("--out", type=Path, default=PROJECT / "results" / seed, help="output folder")
    ap.add_argument("--no-fmi", action="store_true", help="run the Python blocks instead of the FMUs")
    return ap


def report_command(main):
    """A report's ``main(argv)``: bad input (a scenario that does not check, FMUs not built, an
    ``--out`` that cannot be written) ends with its message and exit code 2, a case that fails
    where the report needs it to succeed with exit code 1, as the commands of
    ``python -m orchestration`` do, never with a traceback."""
    @functools.wraps(main)
    def guarded(argv: list[str] | None = None) -> int:
        try:
            with checked_stdout():
                code = main(argv)
                sys.stdout.flush()
            return code
        except (ScenarioError, UsageError) as exc:
            say(f"error: {exc}")
            return EXIT_USAGE
        except SimulationError as exc:
            say(f"error: {exc}")
            return EXIT_FAIL
        except OSError as exc:   # a full disk, standard output closed or full: one line, exit 1
            line = write_failure(exc)
            if line is None or isinstance(exc, BrokenPipeError):
                raise
            silence_stdout()
            say(f"error: {line}")
            return EXIT_FAIL
    return guarded


def out_folder(out: Path) -> Path:
    """The report's ``--out``, created; a path that cannot hold the results is a UsageError."""
    from orchestration.master.api import output_dir_problems

    problems = output_dir_problems(out, "--out")
    if problems:
        raise UsageError(problems[0])
    return out


def pyplot():
    """matplotlib.pyplot on the Agg backend (files only: reports run without a display)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save(fig, path: Path, dpi: int = 110) -> Path:
    """Lay out, write and close a figure; returns ``path``."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    try:
        with replacing(path) as tmp:   # the format from the suffix, which the temporary name keeps
            fig.savefig(tmp, dpi=dpi)
    finally:
        plt.close(fig)
    return path
