"""The one scenario builder of the tests: scenario data as plain dicts, written out as TOML.

A test states the loop it needs as data (``scenario(...)``), edits that data for the case it
checks, and writes it with ``write``. The data has the shape ``tomllib`` returns, so a shipped
scenario read with ``tomllib`` can be edited and written back the same way (the fuzz test does).
Deliberately broken TOML (a syntax error, a duplicate table) is the one thing written as text.
"""
from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def scenario(components: dict[str, str | dict], connections=(), *, stop: float = 1.0, step: float = 0.01,
             start: float | None = None, output: dict | None = None, **simulation: Any) -> dict:
    """Scenario data: ``components`` maps a name to a block name or to its table (``fmu``,
    ``parameters``, ``inputs``, ...); each connection is ``(src, dst)`` or ``(src, dst, {extra
    keys})``; further keyword arguments go into ``[simulation]``."""
    sim: dict[str, Any] = {} if start is None else {"start": start}
    sim.update(stop=stop, step=step, **simulation)
    data: dict[str, Any] = {"simulation": sim, "components": {}}
    for name, comp in components.items():
        data["components"][name] = {"fmu": comp} if isinstance(comp, str) else dict(comp)
    conns = []
    for c in connections:
        entry = {"from": c[0], "to": c[1]}
        entry.update(c[2] if len(c) > 2 else {})
        conns.append(entry)
    if conns:
        data["connections"] = conns
    if output is not None:
        data["output"] = output
    return data


def lag_step(stop: float = 1.0, step: float = 0.01, start: float | None = None, fmu: str = "lag",
             step_multiple: int | None = None, **plant_parameters: float) -> dict:
    """A unit step into a first-order lag (T = 0.5 s, K = 2): y = 2 (1 - exp(-t / 0.5))."""
    plant: dict[str, Any] = {"fmu": fmu}
    if step_multiple is not None:
        plant["step_multiple"] = step_multiple
    plant["parameters"] = {"T": 0.5, "K": 2.0, **plant_parameters}
    comps = {"src": {"fmu": "step", "parameters": {"t_step": 0.0, "y0": 0.0, "y1": 1.0}}, "plant": plant}
    return scenario(comps, [("src.y", "plant.u")], stop=stop, step=step, start=start)


def toml_text(data: dict) -> str:
    """``data`` (dicts, lists, strings, numbers, booleans) as TOML that ``tomllib`` reads back equal."""
    lines: list[str] = []
    _table(lines, [], data)
    return "\n".join(lines).lstrip("\n") + "\n"


def write(tmp_path: Path, content: str | dict, name: str = "scen.toml") -> Path:
    """Write scenario data (rendered as TOML) or literal text to ``tmp_path / name``."""
    p = tmp_path / name
    p.write_text(content if isinstance(content, str) else toml_text(content), encoding="utf-8")
    return p


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list) and len(v) > 0 and all(isinstance(x, dict) for x in v)


def _table(lines: list[str], path: list[str], table: dict) -> None:
    # TOML wants a table's own keys before its sub-tables.
    subs = [(k, v) for k, v in table.items() if isinstance(v, dict) or _is_table_array(v)]
    for k, v in table.items():
        if not (isinstance(v, dict) or _is_table_array(v)):
            lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in subs:
        sub = path + [_key(k)]
        if isinstance(v, dict):
            implicit = v and all(isinstance(x, dict) or _is_table_array(x) for x in v.values())
            if not implicit:   # a table holding only tables needs no header of its own
                lines += ["", f"[{'.'.join(sub)}]"]
            _table(lines, sub, v)
        else:
            for item in v:
                lines += ["", f"[[{'.'.join(sub)}]]"]
                _table(lines, sub, item)


def _key(k: str) -> str:
    return k if _BARE_KEY.match(k) else _string(k)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        return ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"expected a TOML value (dict, list, str, int, float, bool), got {type(v).__name__}")


def _string(s: str) -> str:
    out = []
    for ch in s:
        o = ord(ch)
        if ch in '"\\':
            out.append("\\" + ch)
        elif o < 0x20 or o == 0x7F:
            out.append(f"\\u{o:04x}")
        elif 0xD800 <= o <= 0xDFFF:   # a lone surrogate cannot be written in TOML (nor in UTF-8)
            out.append("\\ufffd")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'
