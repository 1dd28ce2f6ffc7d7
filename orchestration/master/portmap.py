"""A component's port map: the scenario's names for its ports -> the names its FMU has.

``map = {u = "Float64_continuous_input", y = "Float64_continuous_output"}`` in
``[components.NAME]`` (or ``--swap NAME=X.fmu --map u=...,y=...`` on the command line) lets a
scenario written for one FMU use another whose ports are named differently (a Simulink or
Modelica export): every use of ``NAME.u`` - connection ends, ``[parameters]``, ``[inputs]``,
``feedthrough``, ``[output]`` variables and plot, ``--set NAME.u=...`` - means the FMU's
``Float64_continuous_input``. A vector element follows its vector (``x[2]`` -> ``pos[2]``). The
results name the FMU's own variables (what it really is). :func:`apply_maps` rewrites the
scenario data once, before it is parsed, so every later check sees the FMU's names and reports
a wrong target as any unknown variable, with the closest names.
"""
from __future__ import annotations

import re
from typing import Any

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.]*$")
_INDEX = re.compile(r"^(.*?)(\[[0-9,\s]+\])$")


def rename(var: str, mapping: dict[str, str]) -> str:
    """A port name, or one element of it, through ``mapping``: "u" -> "in1", "x[2]" -> "pos[2]"."""
    if var in mapping:
        return mapping[var]
    m = _INDEX.match(var)
    if m and m.group(1) in mapping:
        return mapping[m.group(1)] + m.group(2)
    return var


def unrename(var: str, mapping: dict[str, str]) -> str:
    """The inverse of :func:`rename`: the FMU's name -> the scenario's."""
    return rename(var, {v: k for k, v in mapping.items()})


def check_map(raw: Any, where: str, problems: list[str]) -> dict[str, str]:
    """A map table ``{old = "new", ...}`` (``where``: "[components.NAME].map" or "--map NAME"):
    names to names, no target twice."""
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        problems.append(f"{where}: expected a table of port names, old = \"new\", got {raw!r}")
        return {}
    out: dict[str, str] = {}
    for k, v in raw.items():
        if not isinstance(v, str) or not _NAME.match(v) or not _NAME.match(k):
            problems.append(f"{where}: {k} = {v!r}: expected a port name = the name of one of the FMU's ports")
            continue
        if v in out.values():
            problems.append(f"{where}: {v!r} is the target of two names ({next(a for a, b in out.items() if b == v)} "
                            f"and {k}): expected one scenario name per FMU port")
            continue
        out[k] = v
    return out


def parse_cli(items: list[str] | None, swapped: list[str], problems: list[str]) -> dict[str, dict[str, str]]:
    """``--map [COMP:]old=new,old2=new2`` (repeatable) -> component -> map. Without ``COMP:`` the
    map belongs to the one ``--swap``; with several swaps each ``--map`` names its component."""
    out: dict[str, dict[str, str]] = {}
    for item in items or []:
        comp, _, pairs = item.partition(":") if ":" in item.split("=", 1)[0] else ("", "", item)
        if not comp:
            if len(swapped) != 1:
                problems.append(f"--map {item}: expected COMP:old=new with {len(swapped)} --swap options "
                                f"(the map belongs to one swapped component)" if swapped else
                                f"--map {item}: expected a --swap COMP=PATH.fmu for the map to apply to")
                continue
            comp = swapped[0]
        elif comp not in swapped:
            problems.append(f"--map {item}: {comp!r} is not swapped; expected one of: {', '.join(swapped) or '(no --swap)'}")
            continue
        for pair in (p.strip() for p in pairs.split(",") if p.strip()):
            old, eq, new = pair.partition("=")
            if not eq or not old.strip() or not new.strip():
                problems.append(f"--map {item}: expected old=new pairs separated by commas, got {pair!r}")
                continue
            out.setdefault(comp, {})[old.strip()] = new.strip()
    return out


def port_hint(comp: str, var: str, itf: Any, want: str) -> str:
    """The "did you mean" of a connection end the FMU has no variable for: a port of the
    causality the end needs first (an input for a ``to``), then any; where none is close by name
    and the FMU has one port of that causality only, that one, with the map that renames it."""
    from orchestration.errors import closest

    ports = itf.port_names(want)
    close = closest(var, ports) or closest(var, itf.port_names("output") + itf.port_names("input"))
    if close:
        return f" (did you mean {close[0]!r}?)"
    if len(ports) == 1 and _NAME.match(var):   # a name, not an element of one ("y[2]" of a scalar y)
        return (f" (its only {want} is {ports[0]!r}: for another FMU's names, map = {{{var} = \"{ports[0]}\"}} "
                f"in [components.{comp}])")
    return ""


def _ref(ref: Any, maps: dict[str, dict[str, str]]) -> Any:
    """"comp.var" through comp's map (anything else unchanged: the parser reports it)."""
    if not isinstance(ref, str) or "." not in ref:
        return ref
    comp, var = ref.strip().split(".", 1)
    return f"{comp}.{rename(var, maps[comp])}" if comp in maps else ref


def _keys(table: Any, mapping: dict[str, str]) -> Any:
    return {rename(k, mapping): v for k, v in table.items()} if isinstance(table, dict) else table


def apply_maps(data: dict, cli: dict[str, dict[str, str]], problems: list[str]) -> dict[str, dict[str, str]]:
    """Rewrite the scenario data through every component's map: the file's ``map`` key, or the
    command line's for a swapped component (a ``--swap`` replaces the FMU the file's map was
    written for: its ``--map``, possibly none, replaces that map). Returns the maps applied."""
    comps = data.get("components") if isinstance(data, dict) else None
    if not isinstance(comps, dict):
        return {}
    maps: dict[str, dict[str, str]] = {}
    for name, c in comps.items():
        if not isinstance(c, dict):
            continue
        raw = c.pop("map", None)
        m = check_map(cli[name], f"--map {name}", problems) if name in cli else \
            check_map(raw, f"[components.{name}].map", problems)
        if m:
            maps[name] = m
    for name, m in maps.items():
        c = comps[name]
        for key in ("parameters", "inputs"):
            if key in c:
                c[key] = _keys(c[key], m)
        if isinstance(c.get("feedthrough"), dict):
            c["feedthrough"] = {rename(k, m): [rename(x, m) if isinstance(x, str) else x for x in v]
                                if isinstance(v, list) else v for k, v in c["feedthrough"].items()}
    for conn in data.get("connections", []) if isinstance(data.get("connections"), list) else []:
        if isinstance(conn, dict):
            for end in ("from", "to"):
                if end in conn:
                    conn[end] = _ref(conn[end], maps)
    out = data.get("output")
    if isinstance(out, dict):
        for key in ("variables", "plot"):
            if isinstance(out.get(key), list):
                out[key] = [_ref(r, maps) for r in out[key]]
    return maps


__all__ = ["apply_maps", "check_map", "parse_cli", "port_hint", "rename", "unrename"]
