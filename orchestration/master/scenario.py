"""Scenario files: TOML -> :class:`Scenario` (plain data), every problem collected.

A scenario is one closed loop, declared (never programmed)::

    [simulation]  start, stop, step, algorithm ("gauss-seidel" | "jacobi"), needs_state = false
    [components.NAME]  fmu = "registry_name" | "path/to/file.fmu", step_multiple = 1, needs_state = false,
                       interface = "co-simulation" | "model-exchange", feedthrough = {y = ["u"]},
                       solver = "cvode" | "euler", tolerance = 1e-6, max_step = (s)   (model exchange),
                       isolation = "none" | "process"   (its FMU in a helper process: master/isolated.py)
    [components.NAME.parameters]  name = value | [values]
    [components.NAME.inputs]      name = value | [values]   (fixed values of unconnected inputs)
    [[connections]]  from = "comp.var", to = "comp.var", delay = 0 | 1, initial = value | [values],
                     factor = f, offset = o | map = { source = target, ... }   (master/transforms.py)
    [output]  variables = ["comp.var", ...], interval = 1

Loading checks what can be checked without any model description: TOML syntax, known keys (with
the names that were available), types, finite positive times, integer step multiples, paths that
stay inside the project or the scenario's folder. ``structure.resolve`` checks the rest against the
FMUs' modelDescription.xml (or the Python blocks in no-FMI mode).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from orchestration.errors import ScenarioError, closest
from orchestration.fmi.channel import parse_isolation
from orchestration.fmi.describe import INTERFACES, InterfaceKind
from orchestration.master.fmupath import (WORKING_DIR, Root, _inside, command_line_problems, found_where, listed_folders,
                                          names_a_file, resolve_fmu, search_roots)
from orchestration.master.coupling import COUPLING_KEYS, Coupling, extrapolation_order, parse_coupling
from orchestration.master.kinds import ALGORITHMS, Algorithm
from orchestration.master.portmap import apply_maps
from orchestration.master.toml_read import read_toml
from orchestration.master.transforms import parse_spec
from orchestration.paths import FMU_DIR, PROJECT

#: The most base steps one run may take: 10^9 steps is hours of wall time even for the no-FMI
#: path, and keeps k*h exact in a double (t = t0 + k*h is computed from the integer k).
MAX_STEPS = 10**9
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
# "comp.var", a vector element "comp.x[3]", an FMI 3 array element "comp.A[1,2]" (1-based indices)
# A variable is a name (Modelica's dotted ones too) or a derivative as Modelica tools name it,
# ``der(x)`` / ``der(body.v)``, recordable since issue 25; either may end in an index.
_REF = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\.((?:der\([A-Za-z_][A-Za-z0-9_.]*(?:\[[0-9,\s]*\])?\)|[A-Za-z_][A-Za-z0-9_.]*)"
                  r"(\[\s*[0-9]+(\s*,\s*[0-9]+)*\s*\])?)$")

TOP_KEYS = ("simulation", "components", "connections", "output", "title", "description", "blocks",
            "fmu_path")
SIM_KEYS = ("start", "stop", "step", "algorithm", "needs_state") + COUPLING_KEYS
COMP_KEYS = ("fmu", "step_multiple", "parameters", "inputs", "description", "needs_state",
             "interface", "solver", "tolerance", "max_step", "max_events", "feedthrough", "isolation", "map")
SOLVER_KEYS = ("solver", "tolerance", "max_step", "max_events")   # how a model-exchange component is integrated
CONN_KEYS = ("from", "to", "delay", "initial", "factor", "offset", "map", "extrapolation")
OUT_KEYS = ("variables", "interval", "plot")


@dataclass
class Component:
    name: str
    fmu: str                      # as written in the file
    path: Path | None             # resolved .fmu path (None when unresolvable)
    registry_name: str | None     # set when `fmu` names a registered block
    step_multiple: int = 1
    parameters: dict[str, Any] = field(default_factory=dict)
    inputs: dict[str, Any] = field(default_factory=dict)
    needs_state: bool = False     # this component's FMU state is saved/restored (sweeps, rollback)
    refused_inputs: tuple[str, ...] = ()   # fixed inputs whose value was refused (reported already)
    interface: InterfaceKind | None = None  # None: co-simulation where offered
    solver: dict[str, Any] = field(default_factory=dict)   # the SOLVER_KEYS given (model exchange)
    block_hint: str = ""          # why an FMU that looks like one of this project's blocks is not taken as one
    feedthrough: dict[str, list[str]] = field(default_factory=dict)   # output -> inputs it depends on directly
    isolation: str = "none"       # "process": its FMU runs in a helper process (run --isolate: every one)
    found_in: str = ""            # where a searched FMU was found (master/fmupath.py), for `check`
    looked: str = ""              # where a searched FMU was looked for, when it was found nowhere
    map: dict[str, str] = field(default_factory=dict)   # the scenario's port name -> the FMU's (master/portmap.py)


@dataclass
class Connection:
    src: str                      # "comp.var" or "comp.var[i]"
    dst: str
    delay: int = 0
    initial: Any = None
    transform: dict[str, Any] | None = None   # {"factor", "offset"} or {"map"}: see master/transforms.py
    extrapolation: int | None = None          # Jacobi: its input's extrapolation order (None: [simulation]'s)


@dataclass
class Scenario:
    source: Path
    start: float
    stop: float
    step: float
    algorithm: Algorithm
    components: dict[str, Component]
    connections: list[Connection]
    output_variables: list[str] | None
    output_interval: int
    title: str = ""
    plot: list[str] | None = None   # ports drawn by `run`'s overview plot (default: the first recorded)
    needs_state: bool = False     # every component must support FMU state save/restore
    strict: bool = False          # refuse FMUs whose model description does not conform (--strict)
    # False when [simulation] gave no usable stop or step (reported already): the components,
    # connections and outputs are still checked against the FMUs, so one pass lists every problem,
    # but nothing that counts steps is, and the scenario never runs (stop and step are stand-ins).
    timed: bool = True
    # --record: variables recorded besides [output].variables (or, without it, every output)
    record: list[str] = field(default_factory=list)
    stop_note: str = ""           # why there is no stop time (an OSP configuration without <EndTime>)
    coupling: Coupling = field(default_factory=Coupling)   # [simulation]'s loop, retry, extrapolation keys
    blocks: tuple[str, ...] = ()  # the user's block files (``blocks = ["path"]``), resolved and registered

    def state_needed(self, name: str) -> str | None:
        """Where the scenario declares that component ``name`` needs state save/restore, or None."""
        if self.needs_state:
            return "[simulation].needs_state"
        c = self.components.get(name)
        return f"[components.{name}].needs_state" if c is not None and c.needs_state else None

    @property
    def n_steps(self) -> int:
        """Number of base steps from start to stop (:func:`tick_count`); 0 when not ``timed``."""
        if not self.timed:
            return 0
        return tick_count(self.start, self.stop, self.step)


def tick_count(start: float, stop: float, step: float) -> int:
    """Base ticks of ``step`` s from ``start`` to ``stop`` (t = t0 + k*h): the one place a span
    becomes a tick count. Rounded, not truncated (0.7 / 0.001 is 699.9999999999999); a stop off
    the grid goes to the nearest grid point (:func:`grid_problems` refuses it); a span that
    overflows (start = 1e308, stop = -1e308: reported by the parser already) counts 0."""
    n = (stop - start) / step
    return int(round(n)) if math.isfinite(n) else 0


def split_ref(ref: str) -> tuple[str, str] | None:
    """"comp.var[3]" -> ("comp", "var[3]"), "comp.A[1, 2]" -> ("comp", "A[1,2]"), or None if it is
    not of that form."""
    m = _REF.match(ref.strip()) if isinstance(ref, str) else None
    return (m.group(1), re.sub(r"\s", "", m.group(2))) if m else None


def _is_number(v: Any) -> bool:
    """An int or float that converts to a float (TOML integers have no size limit here)."""
    if not isinstance(v, (int, float)) or isinstance(v, bool):
        return False
    try:
        float(v)
    except OverflowError:
        return False
    return True


def _value_ok(v: Any) -> bool:
    """A number, a boolean, a text (String variables, enumeration items by name), a list of
    numbers and booleans, or nested lists of them (an FMI 3 array of two or more dimensions);
    whether it suits the variable's type and shape is checked against the FMU."""
    if isinstance(v, (bool, str)) or _is_number(v):
        return True
    return isinstance(v, list) and len(v) > 0 and all(_is_number(x) or isinstance(x, bool) or
                                                      (isinstance(x, list) and _value_ok(x)) for x in v)


