"""Scenario + interfaces -> :class:`SystemStructure`: everything resolved and checked, no FMU loaded.

Checks (all collected into one :class:`ScenarioError`): unknown components, variables and
parameters (with the names that were available), causality (an input used as a source, an output
driven twice), vector sizes, types and units of connections (an empty unit is "unspecified" and
matches anything), inputs left unconnected without a fixed value, FMUs the master cannot run, FMUs
without state save/restore where the scenario declares ``needs_state = true``, and
algebraic loops on the *variable*-level dependency graph (a plant-controller pair whose plant output
is state-only is not a loop; naming the components and variables of every real one).

The stepping schedule (Gauss-Seidel) is derived from the same graph: per base tick, phase A visits
the components in dependency order, setting the inputs its needed outputs feed through from and
getting its outputs (one batched set and one batched get per component in the usual case); phase
B sets the remaining (non-feedthrough) inputs and steps every component that is due. The
operations of initialisation mode (``init_ops``) follow the same order in both algorithms.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from orchestration.errors import closest
from orchestration.fmi.describe import (CO_SIMULATION, MODEL_EXCHANGE, DescribeError, Interface, InterfaceKind, Variable, from_block,
                                        read_fmu)
from orchestration.fmi.arrays import index_problem, sized
from orchestration.master import shapes
from orchestration.master.checks import (apply_block_declarations, block_parameter_problems, fixed_step_notes, interface_declarations,
                                         record_size_problems, stale_build_problem, state_problems,
                                         unused_input_problems, variable_step_problems)
from orchestration.master.kinds import Algorithm, PlanOp, SourceKind, StepEntry
from orchestration.master.portmap import port_hint, rename
from orchestration.master.loops import LoopPlan, coupling_schedule
from orchestration.master.ordering import feedthrough
from orchestration.master.megroups import MEGroup, model_exchange_groups, set_order
from orchestration.master.recorded import avail as _avail, plot_problems as _plot_problems, resolve_recorded as _resolve_recorded
from orchestration.master.scenario import SOLVER_KEYS, Component, Scenario, split_ref
from orchestration.master.transforms import element_transform
# the value rules (master/values.py), under the names this module has always used
from orchestration.master.values import EXCHANGED
from orchestration.master.values import connection_type_problem as _connection_type_problem
from orchestration.master.values import loop_value as _loop_value
from orchestration.master.values import model_exchange_strings as _model_exchange_strings
from orchestration.master.values import not_exchanged as _not_exchanged
from orchestration.master.values import parameter_value as _parameter_value
from orchestration.master.values import show as _show, type_name as _type_name


_INDEX = re.compile(r"\[[0-9]+\]$")

def _collapse_vectors(itf: Interface, names: list[str]) -> list[str]:
    """["x[1]", "x[2]", "y"] -> ["x", "y"] when every element of vector x is listed."""
    out: list[str] = []
    listed = set(names)
    for n in names:
        base = _INDEX.sub("", n)
        if base != n:
            elems = itf.port(base) or []
            if elems and all(e.name in listed for e in elems):
                if base not in out:
                    out.append(base)
                continue
        out.append(n)
    return out


@dataclass
class Source:
    kind: SourceKind          # "output" (same tick), "delayed" (previous tick), "fixed"
    comp: int = -1            # source component index (output / delayed)
    var: str = ""             # source variable name
    value: Any = 0.0          # fixed value, or the initial value of a delayed edge (of the input's type)
    transform: Any = None     # a connection's Transform (master/transforms.py), None for most
    extrapolation: int = 0    # Jacobi: the order of the input's extrapolation (master/extrapolate.py)


@dataclass
class CompStructure:
    name: str
    itf: Interface
    step_multiple: int
    fmu_path: Path | None
    registry_name: str | None
    params: list[tuple[Variable, Any]] = field(default_factory=list)
    inputs: dict[str, Source] = field(default_factory=dict)      # input var name -> source
    outputs: list[str] = field(default_factory=list)             # outputs the master gets each tick
    feedthrough_inputs: set[str] = field(default_factory=set)    # inputs set in phase A
    start_values: list[tuple[Variable, Any]] = field(default_factory=list)   # String inputs' fixed values, set before initialisation
    string_inputs: dict[str, tuple[int, str]] = field(default_factory=dict)  # String input -> (component, String output), set each tick
    interface: InterfaceKind = CO_SIMULATION                     # or MODEL_EXCHANGE
    solver: Any = None       # model exchange: orchestration.fmi.model_exchange.SolverSettings
    isolation: str = "none"  # "process": its FMU runs in a helper process (master/isolated.py)
    optional_inputs: set[str] = field(default_factory=set)   # our blocks' inputs that may stay unconnected,
    unused_inputs: set[str] = field(default_factory=set)     # and those their parameters leave out


@dataclass
class SystemStructure:
    scenario: Scenario
    components: list[CompStructure]
    recorded: list[tuple[int, str]]                    # (component index, output variable)
    phase_a: list[PlanOp]                              # (comp, "set"|"get", variable names)
    phase_b: list[StepEntry]                           # (comp, inputs set before stepping)
    algorithm: Algorithm
    no_fmi: bool
    # initialisation mode's set/get, in order; required, so that no structure can skip the consistent start
    init_ops: list[PlanOp]
    notes: list[str] = field(default_factory=list)     # what `check` reports without refusing
    strings: list[tuple[int, str]] = field(default_factory=list)   # String outputs recorded (in run.json)
    loops: LoopPlan | None = None                      # the algebraic loops solved (master/loops.py)
    me_groups: list[MEGroup] = field(default_factory=list)   # model exchange integrated together (megroups.py)
    isolate: str = "none"    # "group" (--isolate): the whole run in one helper process (master/grouped.py)

    def index(self, name: str) -> int:
        return [c.name for c in self.components].index(name)

    def column_names(self) -> list[str]:
        out = []
        for ci, var in self.recorded:
            c = self.components[ci]
            unit = c.itf.variables[var].unit
            out.append(f"{c.name}.{var}" + (f" [{unit}]" if unit else ""))
        return out


def load_interfaces(scen: Scenario, no_fmi: bool, problems: list[str], fmus_too: bool = False) -> dict[str, Interface]:
    """The Interface of every component, from its FMU file or (no-FMI) its Python block;
    ``fmus_too``: in no-FMI mode a component that is no block of ours is read from its FMU (a
    subsystem FMU's inner master runs it so)."""
    from components.registry import block_class, block_paths

    out: dict[str, Interface] = {}
    paths = block_paths()
    for name, c in scen.components.items():
        where = f"[components.{name}]"
        if no_fmi and not (fmus_too and c.registry_name is None):
            if c.registry_name is None:
                if c.path is not None:
                    why = f" ({c.block_hint})" if c.block_hint else ""
                    problems.append(f"{where}: {c.fmu!r} is not one of this project's blocks{why}, so it cannot run "
                                    f"with --no-fmi (no Python class); run it as an FMU")
                continue
            try:
                out[name] = from_block(block_class(c.registry_name), paths[c.registry_name])
            except Exception as exc:  # noqa: BLE001 - a broken block class is reported, not raised
                problems.append(f"{where}: block {c.registry_name!r} cannot be loaded: {exc}")
                continue
            problems += choose_interface(c, out[name])[1]
            continue
        if c.path is None:
            continue
        if not c.path.exists():   # a folder is read_fmu's to name
            hint = " (run `make fmus` to build the project's FMUs)" if c.registry_name else ""
            problems.append(f"{where}: FMU file {c.fmu!r} not found; looked in: {c.looked}" if c.looked else
                            f"{where}: FMU file {c.path} does not exist{hint}")
            continue
        try:
            itf = read_fmu(c.path)
        except DescribeError as exc:
            problems.append(f"{where}: {exc}")
            continue
        interface, interface_problems = choose_interface(c, itf)
        problems += interface_problems
        stale = stale_build_problem(c.path)
        if stale:
            problems.append(f"{where}: {stale}")
        for reason in itf.problems(interface):
            problems.append(f"{where}: {c.path.name} cannot be run: {reason}")
        out[name] = itf
    return out


def choose_interface(c: Component, itf: Interface) -> tuple[InterfaceKind, list[str]]:
    """The interface a component runs through: the scenario's ``interface``, else co-simulation
    where the FMU offers it, else model exchange; and the problems with that choice."""
    where = f"[components.{c.name}]"
    file = Path(itf.source).name if itf.fmi_version != "python" else f"block {c.registry_name!r}"
    offered = itf.interfaces
    problems = []
    if c.interface is not None:
        chosen = c.interface
        if chosen not in offered:
            problems.append(f"{where}.interface: {file} does not offer {chosen} (it offers "
                            f"{', '.join(offered) or 'no FMI interface'})")
    else:
        chosen = offered[0] if offered else CO_SIMULATION
    if chosen != MODEL_EXCHANGE and c.solver:
        keys = [k for k in SOLVER_KEYS if k in c.solver]
        problems.append(f"{where}: {', '.join(keys)} appl{'y' if len(keys) > 1 else 'ies'} to a model-exchange "
                        f"component, and {file} runs as {chosen} here (set interface = \"model-exchange\" to "
                        f"integrate it with the master's solver)")
    return chosen, problems


def resolve(scen: Scenario, itfs: dict[str, Interface], no_fmi: bool, problems: list[str],
            overrides: dict[str, Any] | None = None) -> SystemStructure | None:
    """Check the scenario against the interfaces and build the structure (or add problems).

    The steps run in a fixed order (parameters, connections, fixed inputs, state, step sizes,
    recorded outputs, plot), each appending its problems; the schedule is built only when none
    was found."""
    comps = [CompStructure(n, itfs[n], c.step_multiple, c.path, c.registry_name)
             for n, c in scen.components.items() if n in itfs]
    _resolve_interfaces(scen, comps)
    idx = {cs.name: i for i, cs in enumerate(comps)}
    notes: list[str] = []
    _resolve_isolation(scen, comps, no_fmi, problems, notes)
    settings = _parameter_settings(scen, overrides or {}, problems)
    _resolve_structural(comps, settings, problems)
    _resolve_parameters(comps, settings, problems)
    problems += block_parameter_problems(comps, scen.source.parent)
    apply_block_declarations(comps)
    driven, attempted, skipped = _resolve_connections(scen, comps, idx, problems)
    problems += unused_input_problems(comps, driven)
    _resolve_fixed_inputs(scen, comps, driven, attempted, skipped, problems, notes)
    problems += state_problems(scen, comps)
    if scen.timed:   # else [simulation] has no usable stop or step (reported): nothing to count
        problems += variable_step_problems(comps, scen.n_steps, scen.step)
        for cs in comps:
            notes += fixed_step_notes(cs, scen.n_steps, scen.step)
    interface_declarations(comps, scen, problems, notes)
    strings: list[tuple[int, str]] = []
    recorded = _resolve_recorded(scen, comps, idx, problems, notes, strings)
    problems += _plot_problems(scen, comps, recorded)
    problems += record_size_problems(len(recorded), scen.n_steps, scen.output_interval)
    if problems:
        return None
    deps = feedthrough(comps, recorded)
    plan = coupling_schedule(comps, deps, scen.algorithm, scen.coupling, problems, notes)   # master/loops.py
    if plan is None:
        return None
    phase_a, phase_b, init_ops, loops = plan
    groups, group_notes = model_exchange_groups(comps, set_order(init_ops))
    return SystemStructure(scen, comps, recorded, phase_a, phase_b, scen.algorithm, no_fmi, init_ops,
                           notes + group_notes, strings, loops, groups)


def _resolve_interfaces(scen: Scenario, comps: list[CompStructure]) -> None:
    """Each component's interface and, for model exchange, its solver settings (their problems
    were reported with the interfaces, by load_interfaces)."""
    from orchestration.fmi.model_exchange import SolverSettings

    for cs in comps:
        c = scen.components[cs.name]
        cs.interface, _ = choose_interface(c, cs.itf)
        if cs.interface == MODEL_EXCHANGE:
            cs.solver = SolverSettings(**c.solver)


def _resolve_isolation(scen: Scenario, comps: list[CompStructure], no_fmi: bool, problems: list[str],
                       notes: list[str]) -> None:
    """Each component's ``isolation``: a helper process needs the channel's C module (Linux);
    the no-FMI mode runs the blocks' Python classes in-process, where there is nothing to isolate."""
    from orchestration.fmi.channel import unavailable

    isolated = [cs for cs in comps if scen.components[cs.name].isolation == "process"]
    if no_fmi:
        blocks = [cs.name for cs in isolated if cs.itf.fmi_version == "python"]
        if blocks:
            notes.append(f"isolation = \"process\" does not apply with --no-fmi (the blocks' Python classes "
                         f"run in-process): {', '.join(blocks)}")
        isolated = [cs for cs in isolated if cs.itf.fmi_version != "python"]
    why = unavailable() if isolated else None
    if why is not None:
        problems.append(f"[components.{isolated[0].name}].isolation: {why}")
        return
    for cs in isolated:
        cs.isolation = "process"


def _parameter_settings(scen: Scenario, overrides: dict[str, Any], problems: list[str]) -> dict[str, dict[str, Any]]:
    """Component -> parameter -> value: the file's parameters, then the ``--set`` overrides."""
    names = list(scen.components)
    settings: dict[str, dict[str, Any]] = {n: dict(scen.components[n].parameters) for n in names}
    for key, value in overrides.items():
        ref = split_ref(key)
        if ref is None or ref[0] not in scen.components:
            problems.append(f"--set {key}: expected 'component.parameter' with a component of this scenario "
                            f"({_avail(names)})")
            continue
        settings[ref[0]][rename(ref[1], scen.components[ref[0]].map)] = value   # --set follows the port map
    return settings


def _resolve_structural(comps: list[CompStructure], settings: dict[str, dict[str, Any]], problems: list[str]) -> None:
    """Structural parameters first (set in configuration mode, before any other value), then each
    component's interface sized by them: its arrays become elements (fmi/arrays.py), so every
    later check sees the shapes this run will have."""
    for cs in comps:
        given = {}
        for pname, value in settings[cs.name].items():
            var = cs.itf.variables.get(pname)
            if var is None or var.causality != "structuralParameter":
                continue
            x, problem = _parameter_value(cs.itf, var, value)
            if problem:
                problems.append(f"[components.{cs.name}.parameters]: {problem}")
                continue
            cs.params.append((var, x))
            given[pname] = x
        cs.itf, bad = sized(cs.itf, given)
        problems += [f"[components.{cs.name}]: {Path(cs.itf.source).name}: {b}" for b in bad]


def _resolve_parameters(comps: list[CompStructure], settings: dict[str, dict[str, Any]], problems: list[str]) -> None:
    """The parameters' values, checked (type, range, an array's shape) and stored on each component."""
    for cs in comps:
        where = f"[components.{cs.name}.parameters]"
        params = cs.itf.port_names("parameter") + cs.itf.port_names("structuralParameter")
        for pname, value in settings[cs.name].items():
            scal = cs.itf.port(pname)
            if scal is not None and all(v.causality == "structuralParameter" for v in scal):
                continue   # set by _resolve_structural
            if scal is None or any(v.causality not in ("parameter",) for v in scal):
                kind = "" if scal is None else f" ({scal[0].causality}, not a parameter)"
                close = closest(pname, params)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                bad_index = index_problem(cs.itf, pname) if scal is None else None
                problems.append(f"{where}: {cs.name}: {bad_index}" if bad_index else
                                f"{where}: {cs.name} has no parameter {pname!r}{kind}{hint}; available: {_avail(params)}")
                continue
            if pname in cs.itf.arrays:
                vals, problem = shapes.value_problem(cs.itf, pname, value)
                if problem:
                    problems.append(f"{where}: {cs.name}.{problem}")
                    continue
            else:
                vals = value if isinstance(value, list) else [value]
            if len(vals) != len(scal):
                problems.append(f"{where}: {pname} expected {len(scal)} value{'s' if len(scal) > 1 else ''}, got {len(vals)}")
                continue
            for var, v in zip(scal, vals):
                value, problem = _parameter_value(cs.itf, var, v)
                if problem:
                    problems.append(f"{where}: {problem}")
                else:
                    cs.params.append((var, value))
        shapes.complete_parameters(cs, where, problems)


def _resolve_connections(scen: Scenario, comps: list[CompStructure], idx: dict[str, int], problems: list[str]
                         ) -> tuple[dict[tuple[int, str], str], set[tuple[int, str]], dict[tuple[int, str], str]]:
    """Every connection's ends, sizes, types and units; each accepted element becomes an input's Source.

    Returns which inputs are driven (-> by what), the inputs whose connection was refused (a bad
    source, size, type, unit): those are already reported and must not also be called "not connected", and the
    inputs fed by a component whose FMU could not be read (-> that component): not checked."""
    driven: dict[tuple[int, str], str] = {}
    attempted: set[tuple[int, str]] = set()
    skipped: dict[tuple[int, str], str] = {}
    for conn in scen.connections:
        where = f"connection {conn.src} -> {conn.dst}"
        ends = [_connection_end(scen, comps, idx, where, role, ref, want, problems)
                for role, ref, want in (("from", conn.src, "output"), ("to", conn.dst, "input"))]
        if ends[0] is _UNREAD and isinstance(ends[1], tuple):
            skipped.update(((ends[1][0], v.name), split_ref(conn.src)[0]) for v in ends[1][1])
        elif ends[0] is None and isinstance(ends[1], tuple):
            # The source is wrong (reported): its destination is meant to be connected, not "not connected".
            attempted.update((ends[1][0], v.name) for v in ends[1][1])
        if not all(isinstance(e, tuple) for e in ends):
            continue
        (si, svars), (di, dvars) = ends
        shape = shapes.connection_shape_problem(comps[si].itf, split_ref(conn.src)[1], svars,
                                                comps[di].itf, split_ref(conn.dst)[1], dvars)
        if len(svars) != len(dvars) or shape:
            problems.append(f"{where}: {shape or f'sizes differ ({len(svars)} elements -> {len(dvars)} elements)'}")
            attempted.update((di, v.name) for v in dvars)
            continue
        initial = None
        if conn.delay:
            initial = (shapes.flatten(conn.initial) if isinstance(conn.initial, list) else [conn.initial]) if conn.initial is not None \
                else [v.start if v.start is not None else 0.0 for v in dvars]
            if len(initial) == 1 and len(dvars) > 1:
                initial = initial * len(dvars)
            if len(initial) != len(dvars):
                problems.append(f"{where}: initial has {len(initial)} values, the connection has {len(dvars)} elements")
                continue
        for k, (sv, dv) in enumerate(zip(svars, dvars)):
            if sv.machine_type == "String" and dv.machine_type == "String":
                problem = _string_link(conn, comps, si, sv, di, dv, driven)
                if problem:
                    problems.append(f"{where}: {problem}")
                    attempted.add((di, dv.name))
                continue
            transform, problem = _element_transform(conn, comps[si].itf, sv, comps[di].itf, dv)
            if problem:
                problems.append(f"{where}: {problem}")
                attempted.add((di, dv.name))
                continue
            # A linear transformation is the unit conversion its author declares.
            if sv.unit and dv.unit and sv.unit != dv.unit and (transform is None or transform.kind != "linear"):
                problems.append(f"{where}: unit mismatch {comps[si].name}.{sv.name} [{sv.unit}] -> "
                                f"{comps[di].name}.{dv.name} [{dv.unit}]")
                attempted.add((di, dv.name))
                continue
            if conn.delay and conn.initial is not None:
                initial[k], problem = _loop_value(comps[di].itf, dv, initial[k])
                if problem:
                    problems.append(f"{where}: initial: {problem}")
                    attempted.add((di, dv.name))
                    continue
            key = (di, dv.name)
            if key in driven:
                problems.append(f"{comps[di].name}.{dv.name} is driven twice: by {driven[key]} and by {comps[si].name}.{sv.name}")
                continue
            driven[key] = f"{comps[si].name}.{sv.name}"
            order = scen.coupling.extrapolation if conn.extrapolation is None else conn.extrapolation
            src = (Source("delayed", si, sv.name, initial[k], transform, order) if conn.delay
                   else Source("output", si, sv.name, transform=transform, extrapolation=order))
            comps[di].inputs[dv.name] = src
    return driven, attempted, skipped


#: A connection end whose component's FMU could not be read (that problem is reported already).
_UNREAD = object()


def _string_link(conn, comps: list[CompStructure], si: int, sv: Variable, di: int, dv: Variable,
                 driven: dict[tuple[int, str], str]) -> str | None:
    """A String output into a String input (no array), moved once per tick after phase A (execution.py);
    no delay, no transformation, co-simulation only. The problem, or None (registered)."""
    if conn.delay or conn.transform is not None:
        return f"a String connection takes no delay and no transformation ({dv.name} is String)"
    for c in (comps[si], comps[di]):
        if c.interface == MODEL_EXCHANGE:
            return _model_exchange_strings(c.name)
    if dv.parent:   # set whole: the elements not connected have no start value known here
        return f"{dv.parent} is an array of Strings, which this master does not set"
    key = (di, dv.name)
    if key in driven:
        return f"{comps[di].name}.{dv.name} is driven twice: by {driven[key]} and by {comps[si].name}.{sv.name}"
    driven[key] = f"{comps[si].name}.{sv.name}"
    comps[di].string_inputs[dv.name] = (si, sv.name)
    return None


def _element_transform(conn, src: Interface, sv: Variable, dst: Interface, dv: Variable) -> tuple[Any, str | None]:
    """(the Transform of one connection element or None, the problem that refuses the element)."""
    if conn.transform is None:
        return None, _connection_type_problem(src, sv, dst, dv)
    for v in (sv, dv):
        if v.machine_type not in EXCHANGED:
            return None, f"{v.name} is {_type_name(v)}: {_not_exchanged(v)}"
    return element_transform(conn.transform, src, sv, dst, dv)


def _connection_end(scen: Scenario, comps: list[CompStructure], idx: dict[str, int], where: str,
                    role: str, ref: str, want: str, problems: list[str]):
    """One end of a connection -> (component index, its scalar variables), None (a problem,
    reported), or ``_UNREAD`` (its component's FMU could not be read: reported already)."""
    names = list(scen.components)
    cname, vname = split_ref(ref)
    if cname not in scen.components:
        close = closest(cname, names)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        problems.append(f"{where}: unknown component {cname!r}{hint}; components: {_avail(names)}")
        return None
    if cname not in idx:
        return _UNREAD
    cs = comps[idx[cname]]
    scal = cs.itf.port(vname)
    avail = cs.itf.port_names(want)
    if scal is None:
        bad_index = index_problem(cs.itf, vname)
        if bad_index:
            problems.append(f"{where}: {cname}.{bad_index}")
            return None
        problems.append(f"{where}: {cname} has no variable {vname!r}{port_hint(cname, vname, cs.itf, want)}; "
                        f"its {want}s: {_avail(avail)}")
        return None
    bad = [v for v in scal if v.causality != want]
    if bad:
        v = bad[0]
        what = "source" if role == "from" else "destination"
        problems.append(f"{where}: {cname}.{v.name} is {'an' if v.causality[0] in 'aeiou' else 'a'} "
                        f"{v.causality} and cannot be a connection {what} (expected an {want}); "
                        f"its {want}s: {_avail(avail)}")
        return None
    return idx[cname], scal


def _resolve_fixed_inputs(scen: Scenario, comps: list[CompStructure], driven: dict[tuple[int, str], str],
                          attempted: set[tuple[int, str]], skipped: dict[tuple[int, str], str],
                          problems: list[str], notes: list[str]) -> None:
    """[components.NAME.inputs] values, then every input still without a source: a problem for
    this project's blocks, a note for any other FMU (it keeps its start value, as FMI and SSP mean);
    inputs fed by an FMU that could not be read are named as not checked."""
    for ci, cs in enumerate(comps):
        refused = set(scen.components[cs.name].refused_inputs)   # a bad value, reported by the parser
        for iname, value in scen.components[cs.name].inputs.items():
            _fixed_input(ci, cs, iname, value, driven, attempted, problems)
        given = {v.name for v, _ in cs.start_values} | set(cs.string_inputs)
        unset = [v.name for v in cs.itf.of("input") if v.name not in cs.inputs and (ci, v.name) not in attempted
                 and v.name not in given and _INDEX.sub("", v.name) not in refused and v.name not in refused
                 and v.parent not in refused]
        missing = [n for n in unset if (ci, n) not in skipped and n not in cs.optional_inputs | cs.unused_inputs]
        if cs.itf.arrays:
            missing = _hold_array_elements(cs, missing, problems)
        for src in sorted({skipped[(ci, n)] for n in unset if (ci, n) in skipped}):
            names = _collapse_vectors(cs.itf, [n for n in unset if skipped.get((ci, n)) == src])
            problems.append(f"{cs.name}: input{'s' if len(names) > 1 else ''} {', '.join(names)} not checked: "
                            f"{'their' if len(names) > 1 else 'its'} source {src} could not be read (see above)")
        if missing and cs.registry_name is None:
            _keep_start_values(cs, missing, problems, notes)
        elif missing:
            missing = _collapse_vectors(cs.itf, missing)
            problems.append(f"{cs.name}: input{'s' if len(missing) > 1 else ''} {', '.join(missing)} "
                            f"{'are' if len(missing) > 1 else 'is'} not connected; connect "
                            f"{'them' if len(missing) > 1 else 'it'} or set a value in [components.{cs.name}.inputs]")


def _fixed_input(ci: int, cs: CompStructure, iname: str, value: Any, driven: dict[tuple[int, str], str],
                 attempted: set[tuple[int, str]], problems: list[str]) -> None:
    """One [components.NAME.inputs] entry: a value (one for every element of a vector or array,
    a list, or nested lists of an array's shape) checked against the input's type."""
    where = f"[components.{cs.name}.inputs]"
    scal = cs.itf.port(iname)
    if scal is None or any(v.causality != "input" for v in scal):
        bad_index = index_problem(cs.itf, iname) if scal is None else None
        problems.append(f"{where}: {cs.name}.{bad_index}" if bad_index else
                        f"{where}: {cs.name} has no input {iname!r}; its inputs: {_avail(cs.itf.port_names('input'))}")
        return
    if iname in cs.itf.arrays:
        vals, problem = shapes.value_problem(cs.itf, iname, value, broadcast=True)
        if problem:
            problems.append(f"{where}: {cs.name}.{problem}")
            attempted.update((ci, v.name) for v in scal)
            return
    else:
        vals = value if isinstance(value, list) else [value]
    if len(vals) == 1 and len(scal) > 1:
        vals = vals * len(scal)
    if len(vals) != len(scal):
        problems.append(f"{where}: {iname} expected {len(scal)} values, got {len(vals)}")
        return
    for var, v in zip(scal, vals):
        if (ci, var.name) in driven:
            problems.append(f"{cs.name}.{var.name} is driven twice: by {driven[(ci, var.name)]} "
                            f"and by a fixed value in {where}")
            continue
        x, problem = _loop_value(cs.itf, var, v)
        if problem is None and var.machine_type not in EXCHANGED | {"String"}:
            problem = f"{var.name} is {_type_name(var)}: {_not_exchanged(var)}"
        if problem is None and var.machine_type == "String" and var.parent:
            problem = f"{var.parent} is an array of Strings, which this master does not set"
        if problem:
            problems.append(f"{where}: {problem}")
            attempted.add((ci, var.name))
        elif var.machine_type == "String":
            cs.start_values.append((var, x))    # never changes: set once, before initialisation
        else:
            cs.inputs[var.name] = Source("fixed", value=x)


def _hold_array_elements(cs: CompStructure, missing: list[str], problems: list[str]) -> list[str]:
    """An array input is set whole: where some of its elements are connected (or given), the
    others are set at their start values each time; the inputs still missing are returned."""
    held, bad = shapes.held_elements(cs.itf, set(cs.inputs))
    problems += [f"{cs.name}: input {b}" for b in bad]
    for var, start in held:
        x, problem = _loop_value(cs.itf, var, start)
        if problem:
            problems.append(f"{cs.name}: start value of {problem}")
        else:
            cs.inputs[var.name] = Source("fixed", value=x)
    return [n for n in missing if n not in cs.inputs]


def _keep_start_values(cs: CompStructure, missing: list[str], problems: list[str], notes: list[str]) -> None:
    """Unconnected inputs of an FMU that is not one of this project's blocks keep their start
    values (FMI: an input not set holds its start; SSP: an unconnected connector is not set).
    An input without a start value would hold nothing defined: that one is a problem."""
    fmu = Path(cs.itf.source).name
    without = [n for n in missing if cs.itf.variables[n].start is None]
    if without:
        problems.append(f"{cs.name}: input{'s' if len(without) > 1 else ''} {', '.join(without)} of {fmu} "
                        f"{'have' if len(without) > 1 else 'has'} no start value; connect "
                        f"{'them' if len(without) > 1 else 'it'} or set a value in [components.{cs.name}.inputs]")
    kept = [n for n in missing if n not in without]
    if kept:
        shown = [f"{n} = {_show(cs.itf.variables[n].start)}" for n in kept]
        notes.append(f"{cs.name}: input{'s' if len(kept) > 1 else ''} of {fmu} not connected, "
                     f"{'they keep their' if len(kept) > 1 else 'it keeps its'} start value: {_avail(shown)}")

