"""``check --swap``, one component: its current interface against the replacement's, for every
use the scenario makes of it (:func:`diff_component`, one check per concern). What the swap does
to the whole loop and the report around the diffs are in :mod:`orchestration.exchange.swap.report`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from orchestration.errors import closest
from orchestration.fmi.describe import Interface, Variable
from orchestration.master.checks import fixed_step_notes, step_attributes, whole_steps
from orchestration.master.portmap import rename, unrename
from orchestration.master.scenario import Scenario, split_ref
from orchestration.master.structure import SystemStructure, choose_interface


@dataclass
class ComponentDiff:
    """What swapping one component changes; ``problems`` are unsafe, ``notes`` safe."""

    component: str
    old_source: str
    new_source: str
    problems: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


@dataclass
class _Ref:
    """One use of the swapped component by the scenario."""

    where: str                  # prefix of a message, as structure.resolve words it
    causality: str              # "input", "output", "parameter"
    var: str                    # port-level name: "u", "x", "x[3]"
    peer: tuple[str, str] | None = None   # (component, variable) at the other end of a connection
    converts: bool = False      # the connection has factor/offset: its ends' units may differ


def _short(names: list[str], limit: int = 12) -> str:
    s = ", ".join(names[:limit])
    return s + (f", ... ({len(names)} in all)" if len(names) > limit else "")


def _fmt_value(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else repr(v)


def _label(path: Path) -> str:
    from orchestration.paths import PROJECT

    try:
        return str(path.resolve().relative_to(PROJECT))
    except ValueError:
        return str(path)


def _references(scen: Scenario, name: str, overrides: dict[str, Any]) -> list[_Ref]:
    refs: list[_Ref] = []
    for conn in scen.connections:
        where = f"connection {conn.src} -> {conn.dst}"
        s, d = split_ref(conn.src), split_ref(conn.dst)
        converts = conn.transform is not None and "map" not in conn.transform
        if s and s[0] == name:
            refs.append(_Ref(where, "output", s[1], d, converts))
        if d and d[0] == name:
            refs.append(_Ref(where, "input", d[1], s, converts))
    comp = scen.components[name]
    for iname in comp.inputs:
        refs.append(_Ref(f"[components.{name}.inputs]", "input", iname))
    for ref in scen.output_variables or []:
        r = split_ref(ref)
        if r and r[0] == name:
            refs.append(_Ref("[output].variables", "output", r[1]))
    for pname in comp.parameters:
        refs.append(_Ref(f"[components.{name}.parameters]", "parameter", pname))
    for key in overrides:
        r = split_ref(key)
        var = rename(r[1], comp.map) if r else ""   # --set takes the scenario's names, as [parameters] does
        if r and r[0] == name and var not in comp.parameters:
            refs.append(_Ref(f"--set {key}", "parameter", var))
    return refs


def _all_inputs(itf: Interface) -> set[str]:
    return {v.name for v in itf.of("input")}


def _deps(itf: Interface, out: str) -> set[str] | None:
    """Inputs ``out`` depends on directly; None when the FMU does not say (= every input)."""
    d = itf.output_deps.get(out)
    return None if d is None else set(d)


@dataclass
class _Swap:
    """One component's swap as the checks see it; each check appends to ``diff``."""

    name: str
    scen: Scenario
    old: Interface | None          # None when the current FMU or block cannot be read
    new: Interface
    new_path: Path | None
    new_file: str                  # the replacement as messages name it
    diff: ComponentDiff
    old_map: dict[str, str] = field(default_factory=dict)   # the scenario's names -> the current FMU's
    new_map: dict[str, str] = field(default_factory=dict)   # the scenario's names -> the new FMU's (--map)

    def tr(self, var: str) -> str:
        """A name of the current FMU -> the new FMU's name for the same scenario port."""
        return translate(var, self.old_map, self.new_map)

    def back(self, var: str) -> str:
        """A name of the new FMU -> the current FMU's name for the same scenario port."""
        return translate(var, self.new_map, self.old_map)

    def prob(self, text: str) -> None:
        self.diff.problems.append(text)

    def note(self, text: str) -> None:
        self.diff.notes.append(text)


def translate(var: str, from_map: dict[str, str], to_map: dict[str, str]) -> str:
    """A port name through one FMU's map back to the scenario's name, then through another's."""
    return rename(unrename(var, from_map), to_map)


