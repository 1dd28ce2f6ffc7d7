"""``export-fmu``, the plan: which components of a scenario become one FMU, and what it exposes.

A subsystem is a set of member components of a checked scenario (:class:`SystemStructure`). Its
FMU (built by :mod:`orchestration.exchange.fmu_export.subsystem_build` on FMPy's Container FMU) has

- an **input** ``member.var`` for every member input driven from outside the subsystem;
- an **output** ``member.var`` for every member output read from outside it (a connection to a
  non-member, the recorder: the scenario's ``[output] variables``, or every output when it names
  none), plus those asked for with ``--output``;
- a **parameter** ``member.par`` for each one asked for with ``--parameters``; every other
  parameter value of the scenario, and every fixed input value, is baked in;
- **output dependencies** from the inner graph: the container reads a member's output live from
  that member, so a container output depends on the container inputs that feed its own member
  through the inputs the member declares it depends on.

What the container cannot express is refused here, every reason at once, before anything is
built (docs/exchange.md, "A subsystem as one FMU"): members that step on their own multiple of the
base step, delayed connections between members, model-exchange members, members whose state the
scenario saves and restores, non-Float64 variables crossing the container, and the runs the
container would time differently from this master: in a Gauss-Seidel scenario an inner connection
whose value depends on a subsystem input at the same tick (the container passes it on only after
the step, one tick late), in a Jacobi one an output that feeds through from an input set by
another member (read live, one tick early). ``allow_lag`` accepts those knowingly.

The second kind, ``container="master"`` (:mod:`orchestration.exchange.fmu_export.subsystem_master`), runs
this project's own master over the members inside a PythonFMU FMU, phase A on read and phase B on
doStep, so it has no timing difference to refuse and carries delayed inner connections; its
outputs then depend on the subsystem inputs they reach along the inner connections, not only on
those of their own member. ``"auto"`` takes the FMPy container where it is exact, else the master.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, get_args

from orchestration.errors import ScenarioError, closest, counted
from orchestration.fmi.describe import CO_SIMULATION, Variable
from orchestration.master.scenario import split_ref
from orchestration.master.structure import _INDEX, CompStructure, SystemStructure, _collapse_vectors

#: The kinds of subsystem FMU: FMPy's Container FMU, this project's master in a PythonFMU FMU, or
#: the first where it reproduces the scenario's tick exactly and the second otherwise.
Container = Literal["auto", "fmpy", "master"]
CONTAINERS: tuple[Container, ...] = get_args(Container)

#: The machine type of every variable that crosses the container or one of its inner connections.
CROSSING_TYPE = "Float64"


class ExportError(ScenarioError):
    """A subsystem cannot be exported as one FMU; ``problems`` lists every reason."""


@dataclass
class Exposed:
    """One variable of the subsystem FMU, mapped onto one member's variable."""

    name: str                        # "ctrl.xi[1]"
    member: str                      # "ctrl"
    var: Variable                    # the member's variable
    causality: str                   # "input", "output" or "parameter"
    start: Any = None                # inputs and parameters: the value the FMU declares
    deps: tuple[str, ...] | None = None   # outputs: the subsystem inputs it depends on


@dataclass
class Link:
    """A connection between two members, carried out inside the container."""

    src: str
    src_var: Variable
    dst: str
    dst_var: Variable


@dataclass
class Subsystem:
    """Everything the builder and the scenario writer need, resolved and checked."""

    structure: SystemStructure
    members: list[str]                                  # in the scenario's evaluation order
    inputs: list[Exposed] = field(default_factory=list)
    outputs: list[Exposed] = field(default_factory=list)
    parameters: list[Exposed] = field(default_factory=list)
    baked: list[tuple[str, Variable, Any]] = field(default_factory=list)   # (member, variable, value)
    links: list[Link] = field(default_factory=list)
    lagged: list[str] = field(default_factory=list)     # inner connections accepted with allow_lag
    container: Literal["fmpy", "master"] = "fmpy"       # the kind built ("auto" has chosen one)
    delayed: list[Link] = field(default_factory=list)   # delayed inner connections (master only)
    chosen_because: str = ""                            # container "auto": why the master was taken

    def component(self, name: str) -> CompStructure:
        return self.structure.components[self.structure.index(name)]

    @property
    def step(self) -> float:
        return self.structure.scenario.step