def _check_keys(where: str, table: dict, allowed: tuple[str, ...], problems: list[str]) -> None:
    for k in table:
        if k not in allowed:
            close = closest(k, allowed)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            problems.append(f"{where}: unknown key {k!r}{hint}; allowed: {', '.join(allowed)}")


def parse(data: dict, source: Path, problems: list[str], fmu_dir: Path = FMU_DIR,
          trusted: frozenset[str] = frozenset(), base_dir: Path | None = None,
          fmu_path: Sequence[str | Path] = (), cwd_first: frozenset[str] = frozenset()) -> Scenario | None:
    """Build a Scenario from parsed TOML data, appending every problem to ``problems``.

    One parser per TOML table, in the file's order, so the problems are listed top to bottom.
    FMU paths of a TOML scenario are found on its search path (master/fmupath.py: its folder,
    ``fmu_path`` = the ``--fmu-path`` folders, its own ``fmu_path`` list, ``MARINE_FMU_PATH``,
    ``fmu_dir``); ``cwd_first`` components (``--swap`` paths) are looked for in the working
    directory first. Those of a translated one are relative to ``base_dir`` (an SSP's extraction
    folder, an OSP configuration's folder) and are not searched."""
    scen_dir = base_dir if base_dir is not None else source.parent
    if not isinstance(data, dict):
        problems.append("expected a TOML table at top level")
        return None
    if "sweep" in data and "simulation" not in data and "components" not in data:
        # A sweep file given where a scenario belongs: one message, not one per missing table.
        problems.append(f"expected a scenario file ([simulation], [components.NAME], ...), got a sweep file: "
                        f"run it with `sweep {source}` (`check` takes either)")
        return None
    _check_keys("top level", data, TOP_KEYS, problems)
    sim = _parse_simulation(data.get("simulation"), problems)
    blocks = _parse_blocks(data.get("blocks", []), scen_dir, problems)
    roots = None
    if base_dir is None:
        problems += command_line_problems(fmu_path)
        listed = listed_folders(data.get("fmu_path"), scen_dir, problems)
        roots = search_roots(scen_dir, fmu_path, listed, fmu_dir)
    comps = _parse_components(data.get("components"), scen_dir, fmu_dir, trusted, problems,
                              roots, cwd_first)
    conns = _parse_connections(data.get("connections", []), problems)
    out = _parse_output(data.get("output", {}), problems)
    timed = sim.stop is not None and sim.step is not None
    step = sim.step if sim.step is not None else 1.0        # stand-ins: an untimed scenario never runs
    stop = sim.stop if timed else sim.start + step
    return Scenario(source, sim.start, stop, step, sim.algorithm, comps, conns, out.variables,
                    out.interval, str(data.get("title", "")), needs_state=sim.needs_state, plot=out.plot,
                    timed=timed, coupling=sim.coupling, blocks=blocks)


