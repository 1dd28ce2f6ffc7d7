"""Open Simulation Platform import: ``run``, ``check`` and ``export-ssp`` accept an ``OspSystemStructure.xml``.

:func:`load_data` translates the configuration libcosim (and cosim-cli, Kopl) runs into the
scenario data a TOML file gives, so every ``check`` rule applies unchanged:

==================================  ==================================================================
OspSystemStructure.xml              scenario
==================================  ==================================================================
``StartTime``, ``EndTime``          ``start``, ``stop`` (``--stop`` wins; one of the two is required)
``BaseStepSize``                    ``step`` (libcosim's default 0.1 s when absent)
``Algorithm`` ``fixedStep``         ``algorithm = "jacobi"``: libcosim's fixed-step algorithm, every
                                    simulator steps on the others' outputs of the previous step
                                    (``--algorithm gauss-seidel`` overrides)
``Simulator name source stepSize``  a component; ``step_multiple`` = stepSize / BaseStepSize (a whole
                                    number); a name that is not an identifier (``Ship Dynamics``)
                                    becomes one (``Ship_Dynamics``)
``InitialValues``                   ``parameters`` or, for an input, a fixed input value
``VariableConnection``              a connection, its direction from the variables' causalities
``VariableGroupConnection``         one connection per pair of variables of the two groups, read
                                    from the ``<modelName>_OspModelDescription.xml`` beside each FMU
                                    (or beside the configuration), checked as OSP-IS says: the same
                                    group type, the same number of variables, equal units
``LinearTransformation``            a function between ``SignalConnection``s: one connection from the
                                    variable into its ``in`` to each variable its ``out`` feeds, with
                                    ``factor`` and ``offset`` (libcosim: offset + factor * in)
==================================  ==================================================================

Refused, each with its own message: the functions ``Sum`` and ``VectorSum`` and signal group
connections, the ``ecco`` algorithm, sources that are not files beside the
configuration. Unconnected inputs keep their FMU start values, as in libcosim.
"""
from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any
from urllib.parse import unquote, urlparse

from orchestration.formats.osp_md import (Group, OspModelDescriptionError, all_names, find_group, local, md_path,
                                           pair_groups, read_groups)
from orchestration.fmi.describe import DescribeError, Interface, read_fmu

ROOT = "OspSystemStructure"
DEFAULT_STEP = 0.1          # libcosim's base step when the configuration gives none [s]
_IDENT = re.compile(r"[^A-Za-z0-9_]")
_VAR = re.compile(r"^[A-Za-z_][A-Za-z0-9_.]*(\[[0-9]+\])?$")


def _children(el: ET.Element | None, name: str) -> list[ET.Element]:
    return [c for c in (el if el is not None else []) if local(c.tag) == name]


def _child(el: ET.Element | None, name: str) -> ET.Element | None:
    found = _children(el, name)
    return found[0] if found else None


def _number(el: ET.Element | None, what: str, where: str, problems: list[str]) -> float | None:
    if el is None:
        return None
    try:
        return float((el.text or "").strip())
    except ValueError:
        problems.append(f"{where}: <{what}>: expected a number of seconds, got {el.text!r}")
        return None


def component_name(simulator: str, taken: set[str]) -> str:
    """A scenario component name for an OSP simulator name (spaces and other characters become
    ``_``; a clash gets a suffix)."""
    base = _IDENT.sub("_", simulator.strip()) or "simulator"
    if not (base[0].isalpha() or base[0] == "_"):
        base = "_" + base
    name, k = base, 1
    while name in taken:
        k += 1
        name = f"{base}_{k}"
    return name


class _Config:
    """What the translation needs about every simulator while the connections are read."""

    def __init__(self, path: Path, problems: list[str]):
        self.path, self.problems = path, problems
        self.file = path.name
        self.ids: dict[str, str] = {}             # simulator name -> component name
        self.itfs: dict[str, Interface] = {}      # simulator name -> interface (readable FMUs)
        self.groups: dict[str, dict[str, Group] | None] = {}   # simulator -> groups (None: no OSP MD)
        self.md_looked: dict[str, str] = {}       # simulator -> where its OSP MD was looked for
        self.no_stop = ""                         # why the configuration has no stop time (no <EndTime>)

    def ref(self, sim: str, var: str, where: str) -> str | None:
        """"component.variable" of a simulator's variable, or None (reported)."""
        if sim not in self.ids:
            self.problems.append(f"{where}: unknown simulator {sim!r}; simulators: {', '.join(self.ids) or '(none)'}")
            return None
        if not _VAR.match(var):
            self.problems.append(f"{where}: variable name {var!r} of simulator {sim!r}: this master references "
                                 f"variables named with letters, digits, '_', '.' and one trailing [index]")
            return None
        return f"{self.ids[sim]}.{var}"

    def causality(self, sim: str, var: str) -> str:
        itf = self.itfs.get(sim)
        v = itf.variables.get(var) if itf is not None else None
        return v.causality if v is not None else ""

    def unit_of(self, sim: str):
        itf = self.itfs.get(sim)
        return lambda var: (itf.variables[var].unit if itf is not None and var in itf.variables else "")