def plan(st: SystemStructure, members: list[str], outputs: list[str] | None = None,
         parameters: list[str] | None = None, allow_lag: bool = False, container: str = "fmpy") -> Subsystem:
    """Check that ``members`` of ``st`` can become one FMU of kind ``container`` (CONTAINERS) and
    work out its interface. ``"auto"`` is FMPy's container unless its timing would differ from the
    scenario's tick (and ``allow_lag`` was not given), then the master.

    Raises :class:`ExportError` listing every problem."""
    if container not in CONTAINERS:
        raise ExportError([f"--container: expected one of {', '.join(CONTAINERS)}, got {container!r}"],
                          str(st.scenario.source))
    if container == "auto":
        try:
            sub = plan(st, members, outputs, parameters, True, "fmpy")
        except ExportError as exc:   # what the master cannot do either is raised by its own plan below
            why = exc.problems
        else:
            if not sub.lagged or allow_lag:
                return sub
            why = sub.lagged
        sub = plan(st, members, outputs, parameters, False, "master")
        sub.chosen_because = f"FMPy's container cannot reproduce it ({counted(len(why), 'reason')}; the first: {why[0]})"
        return sub
    problems: list[str] = []
    names = [c.name for c in st.components]
    chosen = _members(members, names, problems)
    sub = Subsystem(st, [n for n in _evaluation_order(st) if n in chosen], container=container)
    for name in sub.members:
        problems += _member_problems(st, sub.component(name))
    _inner_and_inputs(sub, problems, allow_lag)
    _outputs(sub, outputs or [], problems)
    _parameters(sub, parameters or [], problems)
    if container == "master":
        _inner_dependencies(sub)
    elif st.algorithm == "jacobi":
        _jacobi_lag_problems(sub, problems, allow_lag)
    else:
        _lag_problems(sub, problems, allow_lag)
    if not sub.outputs and not problems:
        problems.append("the subsystem has no output: nothing outside it reads a member's output; name the ones "
                        "to expose with --output member.var")
    if problems:
        raise ExportError(problems, str(st.scenario.source))
    return sub


def _members(members: list[str], names: list[str], problems: list[str]) -> set[str]:
    chosen: set[str] = set()
    for m in members:
        if m in chosen:
            problems.append(f"--components: {m!r} is listed twice")
        elif m not in names:
            close = closest(m, names)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            problems.append(f"--components: the scenario has no component {m!r}{hint}; available: {', '.join(names)}")
        chosen.add(m)
    if not members:
        problems.append(f"--components: expected at least one component of the scenario ({', '.join(names)})")
    return chosen & set(names)


def _evaluation_order(st: SystemStructure) -> list[str]:
    """Component names in the order the scenario's tick evaluates them (then the rest)."""
    order: list[str] = []
    for ci, _kind, _names in st.phase_a:
        if st.components[ci].name not in order:
            order.append(st.components[ci].name)
    return order + [c.name for c in st.components if c.name not in order]


def _member_problems(st: SystemStructure, cs: CompStructure) -> list[str]:
    where = f"--components {cs.name}"
    out = []
    if cs.step_multiple != 1:
        out.append(f"{where}: it steps every {cs.step_multiple} base steps (step_multiple = {cs.step_multiple}); "
                   f"the container steps all its members together at one fixed step, the scenario's {st.scenario.step:g} s")
    if cs.interface != CO_SIMULATION:
        out.append(f"{where}: it runs as {cs.interface}; the container embeds co-simulation FMUs only "
                   f"(it has no solver for a model-exchange member)")
    if cs.fmu_path is None:
        out.append(f"{where}: it has no FMU file (export-fmu packs FMUs; run `make fmus`)")
    need = st.scenario.state_needed(cs.name)
    if need:
        out.append(f"{where}: {need} asks for FMU state save/restore, which the container does not offer")
    # the arrays the container would exchange (a local one, sized to be recordable, is not)
    arrays = [a for a, elems in cs.itf.arrays.items() if cs.itf.variables[elems[0]].causality != "local"]
    if arrays:
        out.append(f"{where}: {Path(cs.itf.source).name} has FMI 3 arrays ({', '.join(arrays)}); the container "
                   f"sets and gets one value per value reference, which an array's elements share")
    return out