def _parse_blocks(raw: Any, scen_dir: Path, problems: list[str]) -> tuple[str, ...]:
    """``blocks = ["path/to/my_block.py", ...]``: each file's block registered under its name
    (components.registry.load_user_block), so components may name it (docs/user-blocks.md)."""
    from components.registry import UserBlockError, load_user_block

    if not isinstance(raw, list) or not all(isinstance(b, str) and b for b in raw):
        problems.append(f"blocks: expected a list of paths to Python files with a block class, got {raw!r}")
        return ()
    out = []
    for spec in raw:
        path = Path(spec) if Path(spec).is_absolute() else scen_dir / spec
        if not _inside(path, [PROJECT.resolve(), scen_dir.resolve()]):
            problems.append(f"blocks: path {spec!r} resolves to {path.resolve()}, outside the project and the "
                            f"scenario's folder")
            continue
        try:
            load_user_block(path)
        except UserBlockError as exc:
            problems.append(f"blocks: {exc}")
            continue
        out.append(str(path.resolve()))
    return tuple(out)


@dataclass
class _Simulation:
    """What [simulation] gave; ``stop``/``step`` are None where they were missing or unusable."""
    start: float = 0.0
    stop: float | None = None
    step: float | None = None
    algorithm: Algorithm = "gauss-seidel"
    needs_state: bool = False
    coupling: Coupling = field(default_factory=Coupling)


