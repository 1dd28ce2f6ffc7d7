"""The one TOML reader of the project: the standard library's ``tomllib`` (Python 3.11+) or, on
Python 3.10, ``tomli``, the package ``tomllib`` was taken from (same functions, same messages).

Every module and test reads TOML through this module, so the 3.10 fallback is in one place: an
``import tomllib`` anywhere else breaks Python 3.10 (tests/core/test_toml_read.py keeps it so).
It imports nothing of the project, so every package may use it.
"""
from __future__ import annotations

import sys

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["TOMLDecodeError", "loads"]

loads = tomllib.loads
TOMLDecodeError = tomllib.TOMLDecodeError