def load_data(path: str | Path, problems: list[str], stop: float | None = None,
              notes: list[str] | None = None) -> tuple[dict | None, Path | None]:
    """Scenario data of an OspSystemStructure.xml and the folder its FMU paths are relative to;
    every problem found is appended to ``problems``. ``stop``: the run's stop time (``--stop``),
    which replaces the configuration's ``EndTime``; without either, the data's stop is None and
    ``notes`` gets the line that says so (checking needs no stop time, running does)."""
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, LookupError, ValueError) as exc:   # also an unknown declared encoding
        problems.append(f"{path.name}: broken XML ({exc})")
        return None, None
    if local(root.tag) != ROOT:
        problems.append(f"{path.name}: expected the root element <{ROOT}>, got <{local(root.tag)}>")
        return None, None
    # Absolute: a simulator's source is relative to the configuration's folder, and the paths
    # it names are not joined to that folder a second time (osp/osp/x.fmu from `check osp/...xml`).
    cfg = _Config(path.absolute(), problems)
    data: dict[str, Any] = {"title": f"OSP configuration {path.name}",
                            "simulation": _simulation(root, cfg, stop)}
    base_step = data["simulation"].get("step", DEFAULT_STEP)
    data["components"] = _simulators(root, cfg, base_step)
    data["connections"] = _connections(root, cfg)
    if cfg.no_stop:
        (notes if notes is not None else problems).append(cfg.no_stop)
    return data, path.parent


def _simulation(root: ET.Element, cfg: _Config, stop: float | None) -> dict[str, Any]:
    """[simulation] from StartTime, EndTime (or ``stop``), BaseStepSize and Algorithm."""
    sim: dict[str, Any] = {}
    start = _number(_child(root, "StartTime"), "StartTime", cfg.file, cfg.problems)
    sim["start"] = start if start is not None else 0.0
    end = _number(_child(root, "EndTime"), "EndTime", cfg.file, cfg.problems)
    if stop is not None:
        sim["stop"] = float(stop)
    elif end is not None:
        sim["stop"] = end
    else:
        # Not a problem of the file (libcosim runs it until told to stop): `check` notes it, and
        # only `run` requires the time (master/api.py); the scenario parser does not report it.
        cfg.no_stop = f"{cfg.file}: no stop time: expected --stop T (the configuration has no <EndTime>)"
        sim["stop"] = None
    step = _number(_child(root, "BaseStepSize"), "BaseStepSize", cfg.file, cfg.problems)
    sim["step"] = step if step is not None else DEFAULT_STEP
    algo = _child(root, "Algorithm")
    name = (algo.text or "").strip() if algo is not None else "fixedStep"
    if name != "fixedStep":
        cfg.problems.append(f"{cfg.file}: <Algorithm>{name}</Algorithm>: expected fixedStep (libcosim's fixed-step "
                            f"algorithm; 'ecco' and others are not supported)")
    sim["algorithm"] = "jacobi"
    return sim


def _source(src: str, cfg: _Config, where: str) -> Path | None:
    """The FMU file a simulator's ``source`` names: a path relative to the configuration, or a
    ``file:`` URI."""
    if not src:
        cfg.problems.append(f"{where}: no source: expected source=\"<file>.fmu\"")
        return None
    u = urlparse(src)
    if u.scheme == "file":
        return Path(unquote(u.path))
    if u.scheme and len(u.scheme) > 1:
        cfg.problems.append(f"{where}: source {src!r}: expected a path to an FMU file beside the configuration "
                            f"(a {u.scheme}: URI is not supported)")
        return None
    p = Path(unquote(src))
    return p if p.is_absolute() else cfg.path.parent / p


def _simulators(root: ET.Element, cfg: _Config, base_step: float) -> dict[str, dict[str, Any]]:
    comps: dict[str, dict[str, Any]] = {}
    sims = _child(root, "Simulators")
    if sims is None:
        cfg.problems.append(f"{cfg.file}: no <Simulators>: expected at least one <Simulator>")
        return comps
    for el in _children(sims, "Simulator"):
        name = el.get("name", "")
        where = f"{cfg.file}: simulator {name!r}"
        if name in cfg.ids:
            cfg.problems.append(f"{where}: the name is used twice: expected unique simulator names")
            continue
        cid = component_name(name, set(cfg.ids.values()))
        cfg.ids[name] = cid
        fmu = _source(el.get("source", ""), cfg, where)
        if fmu is None:
            continue
        entry: dict[str, Any] = {"fmu": str(fmu)}
        m = _step_multiple(el.get("stepSize"), base_step, where, cfg.problems)
        if m is not None:
            entry["step_multiple"] = m
        comps[cid] = entry
        if fmu.is_file():
            try:
                cfg.itfs[name] = itf = read_fmu(fmu)
            except DescribeError:
                itf = None     # check reports it with the component's name
            if itf is not None:
                _model_description(name, fmu, itf, cfg)
        _initial_values(el, entry, cfg.itfs.get(name), where, cfg.problems)
    return comps


