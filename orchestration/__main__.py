from .cli import main
from .execution import exit_main

raise SystemExit(exit_main(main()))