def _parse_simulation(sim: Any, problems: list[str]) -> _Simulation:
    """[simulation]: finite times, a positive step, stop on the step grid, the algorithm."""
    out = _Simulation()
    if not isinstance(sim, dict):
        problems.append("missing [simulation] table (start, stop, step)")
        sim = {}
    _check_keys("[simulation]", sim, SIM_KEYS, problems)
    for key in ("start", "stop", "step"):
        # None (TOML has no null) is a translated file's key whose reader said why it is missing.
        if sim.get(key) is None:
            if key != "start" and key not in sim:
                problems.append(f"[simulation]: missing {key!r}")
            continue
        v = sim[key]
        if not _is_number(v) or not math.isfinite(float(v)):
            problems.append(f"[simulation].{key}: expected a finite number of seconds, got {v!r}")
            continue
        v = float(v)
        if key == "step" and v <= 0:
            problems.append(f"[simulation].step: expected a step > 0 s, got {v!r}")
            continue
        setattr(out, key, v)
    start, stop, step = out.start, out.stop, out.step
    if stop is not None and stop <= start:
        problems.append(f"[simulation].stop: expected stop > start ({start}), got {stop!r}")
    if step is not None and stop is not None and stop > start:
        grid = grid_problems(start, stop, step, "[simulation]")
        problems += grid
        if grid and not (stop - start) / step <= MAX_STEPS:
            out.stop = None   # nothing later may count the steps (n_steps would not fit)
    if "algorithm" in sim:
        out.algorithm = sim["algorithm"]
        if out.algorithm not in ALGORITHMS:
            problems.append(f"[simulation].algorithm: expected one of {ALGORITHMS}, got {out.algorithm!r}")
    out.needs_state = _flag(sim, "[simulation]", problems)
    out.coupling = parse_coupling(sim, problems, out.step)
    return out


def grid_problems(start: float, stop: float, step: float, where: str) -> list[str]:
    """Refuses a stop time that is not on the step grid t0 + k*h, or more than ``MAX_STEPS``
    base steps away (``where`` names the setting)."""
    n = (stop - start) / step
    if not n <= MAX_STEPS:
        return [f"{where}: stop - start = {stop - start:g} s is {n:.3g} steps of {step:g} s, more than the limit "
                f"of {MAX_STEPS:.0e} base steps; expected a shorter run or a larger step"]
    if abs(n - round(n)) > 1e-6 * max(1.0, n):
        return [f"{where}: stop - start = {stop - start} s is not a whole number of steps of {step} s"]
    return []


def _flag(table: dict, where: str, problems: list[str]) -> bool:
    """``needs_state`` of a table: a boolean, default false."""
    v = table.get("needs_state", False)
    if not isinstance(v, bool):
        problems.append(f"{where}.needs_state: expected true or false, got {v!r}")
        return False
    return v


def _parse_components(raw: Any, scen_dir: Path, fmu_dir: Path, trusted: frozenset[str],
                      problems: list[str], roots: list[Root] | None = None,
                      cwd_first: frozenset[str] = frozenset()) -> dict[str, Component]:
    """Every [components.NAME] table; a table that is not a table is reported and skipped."""
    comps: dict[str, Component] = {}
    if not isinstance(raw, dict) or not raw:
        problems.append("missing [components.NAME] tables: a scenario needs at least one component")
        raw = {}
    for name, c in raw.items():
        mine = roots
        if roots is not None and name in cwd_first:
            mine = [Root(Path.cwd(), WORKING_DIR)] + roots
        comp = _parse_component(name, c, scen_dir, fmu_dir, trusted, problems, mine)
        if comp is not None:
            comps[name] = comp
    return comps