def _step_multiple(text: str | None, base: float, where: str, problems: list[str]) -> int | None:
    """stepSize / BaseStepSize as a whole number (libcosim's decimation factor)."""
    if text is None:
        return None
    try:
        step = float(text)
    except ValueError:
        problems.append(f"{where}: stepSize: expected a number of seconds, got {text!r}")
        return None
    ratio = step / base if base > 0 else 0.0
    m = round(ratio)
    if m < 1 or abs(ratio - m) > 1e-9 * max(1.0, ratio):
        problems.append(f"{where}: stepSize {step:g} s: expected a whole multiple of BaseStepSize {base:g} s, "
                        f"got {ratio:g} times it")
        return None
    return int(m)


def _model_description(name: str, fmu: Path, itf: Interface, cfg: _Config) -> None:
    """The simulator's OSP model description, if there is one (beside the FMU or the configuration)."""
    looked = f"{itf.model_name}_OspModelDescription.xml beside {fmu.name} or {cfg.file}"
    cfg.md_looked[name] = looked
    p = md_path(fmu, itf.model_name, cfg.path.parent)
    if p is None:
        cfg.groups[name] = None
        return
    try:
        cfg.groups[name] = read_groups(p)
    except OspModelDescriptionError as exc:
        cfg.problems.append(f"{cfg.file}: simulator {name!r}: {exc}")
        cfg.groups[name] = {}


_TYPES = {"Real": float, "Integer": int, "Boolean": None, "String": str}


def _initial_values(el: ET.Element, entry: dict[str, Any], itf: Interface | None, where: str,
                    problems: list[str]) -> None:
    """<InitialValues>: a parameter's value, or a fixed value of an input."""
    for iv in _children(_child(el, "InitialValues"), "InitialValue"):
        var = iv.get("variable", "")
        typed = next(iter(iv), None)
        if typed is None or local(typed.tag) not in _TYPES:
            problems.append(f"{where}: initial value of {var!r}: expected a <Real>, <Integer>, <Boolean> or <String> "
                            f"element")
            continue
        kind, text = local(typed.tag), typed.get("value", "")
        try:
            if kind == "Boolean":
                value: Any = {"true": True, "1": True, "false": False, "0": False}[text.strip()]
            else:
                value = _TYPES[kind](text)
        except (ValueError, KeyError):
            problems.append(f"{where}: initial value of {var!r}: expected a {kind} value, got {text!r}")
            continue
        v = itf.variables.get(var) if itf is not None else None
        if v is not None and v.causality not in ("parameter", "input"):
            problems.append(f"{where}: initial value of {var!r}: it is {'an' if v.causality[0] in 'aeiou' else 'a'} "
                            f"{v.causality}; this master sets parameters and inputs only")
            continue
        table = "inputs" if v is not None and v.causality == "input" else "parameters"
        entry.setdefault(table, {})[var] = value


def _connections(root: ET.Element, cfg: _Config) -> list[dict[str, Any]]:
    """[[connections]] from the variable and variable-group connections."""
    out: list[dict[str, Any]] = []
    conns = _child(root, "Connections")
    linear = _functions(root, cfg)
    signals: dict[str, dict[str, list[tuple[str, str]]]] = {name: {"in": [], "out": []} for name in linear}
    for el in (conns if conns is not None else []):
        kind = local(el.tag)
        if kind == "VariableConnection":
            ends = [(v.get("simulator", ""), v.get("name", "")) for v in _children(el, "Variable")]
            where = f"{cfg.file}: VariableConnection " + " -- ".join(f"{s}.{n}" for s, n in ends)
            if len(ends) == 2:
                out += _pair(cfg, ends[0], ends[1], where)
        elif kind == "VariableGroupConnection":
            out += _group_connection(el, cfg)
        elif kind == "SignalConnection":
            _signal(el, cfg, signals)
        elif kind == "SignalGroupConnection":
            cfg.problems.append(f"{cfg.file}: {kind} (to a function) is not supported")
    for name, (factor, offset) in linear.items():
        out += _through(cfg, name, signals[name], factor, offset)
    return out