def diff_component(name: str, scen: Scenario, old: Interface | None, new: Interface, new_path: Path | None,
                   overrides: dict[str, Any], st_old: SystemStructure | None,
                   peers: dict[str, Interface], new_map: dict[str, str] | None = None,
                   new_is_block: bool = False) -> ComponentDiff:
    """Compare the component's current interface with the replacement's, for this scenario.

    One check per concern, in the order the report lists them: what the FMU is, every use of
    the component by the scenario, what the new FMU adds or drops beyond those, feedthrough, step
    size, state save/restore."""
    if old is not None and old.fmi_version != "python":
        old_src = _label(Path(old.source))
    else:
        old_src = old.source if old else "?"
    d = ComponentDiff(name, old_src, _label(new_path) if new_path else new.source)
    new_file = Path(new.source).name if new.fmi_version != "python" else new.source
    sw = _Swap(name, scen, old, new, new_path, new_file, d, dict(scen.components[name].map), dict(new_map or {}))
    _check_model(sw)
    refs = _references(scen, name, overrides)
    referenced: dict[str, set[str]] = {"input": set(), "output": set(), "parameter": set()}
    for r in refs:
        _check_use(sw, r, peers, referenced)
    _check_unconnected_inputs(sw, referenced, new_is_block)
    if old is not None:
        _check_unused_ports(sw, refs, referenced)
        _check_feedthrough(sw, st_old)
    _check_step(sw)
    _check_state(sw)
    return d


#: FMI 2.0 platform folder names -> the FMI 3.0 name of the same platform.
_PLATFORMS = {"linux64": "x86_64-linux", "linux32": "x86-linux", "win64": "x86_64-windows",
              "win32": "x86-windows", "darwin64": "x86_64-darwin"}


def _check_model(sw: _Swap) -> None:
    """What the new FMU is: runnable here, FMI version, tool, platform binaries."""
    name, old, new = sw.name, sw.old, sw.new
    for reason in new.problems():
        sw.prob(f"{name}: {sw.new_file} cannot be run: {reason}")
    if old is not None and old.fmi_version != new.fmi_version:
        sw.note(f"{name}: FMI {old.fmi_version} -> FMI {new.fmi_version}")
    tool = new.generation_tool or "unknown tool"
    sw.note(f"{name}: new model {new.model_name!r}, FMI {new.fmi_version}, from {tool}, "
            f"binaries: {', '.join(new.binaries) or 'none'}")
    if old is not None and old.binaries:
        # FMI 2.0 names a platform "linux64", FMI 3.0 "x86_64-linux": compare the platforms.
        have = {_PLATFORMS.get(b, b) for b in new.binaries}
        lost = sorted(b for b in old.binaries if _PLATFORMS.get(b, b) not in have)
        if lost:
            sw.note(f"{name}: {sw.new_file} has no binaries for {', '.join(lost)} (the current FMU has): "
                    f"the scenario no longer runs there")


def _check_use(sw: _Swap, r: _Ref, peers: dict[str, Interface], referenced: dict[str, set[str]]) -> None:
    """One use of the component: the port exists, has the causality and the size it had; then
    each element (type, unit, variability). Adds the port's elements to ``referenced``."""
    name, new_file = sw.name, sw.new_file
    target = sw.tr(r.var)
    new_scal = sw.new.port(target)
    old_scal = sw.old.port(r.var) if sw.old is not None else None
    what = f"{r.where}: {name}.{r.var}"
    if new_scal is None:
        mapped = f" (mapped from {r.var!r})" if target != r.var else ""
        sw.prob(f"{r.where}: {new_file} has no {r.causality} {target!r}{mapped} (used as {name}.{r.var})"
                f"{_hint(sw, r, old_scal, peers)}")
        return
    referenced[r.causality].update(v.name for v in new_scal)
    bad = [v for v in new_scal if v.causality != r.causality]
    if bad:
        was = f" (it was {old_scal[0].causality})" if old_scal else ""
        sw.prob(f"{what} is {'an' if bad[0].causality[0] in 'aeiou' else 'a'} {bad[0].causality} in "
                f"{new_file}, expected {'an' if r.causality[0] in 'aeiou' else 'a'} {r.causality}{was}")
        return
    if old_scal is not None and len(old_scal) != len(new_scal):
        sw.prob(f"{what} has {len(new_scal)} element{'s' if len(new_scal) != 1 else ''} in {new_file}, "
                f"expected {len(old_scal)} as in the current FMU")
        return
    peer_scal = None
    if r.peer is not None and r.peer[0] in peers:
        peer_scal = peers[r.peer[0]].port(r.peer[1])
        if peer_scal is not None and len(peer_scal) != len(new_scal):
            peer_scal = None   # a size mismatch with the peer is the normal check's to report
    for k, nv in enumerate(new_scal):
        _check_element(sw, r, nv, old_scal[k] if old_scal is not None else None,
                       peer_scal[k] if peer_scal is not None else None)


