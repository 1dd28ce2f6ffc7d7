"""Type stub of the optional C module behind isolated components' channels (_fmiiso.c)."""
from typing import Any

def __getattr__(name: str) -> Any: ...