def _functions(root: ET.Element, cfg: _Config) -> dict[str, tuple[float, float]]:
    """The LinearTransformation functions by name: (factor, offset), libcosim's defaults 1 and 0.
    Sum and VectorSum are refused (no connection of ours adds two sources)."""
    out: dict[str, tuple[float, float]] = {}
    for el in list(_child(root, "Functions") or []):
        kind, name = local(el.tag), el.get("name", "")
        if kind != "LinearTransformation":
            cfg.problems.append(f"{cfg.file}: function {kind} {name!r} is not supported (LinearTransformation is): "
                                f"insert an FMU that computes it instead")
            continue
        try:
            out[name] = (float(el.get("factor", "1")), float(el.get("offset", "0")))
        except ValueError:
            cfg.problems.append(f"{cfg.file}: LinearTransformation {name!r}: factor and offset expected numbers, "
                                f"got factor={el.get('factor')!r} offset={el.get('offset')!r}")
    return out


def _signal(el: ET.Element, cfg: _Config, signals: dict[str, dict[str, list[tuple[str, str]]]]) -> None:
    """One SignalConnection: a variable to a function's ``in``, or its ``out`` to a variable."""
    var, sig = _child(el, "Variable"), _child(el, "Signal")
    if var is None or sig is None:
        cfg.problems.append(f"{cfg.file}: SignalConnection expected a <Variable> and a <Signal>")
        return
    fn, io = sig.get("function", ""), sig.get("name", "")
    end = (var.get("simulator", ""), var.get("name", ""))
    where = f"{cfg.file}: SignalConnection {end[0]}.{end[1]} -- {fn}.{io}"
    if fn not in signals:
        cfg.problems.append(f"{where}: no LinearTransformation function {fn!r}; functions: "
                            f"{', '.join(signals) or '(none)'}")
    elif io not in ("in", "out"):
        cfg.problems.append(f"{where}: a LinearTransformation's signals are 'in' and 'out', got {io!r}")
    else:
        signals[fn][io].append(end)


def _through(cfg: _Config, name: str, ends: dict[str, list[tuple[str, str]]], factor: float,
             offset: float) -> list[dict[str, Any]]:
    """The connections through one LinearTransformation: its one source to each destination, with
    ``factor`` and ``offset`` (the value libcosim computes: offset + factor * in)."""
    where = f"{cfg.file}: LinearTransformation {name!r}"
    if len(ends["in"]) != 1 or not ends["out"]:
        cfg.problems.append(f"{where}: expected one SignalConnection into 'in' and at least one out of 'out', got "
                            f"{len(ends['in'])} and {len(ends['out'])}")
        return []
    src = cfg.ref(*ends["in"][0], where)
    out = []
    for end in ends["out"]:
        dst = cfg.ref(*end, where)
        if src is not None and dst is not None:
            out.append({"from": src, "to": dst, "factor": factor, "offset": offset})
    return out


def _pair(cfg: _Config, a: tuple[str, str], b: tuple[str, str], where: str) -> list[dict[str, Any]]:
    """One connection between two variables; the source is the output (libcosim: A if A is an
    output or a calculated parameter, else B)."""
    ra, rb = cfg.ref(*a, where), cfg.ref(*b, where)
    if ra is None or rb is None:
        return []
    if cfg.causality(*a) in ("output", "calculatedParameter"):
        return [{"from": ra, "to": rb}]
    return [{"from": rb, "to": ra}]


def _group_connection(el: ET.Element, cfg: _Config) -> list[dict[str, Any]]:
    ends = [(v.get("simulator", ""), v.get("name", "")) for v in _children(el, "VariableGroup")]
    where = f"{cfg.file}: VariableGroupConnection " + " -- ".join(f"{s}:{n!r}" for s, n in ends)
    if len(ends) != 2:
        return []
    found = []
    for sim, gname in ends:
        if sim not in cfg.ids:
            cfg.problems.append(f"{where}: unknown simulator {sim!r}; simulators: {', '.join(cfg.ids) or '(none)'}")
            return []
        if sim not in cfg.groups:
            return []          # its FMU could not be read: reported with the component
        groups = cfg.groups[sim]
        if groups is None:
            cfg.problems.append(f"{where}: simulator {sim!r} has no OSP model description (looked for "
                                f"{cfg.md_looked[sim]}), so its group {gname!r} is unknown")
            return []
        g = find_group(groups, gname)
        if g is None:
            cfg.problems.append(f"{where}: simulator {sim!r} has no variable group {gname!r}; its groups: "
                                f"{', '.join(all_names(groups)) or '(none)'}")
            return []
        found.append(g)
    (sa, _), (sb, _) = ends
    out: list[dict[str, Any]] = []
    for va, vb in pair_groups(found[0], found[1], where, cfg.problems, cfg.unit_of(sa), cfg.unit_of(sb)):
        out += _pair(cfg, (sa, va), (sb, vb), where)
    return out


__all__ = ["ROOT", "component_name", "load_data"]
