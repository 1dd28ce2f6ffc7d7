"""The command line's values: ``--set`` values, ``--swap`` and ``--map`` pairs, parsed into what
the API takes (moved out of ``cli.py``, which had reached the house's 600-line limit)."""
from __future__ import annotations

import itertools
from typing import Any

from orchestration.errors import UsageError


#: Brackets a --set value may nest (an FMI 3 array has a few dimensions; deeper would exhaust the recursion).
MAX_SET_NESTING = 32


def _parse_value(text: str) -> Any:
    t = text.strip()
    depth = max(itertools.accumulate({"[": 1, "]": -1}.get(ch, 0) for ch in t), default=0)
    if depth > MAX_SET_NESTING:
        raise UsageError(f"--set: brackets nested {depth} deep: expected at most {MAX_SET_NESTING}")
    if t.lower() in ("true", "false"):
        return t.lower() == "true"
    if t.startswith("[") and t.endswith("]"):
        return [_parse_value(x) for x in _list_items(t[1:-1]) if x.strip()]
    try:
        return int(t)
    except ValueError:
        pass
    try:
        return float(t)
    except ValueError:
        pass
    if len(t) >= 2 and t[0] == t[-1] and t[0] in "\"'":
        return t[1:-1]            # a String parameter's text
    if t.isidentifier():
        return t                  # an enumeration item by name (checked against the FMU's items)
    raise UsageError(f"--set: expected a number, true/false, an enumeration item, a \"quoted text\" or [list], "
                     f"got {text!r}")


def _list_items(text: str) -> list[str]:
    """The items of a list's inside, split at the commas outside nested brackets: "[1, 0], [0, 1]"
    -> ["[1, 0]", " [0, 1]"] (an FMI 3 array of two dimensions: --set ss.A=[[1,0],[0,1]])."""
    items, depth, cur = [], 0, ""
    for ch in text:
        depth += {"[": 1, "]": -1}.get(ch, 0)
        if ch == "," and depth == 0:
            items.append(cur)
            cur = ""
        else:
            cur += ch
    if depth != 0:
        raise UsageError(f"--set: unbalanced brackets in [{text}]")
    return items + [cur]


def _parse_sets(items: list[str] | None) -> dict[str, Any]:
    out = {}
    for item in items or []:
        if "=" not in item:
            raise UsageError(f"--set: expected comp.param=value, got {item!r}")
        k, v = item.split("=", 1)
        out[k.strip()] = _parse_value(v)
    return out


def _parse_swaps(items: list[str] | None) -> dict[str, str]:
    out = {}
    for item in items or []:
        if "=" not in item:
            raise UsageError(f"--swap: expected COMP=PATH.fmu, got {item!r}")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def _parse_maps(items: list[str] | None, swaps: dict[str, str]) -> dict[str, dict[str, str]]:
    """``--map [COMP:]old=new,...`` -> component -> port map (master/portmap.py)."""
    from orchestration.master.portmap import parse_cli

    problems: list[str] = []
    maps = parse_cli(items, list(swaps), problems)
    if problems:
        raise UsageError("; ".join(problems))
    return maps