def _hint(sw: _Swap, r: _Ref, old_scal: list[Variable] | None, peers: dict[str, Interface]) -> str:
    """The new FMU's ports that could stand for a missing one: those of the same causality
    first, among them those of the same type, variability and size as the current port (or, the
    current FMU unread, as the connected peer's), then the rest, each group by name; and how
    to map one (the only Float64 continuous input is the obvious match for ``u``)."""
    ports = sw.new.port_names(r.causality)
    if not ports:
        return f"; it has no {r.causality}s"
    like = old_scal[0] if old_scal else None
    size = len(old_scal) if old_scal else None
    if like is None and r.peer is not None and r.peer[0] in peers:
        peer = peers[r.peer[0]].port(r.peer[1])
        like, size = (peer[0], len(peer)) if peer else (None, None)
    alike = ports
    if like is not None:
        alike = [p for p in ports if _alike(sw.new.port(p) or [], like, size, r.causality)]
    by_name = closest(r.var, alike, n=len(alike), cutoff=0.0)
    rest = [p for p in closest(r.var, ports, n=len(ports), cutoff=0.0) if p not in by_name]
    kind = f"{like.machine_type} {like.variability} " if like is not None else ""
    if len(alike) == 1 and like is not None:
        best: str | None = alike[0]
        head = f"; the only {kind}{r.causality} it has: {best}"
        if rest:
            head += f" (other {r.causality}s: {_short(rest, 6)})"
    else:
        first = f" (the {kind.strip()} ones first)" if by_name and like is not None and rest else ""
        head = f"; closest {r.causality}s it has: {_short((by_name + rest) if like is not None else rest, 6)}{first}"
        near = closest(r.var, alike, n=1)   # a name close enough to be the match (difflib's default ratio)
        best = near[0] if near else None
    how = (f"; map it with --map {r.var}={best} (in a scenario: map = {{{r.var} = \"{best}\"}} in "
           f"[components.{sw.name}])") if best else ""
    return head + how


def _alike(scal: list[Variable], like: Variable, size: int | None, causality: str) -> bool:
    """Same causality, type and (for inputs and outputs) variability, and the same size."""
    if not scal or scal[0].causality != causality or scal[0].machine_type != like.machine_type:
        return False
    if causality != "parameter" and scal[0].variability != like.variability:
        return False
    return size is None or len(scal) == size


def _check_element(sw: _Swap, r: _Ref, nv: Variable, ov: Variable | None, pv: Variable | None) -> None:
    """One scalar of a used port, new ``nv`` against the current ``ov`` and the connected ``pv``
    (either may be None): type, unit, and whether it can still be set or how it varies."""
    at, new_file = f"{r.where}: {sw.name}.{nv.name}", sw.new_file
    if ov is not None and _exact_type(sw.old, ov) != _exact_type(sw.new, nv):
        sw.prob(f"{at} changes type: expected {_exact_type(sw.old, ov)}, got {_exact_type(sw.new, nv)} in {new_file}")
        return
    if not _check_unit(sw, r, at, nv, ov, pv):
        return
    if r.causality == "parameter" and nv.variability == "constant":
        sw.prob(f"{at} is a constant in {new_file} and cannot be set")
    if r.causality == "output" and ov is not None and ov.variability != nv.variability:
        sw.note(f"{at}: variability {ov.variability} -> {nv.variability}")


def _exact_type(itf: Interface, v: Variable) -> str:
    """The type a variable holds, by its FMI 3 name (FMI 2 Real is Float64, Integer Int32, so an
    FMI 2 FMU and its FMI 3 export compare equal), with an enumeration's items."""
    if v.machine_type != "Enumeration":
        return v.machine_type
    items = itf.items(v) or {}
    return f"Enumeration({', '.join(f'{k}={n}' for k, n in sorted(items.items(), key=lambda kv: kv[1]))})"