def _parse_component(name: str, c: Any, scen_dir: Path, fmu_dir: Path, trusted: frozenset[str],
                     problems: list[str], roots: list[Root] | None = None) -> Component | None:
    """[components.NAME]: its FMU, step multiple, parameters, fixed inputs and state flag."""
    where = f"[components.{name}]"
    if not _NAME.match(name):
        problems.append(f"{where}: component name {name!r} must be an identifier (letters, digits, _)")
    if not isinstance(c, dict):
        problems.append(f"{where}: expected a table, got {type(c).__name__}")
        return None
    _check_keys(where, c, COMP_KEYS, problems)
    path, reg = None, None
    if "fmu" not in c:
        problems.append(f"{where}: missing 'fmu' (a registry name such as 'lag', or a path to a .fmu)")
    else:
        path, reg, problem = resolve_fmu(c["fmu"], scen_dir, fmu_dir, trusted, roots)
        if problem:
            problems.append(f"{where}.fmu: {problem}")
        found, looked = found_where(c["fmu"], path, roots) if roots is not None and not problem else ("", "")
    m = c.get("step_multiple", 1)
    if not isinstance(m, int) or isinstance(m, bool) or m < 1:
        problems.append(f"{where}.step_multiple: expected a positive integer, got {m!r}")
        m = 1
    # A refused value is reported here and left out, so that resolving never meets it.
    params = {}
    for k, v in _subtable(c, "parameters", where, problems).items():
        if _value_ok(v):
            params[k] = v
        else:
            problems.append(f"{where}.parameters.{k}: expected a number, a boolean, a text or a list of numbers, got {v!r}")
    inputs, refused = {}, []
    for k, v in _subtable(c, "inputs", where, problems).items():
        if _value_ok(v):
            inputs[k] = v
        else:
            problems.append(f"{where}.inputs.{k}: expected a number, a boolean, a text or a list of numbers, got {v!r}")
            refused.append(k)
    needs = _flag(c, where, problems)
    interface, solver = _parse_integration(c, where, problems)
    if "fmu" not in c:
        found, looked = "", ""
    elif reg is not None and not names_a_file(c["fmu"]):
        found = "a block of this project"
    return Component(name, c.get("fmu", ""), path, reg, m, params, inputs, needs, tuple(refused), interface, solver,
                     feedthrough=_parse_feedthrough(c, where, problems), isolation=parse_isolation(c, where, problems),
                     found_in=found, looked=looked)


def _parse_feedthrough(c: dict, where: str, problems: list[str]) -> dict[str, list[str]]:
    """``feedthrough = {y = ["u"], z = []}``: the inputs each output depends on directly, for an
    FMU that does not declare them (FMI 1.0); whether the names exist is the structure's check."""
    raw = c.get("feedthrough", {})
    if not isinstance(raw, dict):
        problems.append(f"{where}.feedthrough: expected a table output = [inputs], got {raw!r}")
        return {}
    out = {}
    for k, v in raw.items():
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            problems.append(f"{where}.feedthrough.{k}: expected a list of input names (maybe empty), got {v!r}")
            continue
        out[k] = v
    return out


def _parse_integration(c: dict, where: str, problems: list[str]) -> tuple[InterfaceKind | None, dict[str, Any]]:
    """``interface`` and the model-exchange solver keys; the ones that are wrong are reported and
    left out (whether the FMU offers the interface is the structure's check)."""
    from orchestration.fmi.model_exchange import SolverSettings, SolverSettingsError

    interface = c.get("interface")
    if interface is not None and interface not in INTERFACES:
        problems.append(f"{where}.interface: expected one of {', '.join(map(repr, INTERFACES))}, got {interface!r}")
        interface = None
    solver: dict[str, Any] = {}
    for key in SOLVER_KEYS:
        if key not in c:
            continue
        try:
            SolverSettings(**{key: c[key]})
        except SolverSettingsError as exc:
            problems.append(f"{where}.{exc}")
            continue
        solver[key] = c[key]
    return interface, solver


