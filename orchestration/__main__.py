from .cli import main
from .execution import exit_process

code = main()
exit_process(code)  # returns when no FMU was loaded
raise SystemExit(code)