def _crossing_problem(what: str, member: str, var: Variable) -> str | None:
    if var.machine_type == CROSSING_TYPE:
        return None
    return (f"{what} {member}.{var.name} is of type {var.fmi_type or var.type}; only Float64 (FMI 2 Real) "
            f"variables cross the container and its inner connections in this version")


def _inner_and_inputs(sub: Subsystem, problems: list[str], allow_lag: bool) -> None:
    """Inner connections (links), the subsystem's inputs, and the values baked in."""
    st = sub.structure
    inside = set(sub.members)
    for name in sub.members:
        cs = sub.component(name)
        for iname, src in cs.inputs.items():
            var = cs.itf.variables[iname]
            if src.kind == "fixed":
                sub.baked.append((name, var, src.value))
                continue
            sname = st.components[src.comp].name
            if sname not in inside:
                problems += filter(None, [_crossing_problem("input", name, var)])
                start = var.start if var.start is not None else 0.0
                sub.inputs.append(Exposed(f"{name}.{iname}", name, var, "input", start))
                continue
            svar = st.components[src.comp].itf.variables[src.var]
            if src.kind == "delayed" and sub.container == "master":
                sub.delayed.append(Link(sname, svar, name, var))   # the inner master delays it
                continue
            if src.kind == "delayed":
                problems.append(f"connection {sname}.{src.var} -> {name}.{iname}: a delayed connection between two "
                                f"members; the container has no delay (leave one of the two out of the subsystem)")
                continue
            if src.transform is not None and sub.container != "master":   # the inner master applies it
                problems.append(f"connection {sname}.{src.var} -> {name}.{iname}: a transformation (factor/offset or "
                                f"map) between two members; FMPy's container copies values unchanged (use "
                                f"--container master, or leave one of the two out of the subsystem)")
                continue
            problems += filter(None, [_crossing_problem(f"connection {sname}.{src.var} -> {name}.{iname}: output",
                                                        sname, svar)])
            sub.links.append(Link(sname, svar, name, var))
        for iname, (si, out_name) in cs.string_inputs.items():
            problems.append(f"connection {st.components[si].name}.{out_name} -> {name}.{iname}: a String connection; "
                            f"only Float64 (FMI 2 Real) variables cross the container and its inner connections "
                            f"in this version")
        sub.baked += [(name, var, value) for var, value in cs.start_values]
    _order_links(sub)


def _feeds(sub: Subsystem) -> dict[tuple[str, str], list[str]]:
    """(member, output) -> the inputs of that member it feeds through from, among those that change."""
    out = {}
    for m in sub.members:
        cs = sub.component(m)
        for v in cs.itf.of("output"):
            out[(m, v.name)] = _varying_deps(cs, v.name)
    return out


def _order_links(sub: Subsystem) -> None:
    """The order the container transfers its inner connections in, after each step.

    It gets each source output live, so a transfer sees the transfers listed before it. In a
    Gauss-Seidel scenario the links go upstream first: a chain of feedthrough members then
    settles in one pass, as this master's phase A settles it. In a Jacobi scenario they go
    downstream first: every transfer then reads a source whose inputs have not changed yet, the
    one-step delay Jacobi puts on every connection."""
    feeds = _feeds(sub)
    into = {(k.dst, k.dst_var.name): k for k in sub.links}
    rank: dict[str, int] = {}

    def depth(m: str) -> int:
        if m not in rank:
            rank[m] = 0   # a feedthrough cycle is an algebraic loop, refused by check before this
            through = {i for (mm, _o), ins in feeds.items() if mm == m for i in ins}
            rank[m] = max([depth(into[(m, i)].src) + 1 for i in through if (m, i) in into], default=0)
        return rank[m]

    jacobi = sub.structure.algorithm == "jacobi"
    sub.links.sort(key=lambda k: -depth(k.src) if jacobi else depth(k.src))