def _subtable(c: dict, key: str, where: str, problems: list[str]) -> dict:
    v = c.get(key, {})
    if not isinstance(v, dict):
        problems.append(f"{where}.{key}: expected a table, got {type(v).__name__}")
        return {}
    return v


def _parse_connections(raw: Any, problems: list[str]) -> list[Connection]:
    """Every [[connections]] entry; entries whose ends are unusable are reported and dropped."""
    if not isinstance(raw, list):
        problems.append("connections: expected an array of tables [[connections]]")
        raw = []
    conns = [_parse_connection(i, c, problems) for i, c in enumerate(raw)]
    return [c for c in conns if c is not None]


def _parse_connection(i: int, c: Any, problems: list[str]) -> Connection | None:
    """One [[connections]] entry: 'from' and 'to' references, delay 0 or 1, its initial value."""
    where = f"connection #{i + 1}"
    if not isinstance(c, dict):
        problems.append(f"{where}: expected a table with 'from' and 'to'")
        return None
    _check_keys(where, c, CONN_KEYS, problems)
    src, dst = c.get("from"), c.get("to")
    where = f"{where} ({src} -> {dst})"
    ok = True
    for key, ref in (("from", src), ("to", dst)):
        if ref is None:
            problems.append(f"{where}: missing {key!r}")
            ok = False
        elif split_ref(ref) is None:
            problems.append(f"{where}: {key} = {ref!r} is not of the form 'component.variable'")
            ok = False
    delay = c.get("delay", 0)
    if delay not in (0, 1) or isinstance(delay, bool):
        problems.append(f"{where}: delay expected 0 or 1 (base steps), got {delay!r}")
        delay = 0
    initial = c.get("initial")
    if initial is not None and (not _value_ok(initial) or isinstance(initial, str)):   # a delayed edge moves numbers
        problems.append(f"{where}: initial expected a number or a list of numbers, got {initial!r}")
        initial = None   # reported; resolving goes on with the default so no follow-on problem appears
    if c.get("initial") is not None and delay == 0:
        problems.append(f"{where}: 'initial' only applies to a delayed connection (delay = 1)")
    transform = parse_spec(c, where, problems)
    order = extrapolation_order(c, where, problems, 0) if "extrapolation" in c else None
    return Connection(src.strip(), dst.strip(), delay, initial, transform, order) if ok else None


@dataclass
class _Output:
    variables: list[str] | None = None
    interval: int = 1
    plot: list[str] | None = None


def _parse_output(out: Any, problems: list[str]) -> _Output:
    """[output]: the recorded variables, the recording interval, the plotted ports."""
    res = _Output()
    if not isinstance(out, dict):
        problems.append("[output]: expected a table")
        out = {}
    _check_keys("[output]", out, OUT_KEYS, problems)
    if "variables" in out:
        variables = out["variables"]
        if not isinstance(variables, list) or not all(isinstance(v, str) for v in variables):
            problems.append(f"[output].variables: expected a list of 'component.variable' strings, got {variables!r}")
        else:
            for v in variables:
                if split_ref(v) is None:
                    problems.append(f"[output].variables: {v!r} is not of the form 'component.variable'")
            # A refused reference is left out once reported: the structure resolves the rest.
            res.variables = [v for v in variables if split_ref(v) is not None]
    if "interval" in out:
        interval = out["interval"]
        if not isinstance(interval, int) or isinstance(interval, bool) or interval < 1:
            problems.append(f"[output].interval: expected a positive integer (base steps), got {interval!r}")
        else:
            res.interval = interval
    plot = out.get("plot")
    if plot is not None and (not isinstance(plot, list) or not all(isinstance(v, str) and split_ref(v) for v in plot)):
        problems.append(f"[output].plot: expected a list of 'component.port' strings, got {plot!r}")
        plot = None
    res.plot = plot
    return res


