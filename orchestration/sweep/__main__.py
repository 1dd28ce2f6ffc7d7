"""``python -m orchestration.sweep --runner``: a sweep's worker process (started by the sweep itself)."""
import sys

from orchestration.master.execution import exit_main
from orchestration.sweep.runner import runner_main

if sys.argv[1:] == ["--runner"]:
    raise SystemExit(exit_main(runner_main()))
print("usage: python -m orchestration sweep SWEEP.toml (this module's own entry is the runner: --runner)",
      file=sys.stderr)
raise SystemExit(2)
