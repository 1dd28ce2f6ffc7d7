"""``python -m orchestration.bench`` (``make bench``): every benchmark case, side by side."""
from orchestration.bench.runner import main
from orchestration.master.execution import exit_main

raise SystemExit(exit_main(main()))