def _check_unit(sw: _Swap, r: _Ref, at: str, nv: Variable, ov: Variable | None, pv: Variable | None) -> bool:
    """Units: a changed unit or one that differs from the connected peer's is a problem (the
    master converts none; a connection's factor/offset is the author's conversion, so there the
    peer's unit may differ, but a changed unit still is a problem: the factor was written for
    the old one); False then. A unit declared or dropped is a note."""
    new_file = sw.new_file
    peer_txt = f" (connected to {r.peer[0]}.{pv.name} [{pv.unit}])" if pv is not None and pv.unit else ""
    if ov is not None and ov.unit and nv.unit and ov.unit != nv.unit:
        sw.prob(f"{at} changes unit: expected [{ov.unit}], got [{nv.unit}] in {new_file}{peer_txt}")
        return False
    if pv is not None and pv.unit and nv.unit and pv.unit != nv.unit and not r.converts:
        sw.prob(f"{at} has unit [{nv.unit}] in {new_file}, but {r.peer[0]}.{pv.name} is [{pv.unit}]")
        return False
    if ov is not None and ov.unit != nv.unit:
        sw.note(f"{at}: unit " + (f"[{ov.unit}] becomes unspecified" if ov.unit else
                                   f"now declared [{nv.unit}] (was unspecified)"))
    return True


def _check_unconnected_inputs(sw: _Swap, referenced: dict[str, set[str]], new_is_block: bool) -> None:
    """Inputs of the new FMU the scenario neither connects nor sets, by the rule ``check`` applies
    to a scenario's own components (master/structure.py): a problem for one of this project's
    blocks and for an input without a start value, else a note (it keeps its start value, as FMI
    and SSP mean); so a swap and the scenario written with the new FMU agree."""
    name, old = sw.name, sw.old
    old_vars = {sw.tr(n) for n in old.variables} if old is not None else set()
    unconnected = [v for v in sw.new.of("input") if v.name not in referenced["input"]]
    refused = [v.name for v in unconnected if new_is_block or v.start is None]
    if refused:
        added = [n for n in refused if n not in old_vars]
        label = "new input" if added == refused and old is not None else "input"
        many = len(refused) > 1
        why = "" if new_is_block else f" and {'have' if many else 'has'} no start value"
        sw.prob(f"{name}: {label}{'s' if many else ''} {', '.join(refused)} of {sw.new_file} "
                f"{'are' if many else 'is'} not connected{why}; connect "
                f"{'them' if many else 'it'} or set a value in [components.{name}.inputs]")
    kept = [v for v in unconnected if v.name not in refused]
    if kept:
        shown = ", ".join(f"{v.name} = {_fmt_value(v.start)}" for v in kept[:12]) + (
            f", ... ({len(kept)} in all)" if len(kept) > 12 else "")
        new = all(v.name not in old_vars for v in kept) and old is not None
        sw.note(f"{name}: {'new ' if new else ''}input{'s' if len(kept) > 1 else ''} of {sw.new_file} not connected, "
                f"{'they keep their' if len(kept) > 1 else 'it keeps its'} start value: {shown}")


def _check_unused_ports(sw: _Swap, refs: list[_Ref], referenced: dict[str, set[str]]) -> None:
    """Outputs and parameters added or gone that the scenario does not use, and changed defaults
    of the parameters it does not set: notes."""
    name, old, new = sw.name, sw.old, sw.new
    # Port level (x, not x[1]..x[n]), so a vector that changes size is not also "new" and "gone".
    used = {r.var for r in refs if r.causality == "output"}
    old_ports, new_ports = old.port_names("output"), new.port_names("output")
    new_outs = [p for p in new_ports if sw.back(p) not in old_ports and sw.back(p) not in used]
    gone_outs = [p for p in old_ports if sw.tr(p) not in new_ports and p not in used]
    if new_outs:
        sw.note(f"{name}: new output{'s' if len(new_outs) > 1 else ''} {_short(new_outs)} (not used by the scenario)")
    if gone_outs:
        sw.note(f"{name}: output{'s' if len(gone_outs) > 1 else ''} {_short(gone_outs)} gone "
                f"(not used by the scenario)")
    for v in new.of("parameter"):
        if v.name in referenced["parameter"]:
            continue
        ov = old.variables.get(sw.back(v.name))
        if ov is None:
            sw.note(f"{name}: new parameter {v.name} (not set by the scenario: its default "
                    f"{_fmt_value(v.start) if v.start is not None else '(none)'} is used)")
        elif ov.start != v.start:
            sw.note(f"{name}: default of parameter {v.name} changes from {_fmt_value(ov.start)} to "
                    f"{_fmt_value(v.start)} (the scenario does not set it)")
        elif ov.unit and v.unit and ov.unit != v.unit:
            sw.note(f"{name}: unit of parameter {v.name} changes from [{ov.unit}] to [{v.unit}] "
                    f"(the scenario does not set it)")
    set_ports = {r.var for r in refs if r.causality == "parameter"}
    gone = [p for p in old.port_names("parameter") if new.port(sw.tr(p)) is None and p not in set_ports]
    if gone:
        sw.note(f"{name}: parameter{'s' if len(gone) > 1 else ''} {_short(gone)} gone (not set by the scenario)")


