"""Type stub of the optional C module (setup.py): its functions are called through checks of
``None`` where it was not built, so each name is Any here."""
from typing import Any

def __getattr__(name: str) -> Any: ...
