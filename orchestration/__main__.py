from orchestration.cli import main
from orchestration.master.execution import exit_main

raise SystemExit(exit_main(main(supervised=True)))
