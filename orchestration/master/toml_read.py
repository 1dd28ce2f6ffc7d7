"""Reading a TOML file (a scenario or a sweep file): every problem as one line, never a traceback.

A byte order mark is dropped, a key set twice is named with its two lines (tomllib gives only a
position), and a nesting deeper than :data:`MAX_NESTING` is refused before the parser's recursion,
or a later check walking the data, runs out.
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from orchestration import toml_read as tomllib   # tomllib, or tomli on Python 3.10


#: Tables and arrays nested deeper than this are refused: no scenario or sweep file needs more than
#: a few levels, and a deeper one (``x = [[[[...]]]]``) would exhaust the parser's recursion or ours.
MAX_NESTING = 32


class TomlTooDeep(ValueError):
    """A TOML text nests tables or arrays deeper than :data:`MAX_NESTING`."""


def loads_toml(text: str) -> dict:
    """``tomllib.loads``, with a nesting too deep refused as :class:`TomlTooDeep` (a ValueError)
    instead of a RecursionError in the parser, or later in a check that walks the data."""
    try:
        data = tomllib.loads(text)
    except RecursionError:
        raise TomlTooDeep(f"tables or arrays nested too deeply: expected at most {MAX_NESTING} levels") from None
    stack: list[tuple[Any, int]] = [(data, 1)]
    while stack:
        value, depth = stack.pop()
        if depth > MAX_NESTING:
            raise TomlTooDeep(f"tables or arrays nested more than {MAX_NESTING} levels deep: expected at most "
                              f"{MAX_NESTING}")
        children = value.values() if isinstance(value, dict) else value if isinstance(value, list) else ()
        stack.extend((c, depth + 1) for c in children if isinstance(c, (dict, list)))
    return data


def read_toml(path: Path, problems: list[str]) -> dict | None:
    """A TOML file's data, or None with the reason appended to ``problems``. A UTF-8 byte order
    mark (some Windows editors write one) is dropped: tomllib would call line 1 broken."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        problems.append(f"not a UTF-8 text file: {exc}")
        return None
    except OSError as exc:
        problems.append(f"{path}: cannot be read ({exc.strerror or exc})")
        return None
    try:
        return loads_toml(text)
    except tomllib.TOMLDecodeError as exc:
        dup = _duplicate_key(text) if "overwrite a value" in str(exc) else None
        problems.append(f"broken TOML: {exc}" + (f": {dup}" if dup else ""))
        return None
    except TomlTooDeep as exc:
        problems.append(f"refused TOML: {exc}")
        return None


_HEADER = re.compile(r"^\s*(\[\[?)\s*([^\]]+?)\s*\]\]?\s*(#.*)?$")
_ASSIGN = re.compile(r"^\s*([A-Za-z0-9_\-.\s\"']+?)\s*=")


def _duplicate_key(text: str) -> str | None:
    """Which key a TOML text defines twice, for the message (tomllib only gives a position).

    A line-by-line reading of headers and ``key =`` lines: enough for the files people write;
    None when it finds nothing (the parser's own message then stands alone)."""
    def norm(key: str) -> str:
        return ".".join(part.strip().strip("\"'") for part in key.split("."))

    seen: dict[str, int] = {}
    table = ""
    in_string = False
    for lineno, line in enumerate(text.splitlines(), 1):
        was_in_string = in_string
        if (line.count('"""') + line.count("'''")) % 2:
            in_string = not in_string
        if was_in_string:
            continue
        m = _HEADER.match(line)
        if m:
            table = norm(m.group(2))
            if m.group(1) == "[[":   # a new element of an array of tables: its keys start afresh
                seen = {k: v for k, v in seen.items() if not k.startswith(table + ".")}
            continue
        m = _ASSIGN.match(line)
        if m:
            key = f"{table}.{norm(m.group(1))}" if table else norm(m.group(1))
            if key in seen:
                return f"key {key!r} is set twice (lines {seen[key]} and {lineno})"
            seen[key] = lineno
    return None