def _check_feedthrough(sw: _Swap, st_old: SystemStructure | None) -> None:
    """Direct dependencies of the outputs the loop reads, added or removed (their effect on the
    whole loop is :func:`_loop_effect`'s)."""
    name, old, new = sw.name, sw.old, sw.new
    if st_old is not None:
        outs = list(st_old.components[st_old.index(name)].outputs)
    else:
        outs = [v.name for v in old.of("output")]
    for out in outs:
        new_out = sw.tr(out)
        if new_out not in new.variables or new.variables[new_out].causality != "output":
            continue
        od, nd = _deps(old, out), _deps(new, new_out)
        o_all, n_all = (_all_inputs(old) if od is None else od), (_all_inputs(new) if nd is None else nd)
        o_all = {sw.tr(n) for n in o_all}   # in the new FMU's names
        added, removed = sorted(n_all - o_all), sorted(o_all - n_all)
        undeclared = (" (dependencies not declared by the new FMU: every input counts)"
                      if nd is None and od is not None else "")
        if added:
            sw.note(f"{name}.{out} now depends directly on {', '.join(added)} (feedthrough added){undeclared}")
        if removed:
            sw.note(f"{name}.{out} no longer depends directly on {', '.join(removed)} (feedthrough removed)")


def _check_step(sw: _Swap) -> None:
    """The communication step against what the new FMU can take: a shorter last step, a fixed
    internal step that must divide the steps, a DefaultExperiment step as a hint."""
    name, new_file, scen = sw.name, sw.new_file, sw.scen
    if not scen.timed:   # [simulation] has no usable stop or step (reported): no step to compare
        return
    m, h = scen.components[name].step_multiple, scen.step
    comm = m * h
    n = scen.n_steps
    short = n % m if m > 1 else 0
    if short and not sw.new.can_handle_variable_step:
        sw.prob(f"{name}: steps every {m} base steps ({comm:g} s), and the run ({n} base steps) ends with a "
                f"shorter step of {short * h:g} s, but {new_file} declares "
                f"canHandleVariableCommunicationStepSize=\"false\"; make stop - start a multiple of {comm:g} s")
    elif sw.old is not None and sw.old.can_handle_variable_step and not sw.new.can_handle_variable_step:
        sw.note(f"{name}: {new_file} cannot handle variable communication steps; the scenario uses a constant "
                f"step of {comm:g} s for it, so that is fine")
    else:
        sw.note(f"{name}: communication step {comm:g} s (step_multiple {m} x {h:g} s)")
    st_attr = step_attributes(sw.new_path)
    fixed = st_attr.get("fixed")
    for note in _fixed_step_notes(sw, n, h):
        sw.note(note)
    default = st_attr.get("default")
    if default is not None and default > 0 and fixed is None and not whole_steps(comm, default):
        sw.note(f"{name}: warning: {new_file} suggests a step of {default:g} s (DefaultExperiment), and the "
                f"scenario communicates every {comm:g} s, not a whole multiple of it; an FMU with a fixed-step "
                f"solver inside may reject or misintegrate that step")


def _fixed_step_notes(sw: _Swap, n_steps: int, h: float) -> list[str]:
    """The fixed-internal-step rule of ``check`` (master/checks.py), applied to the replacement."""
    c = sw.scen.components[sw.name]
    interface, _ = choose_interface(c, sw.new)
    slot = SimpleNamespace(name=sw.name, itf=sw.new, fmu_path=sw.new_path, step_multiple=c.step_multiple,
                           interface=interface)
    return fixed_step_notes(slot, n_steps, h)


def _check_state(sw: _Swap) -> None:
    """State save/restore, needed where the scenario declares ``needs_state = true``."""
    name, new_file = sw.name, sw.new_file
    where = sw.scen.state_needed(name)
    if where and not sw.new.can_get_set_state:
        sw.prob(f"{name}: {where} = true needs FMU state save/restore, but {new_file} declares "
                f"canGetAndSetFMUstate=\"false\"")
    elif sw.old is not None and sw.old.can_get_set_state and not sw.new.can_get_set_state:
        sw.note(f"{name}: {new_file} cannot save and restore its state (the scenario does not declare "
                f"needs_state; sweeps from a snapshot and rollback would need it)")
