"""Type stub of the optional C module of the FMU log sinks (_fmilog.c): each name is Any here."""
from typing import Any

def __getattr__(name: str) -> Any: ...
