"""TOML text of plain data (the types ``tomllib`` returns, without dates): the one writer the
project has, used by ``export-fmu --write-scenario`` and by the tests' scenario builder."""

from __future__ import annotations

import json
import math
import re
from typing import Any

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(k: str) -> str:
    return k if _BARE_KEY.match(k) else json.dumps(k)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {type(v).__name__} {v!r} as TOML")


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def dump_toml(data: dict[str, Any], prefix: str = "") -> str:
    """TOML text of plain data (the types ``tomllib`` returns, without dates)."""
    lines = [f"{_key(k)} = {_value(v)}" for k, v in data.items()
             if not isinstance(v, dict) and not _is_table_array(v)]
    out = "\n".join(lines) + ("\n" if lines else "")
    for k, v in data.items():
        path = f"{prefix}{_key(k)}"
        if isinstance(v, dict):
            body = dump_toml(v, path + ".")
            scalars = any(not isinstance(x, dict) and not _is_table_array(x) for x in v.values())
            out += ("\n" + f"[{path}]\n" if scalars or not v else "") + body
        elif _is_table_array(v):
            for item in v:
                out += f"\n[[{path}]]\n" + dump_toml(item, path + ".")
    return out