def _reaching(sub: Subsystem):
    """(member, output) -> the subsystem inputs (``member.var``) it depends on at the same tick,
    through its own member's feedthrough and along the (undelayed) inner connections."""
    feeds = _feeds(sub)
    exposed = {(e.member, e.var.name) for e in sub.inputs}
    into = {(k.dst, k.dst_var.name): k for k in sub.links}
    memo: dict[tuple[str, str], list[str]] = {}

    def reaches(m: str, out: str) -> list[str]:
        if (m, out) not in memo:
            memo[(m, out)] = []   # a feedthrough cycle is an algebraic loop, refused by check before this
            found: list[str] = []
            for i in feeds[(m, out)]:
                if (m, i) in exposed:
                    found.append(f"{m}.{i}")
                elif (m, i) in into:
                    k = into[(m, i)]
                    found += [r for r in reaches(k.src, k.src_var.name) if r not in found]
            memo[(m, out)] = found
        return memo[(m, out)]
    return reaches


def _inner_dependencies(sub: Subsystem) -> None:
    """The master container: each output depends on the subsystem inputs it reaches inside (phase
    A evaluates the inner chain when it is read). In a Jacobi scenario the members take their
    inputs only in phase B, so an output read at a tick depends on none of this tick's inputs."""
    if sub.structure.algorithm == "jacobi":
        for e in sub.outputs:
            e.deps = ()
        return
    reaches = _reaching(sub)
    order = [e.name for e in sub.inputs]
    for e in sub.outputs:
        e.deps = tuple(sorted(reaches(e.member, e.var.name), key=order.index))


def _lag_problems(sub: Subsystem, problems: list[str], allow_lag: bool) -> None:
    """Gauss-Seidel: an inner connection whose value depends on a subsystem input at the same tick.

    The container updates its inner connections only after a step, with the inputs of that step,
    while this master's phase A gives the member the value computed from this tick's inputs."""
    reaches = _reaching(sub)
    grouped: dict[tuple[str, str, str, str], list[str]] = {}
    for k in sub.links:
        via = reaches(k.src, k.src_var.name)
        if via:
            key = (k.src, _INDEX.sub("", k.src_var.name), k.dst, _INDEX.sub("", k.dst_var.name))
            grouped.setdefault(key, [])
            grouped[key] += [v for v in via if v not in grouped[key]]
    for (src, out, dst, inp), via in grouped.items():
        names = _compact(sub, via)
        lag = (f"connection {src}.{out} -> {dst}.{inp}: {src}.{out} depends at the same tick on the subsystem "
               f"input{'s' if len(via) > 1 else ''} {', '.join(names)}; the container updates its inner connections "
               f"only after a step, so {dst}.{inp} would lag one step behind this scenario's Gauss-Seidel tick")
        if allow_lag:
            sub.lagged.append(lag)
        else:
            problems.append(lag + "; export it with --container master (exact: this project's master inside "
                            "the FMU), or members whose inner connections depend on no subsystem input, or "
                            "accept the lag with --allow-lag")


def _jacobi_lag_problems(sub: Subsystem, problems: list[str], allow_lag: bool) -> None:
    """Jacobi: a subsystem output that feeds through from an input its member gets from another member.

    The container gives that input its value right after a step, and its output is read live at
    the next tick, before this master's Jacobi tick would have passed the value on."""
    into = {(k.dst, k.dst_var.name): k for k in sub.links}
    grouped: dict[tuple[str, str], list[str]] = {}
    for e in sub.outputs:
        inner = [i for i in _varying_deps(sub.component(e.member), e.var.name) if (e.member, i) in into]
        if inner:
            key = (e.member, _INDEX.sub("", e.var.name))
            grouped.setdefault(key, [])
            grouped[key] += [f"{e.member}.{i}" for i in inner if f"{e.member}.{i}" not in grouped[key]]
    for (member, out), via in grouped.items():
        lag = (f"output {member}.{out} depends at the same tick on {', '.join(_compact(sub, via))}, which the "
               f"container sets from another member right after each step, so {member}.{out} would run one step "
               f"ahead of this scenario's Jacobi tick")
        if allow_lag:
            sub.lagged.append(lag)
        else:
            problems.append(lag + "; export it with --container master (exact), or leave that member's source "
                            "out of the subsystem, or accept the difference with --allow-lag")