def load_raw(path: str | Path, problems: list[str], fmu_dir: Path = FMU_DIR,
             swaps: dict[str, str] | None = None, stop: float | None = None,
             algorithm: str | None = None, strict: bool = False, *, fmu_path: Sequence[str | Path] = (),
             maps: dict[str, dict[str, str]] | None = None) -> Scenario | None:
    """Read a scenario file, appending every problem found to ``problems``.

    ``swaps`` (component -> FMU path or registry name) replaces components' ``fmu`` entries, as
    ``--swap`` does, without editing the file. The format is told by the content (TOML, an SSP
    archive, an SSD beside its FMUs, an OSP configuration: ``formats/sniff.py``); ``stop`` is
    the stop time of a configuration that has none (OSP), ``algorithm`` replaces the file's,
    ``strict`` refuses FMUs whose model description does not conform (else a warning);
    ``fmu_path``: the ``--fmu-path`` folders (master/fmupath.py); ``maps``: a swapped component's
    port map, ``--map`` (master/portmap.py).
    """
    from orchestration.formats.sniff import TOML, folder_scenario, load_foreign, sniff

    path = Path(path)
    if path.is_dir() and folder_scenario(path) is not None:
        path = folder_scenario(path)
    if path.is_dir():
        problems.append(f"{path} is a folder, not a scenario file (expected a .toml, .ssp, .ssd or "
                        f"OspSystemStructure.xml file)")
        return None
    if not path.is_file():
        problems.append(f"no such scenario file: {path}")
        return None
    base_dir = None
    kind, root = sniff(path)
    notes: list[str] = []
    if kind != TOML:   # translated into the same scenario data a TOML file gives
        data, base_dir = load_foreign(path, kind, root, problems, stop=stop, notes=notes)
    else:
        data = read_toml(path, problems)
    if data is None:
        return None
    if algorithm is not None and isinstance(data, dict) and isinstance(data.get("simulation"), dict):
        data["simulation"]["algorithm"] = algorithm
    trusted, cwd_first = _swapped(data, swaps or {}, problems, base_dir is None)
    applied = apply_maps(data, {c: m for c, m in (maps or {}).items() if c in (swaps or {})}, problems)
    scen = parse(data, path, problems, fmu_dir, frozenset(trusted), base_dir, fmu_path, frozenset(cwd_first))
    if scen is not None:
        scen.strict = strict
        scen.stop_note = notes[0] if notes else ""
        for name, m in applied.items():
            if name in scen.components:
                scen.components[name].map = m
    if base_dir is not None and scen is not None:
        from orchestration.formats.ssp_read import recognise_blocks
        recognise_blocks(scen)      # this project's blocks among the SSP's FMUs (--no-fmi, strict checks)
    return scen


def _swapped(data: Any, swaps: dict[str, str], problems: list[str], searched: bool) -> tuple[set[str], set[str]]:
    """``--swap COMP=FMU``: each component's ``fmu`` entry replaced; returns the trusted paths (a
    translated scenario's) and the components whose relative path is looked for in the working
    directory first, then on the search path (``searched``: a TOML scenario's)."""
    trusted: set[str] = set()
    cwd_first: set[str] = set()
    for comp, fmu in swaps.items():
        comps = data.get("components") if isinstance(data, dict) else None
        if not isinstance(comps, dict) or comp not in comps:
            avail = ", ".join(comps) if isinstance(comps, dict) else "(none)"
            problems.append(f"--swap {comp}=...: no component {comp!r}; components: {avail}")
            continue
        if isinstance(comps[comp], dict):
            # A swapped-in path is given relative to the working directory, not the scenario; one
            # that is not there is looked for on the search path. It comes from the command line,
            # not from a file: it may be anywhere.
            relative = names_a_file(fmu) and not Path(fmu).is_absolute() and not Path(fmu).exists()
            if searched and relative:
                comps[comp]["fmu"] = fmu
                cwd_first.add(comp)
                continue
            comps[comp]["fmu"] = str(Path(fmu).resolve()) if names_a_file(fmu) else fmu
            trusted.add(comps[comp]["fmu"])
    return trusted, cwd_first


def load(path: str | Path, fmu_dir: Path = FMU_DIR) -> Scenario:
    """Read and check a scenario file; raises :class:`ScenarioError` listing every problem."""
    problems: list[str] = []
    scen = load_raw(path, problems, fmu_dir)
    if problems or scen is None:
        raise ScenarioError(problems or ["incomplete scenario"], str(path))
    return scen