def _compact(sub: Subsystem, refs: list[str]) -> list[str]:
    """["ctrl.R[1]", ..., "ctrl.R[9]", "obs.xi[2]"] -> ["ctrl.R", "obs.xi[2]"] (whole vectors by name)."""
    out: list[str] = []
    for member in dict.fromkeys(r.split(".", 1)[0] for r in refs):
        names = [r.split(".", 1)[1] for r in refs if r.split(".", 1)[0] == member]
        out += [f"{member}.{n}" for n in _collapse_vectors(sub.component(member).itf, names)]
    return out


def _varying_deps(cs: CompStructure, out: str) -> list[str]:
    """The inputs of ``cs`` that change during a run and that output ``out`` feeds through from."""
    deps = cs.itf.output_deps.get(out)
    names = [v.name for v in cs.itf.of("input")] if deps is None else list(deps)
    return [n for n in names if n in cs.inputs and cs.inputs[n].kind != "fixed"]


def _outputs(sub: Subsystem, extra: list[str], problems: list[str]) -> None:
    """Member outputs read from outside, then ``--output`` ones; each with its dependencies."""
    st = sub.structure
    inside = set(sub.members)
    wanted: list[tuple[str, str]] = []
    for cs in st.components:
        if cs.name in inside:
            continue
        for src in cs.inputs.values():
            if src.kind != "fixed" and st.components[src.comp].name in inside:
                wanted.append((st.components[src.comp].name, src.var))
    # The recorder reads from outside too: the [output] variables, or every output by default (a
    # recorded local, input or parameter of a member is not exposed: it stays inside the new FMU).
    wanted += [(st.components[ci].name, var) for ci, var in st.recorded if st.components[ci].name in inside
               and st.components[ci].itf.variables[var].causality == "output"]
    for ref in extra:
        wanted += _ref_scalars(sub, ref, "output", "--output", problems)
    seen: set[str] = set()
    by_member: dict[str, list] = {e.member: [] for e in sub.inputs}
    for e in sub.inputs:
        by_member[e.member].append(e)
    for member, vname in wanted:
        name = f"{member}.{vname}"
        if name in seen:
            continue
        seen.add(name)
        cs = sub.component(member)
        var = cs.itf.variables[vname]
        problem = _crossing_problem("output", member, var)
        if problem:
            problems.append(problem)
            continue
        deps = cs.itf.output_deps.get(vname)
        fed = {e.var.name: e.name for e in by_member.get(member, [])}
        dep_names = tuple(fed[d] for d in (fed if deps is None else deps) if d in fed)
        sub.outputs.append(Exposed(name, member, var, "output", deps=dep_names))


def _ref_scalars(sub: Subsystem, ref: str, causality: str, option: str, problems: list[str]) -> list[tuple[str, str]]:
    """``member.var`` (a scalar, an element or a whole vector) -> [(member, scalar name)]."""
    parts = split_ref(ref)
    if parts is None or parts[0] not in sub.members:
        problems.append(f"{option} {ref}: expected member.variable with a member of the subsystem "
                        f"({', '.join(sub.members)})")
        return []
    member, vname = parts
    itf = sub.component(member).itf
    scalars = itf.port(vname)
    if scalars is None or any(v.causality != causality for v in scalars):
        names = itf.port_names(causality)
        close = closest(vname, names)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        problems.append(f"{option} {ref}: {member} has no {causality} {vname!r}{hint}; available: {', '.join(names)}")
        return []
    return [(member, v.name) for v in scalars]


def _parameters(sub: Subsystem, exposed: list[str], problems: list[str]) -> None:
    """``--parameters``: exposed as tunable parameters of the FMU, starting at the scenario's value."""
    chosen: set[tuple[str, str]] = set()
    for ref in exposed:
        chosen.update(_ref_scalars(sub, ref, "parameter", "--parameters", problems))
    for member in sub.members:
        cs = sub.component(member)
        values = {var.name: value for var, value in cs.params}
        for var in cs.itf.of("parameter"):
            if (member, var.name) in chosen:
                problem = _crossing_problem("parameter", member, var)
                if problem:
                    problems.append(problem)
                    continue
                start = values.get(var.name, var.start)
                sub.parameters.append(Exposed(f"{member}.{var.name}", member, var, "parameter", start))
            elif var.name in values:
                sub.baked.append((member, var, values[var.name]))
