"""``check --swap``: what replacing a component's FMU changes, from modelDescription.xml only.

OMSimulator's ``replaceComponent(dryRun=True)`` lists the connections a swap would drop. This diff
compares the component's current interface (its FMU, or its Python block when the FMU is not
built) with the replacement's, for everything the scenario uses of it:

* every connection end, fixed input, recorded output and parameter that names the component:
  variable missing (with the closest names the new FMU has), causality, exact type (FMI 3 names:
  FMI 2 Real is Float64, so an FMI 2 FMU and its FMI 3 export agree), vector size, unit;
* inputs the new FMU adds (left unconnected), parameters and outputs added or gone, defaults that
  change for parameters the scenario does not set;
* feedthrough (output ``dependencies``) added or removed, and what that does to the whole loop:
  a new algebraic loop (the cycle is named) or a different stepping order;
* step-size compatibility: the communication step ``step_multiple * h``, a shorter last step that
  needs ``canHandleVariableCommunicationStepSize``, an FMI 3 ``fixedInternalStepSize`` that does
  not divide the communication step (a warning, by the rule plain ``check`` applies:
  ``master.checks.fixed_step_notes``), an FMI 2 ``DefaultExperiment`` step as a hint;
* state save/restore where the scenario declares ``needs_state = true``;
* FMI version, generating tool and platform binaries.

Unsafe changes are *problems* (``check --swap`` exits 2 and lists all of them), safe ones *notes*.
The normal check of the swapped scenario runs as well; its problems are listed after the diff.
Nothing here loads FMU code. The per-component checks are in :mod:`orchestration.exchange.swap.diff`;
this module adds what the swap does to the whole loop, and the report.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Sequence

from orchestration.exchange.swap.diff import ComponentDiff, _label, diff_component, translate
from orchestration.fmi.arrays import sized
from orchestration.fmi.describe import DescribeError, Interface, from_block, read_fmu
from orchestration.errors import ScenarioError
from orchestration.master.scenario import Component, load_raw
from orchestration.master.ordering import find_algebraic_loops, schedule
from orchestration.master.structure import SystemStructure
from orchestration.paths import FMU_DIR


@dataclass
class SwapReport:
    """The whole answer of ``check --swap``."""

    scenario: str
    diffs: list[ComponentDiff] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)         # not tied to one component (loops, bad --swap)
    notes: list[str] = field(default_factory=list)            # stepping order and the like
    check_problems: list[str] = field(default_factory=list)   # the master's check of the swapped scenario
    structure: SystemStructure | None = None                  # the swapped scenario, when it checks out

    @property
    def diff_problems(self) -> list[str]:
        out = list(self.problems)
        for d in self.diffs:
            out += d.problems
        return out

    @property
    def other_problems(self) -> list[str]:
        """The check's problems the diff does not already explain (same culprit prefix, or a loop)."""
        mine = self.diff_problems
        prefixes = {p.split(": ", 1)[0] for p in mine}
        loop = any("algebraic loop" in p for p in mine)
        return [p for p in self.check_problems
                if p not in mine and p.split(": ", 1)[0] not in prefixes
                and not (loop and p.startswith("algebraic loop"))]

    @property
    def all_problems(self) -> list[str]:
        return self.diff_problems + self.other_problems

    @property
    def ok(self) -> bool:
        return not self.all_problems

    def format(self) -> str:
        lines = []
        for d in self.diffs:
            lines.append(f"swap {d.component}: {d.old_source} -> {d.new_source}")
            if d.problems:
                lines.append(f"  problems ({len(d.problems)}):")
                lines += [f"    - {p}" for p in d.problems]
            if d.notes:
                lines.append(f"  notes ({len(d.notes)}):")
                lines += [f"    - {n}" for n in d.notes]
            if not d.problems and not d.notes:
                lines.append("  no interface change")
        if self.problems:
            lines.append(f"problems of the scenario with the swap ({len(self.problems)}):")
            lines += [f"  - {p}" for p in self.problems]
        if self.notes:
            lines += [f"note: {n}" for n in self.notes]
        extra = self.other_problems
        if extra:
            lines.append(f"the scenario check with the swap also reports ({len(extra)}):")
            lines += [f"  - {p}" for p in extra]
        n = len(self.all_problems)
        lines.append(f"{self.scenario}: swap is safe" if n == 0 else
                     f"{self.scenario}: swap is NOT safe ({n} problem{'s' if n != 1 else ''})")
        return "\n".join(lines)


def _interface(c: Component, no_fmi: bool) -> tuple[Interface | None, str, str | None]:
    """(interface, source label, problem) of a component as the scenario names it."""
    from components.registry import block_class, block_paths

    if c.path is not None and c.path.exists() and not no_fmi:
        try:
            return _sized(read_fmu(c.path), c), _label(c.path), None
        except DescribeError as exc:
            return None, _label(c.path), str(exc)
    if c.registry_name is not None:
        try:
            src = block_paths()[c.registry_name]
            return from_block(block_class(c.registry_name), src), f"{c.registry_name} (Python block {src})", None
        except Exception as exc:  # noqa: BLE001 - a broken block is reported, not raised
            return None, c.registry_name, f"block {c.registry_name!r} cannot be loaded: {exc}"
    if c.path is not None:
        return None, _label(c.path), f"FMU file {c.path} does not exist"
    return None, str(c.fmu), f"{c.fmu!r} cannot be resolved"


def _sized(itf: Interface, c: Component) -> Interface:
    """An FMI 3 FMU's arrays as their elements (as the structure sees them), sized by the
    structural parameters the scenario sets (fmi/arrays.py); a size problem is check's to report."""
    given = {k: v for k, v in c.parameters.items()
             if k in itf.variables and itf.variables[k].causality == "structuralParameter"}
    return sized(itf, given)[0]


def _order(comps, phase_a) -> list[str]:
    out: list[str] = []
    for ci, kind, _names in phase_a:
        nm = comps[ci].name
        if kind == "get" and nm not in out:
            out.append(nm)
    return out


def _loop_effect(st_old: SystemStructure, new_itfs: dict[str, Interface], report: SwapReport,
                 maps: dict[str, tuple[dict[str, str], dict[str, str]]] | None = None) -> None:
    """Re-derive algebraic loops and the stepping order with the new FMUs' feedthrough (``maps``:
    a swapped component's (current, new) port maps: its names are the current FMU's here)."""
    comps = st_old.components
    swapped = {i for i, c in enumerate(comps) if c.name in new_itfs}
    maps = maps or {}

    def deps(ci: int, out: str) -> tuple[str, ...]:
        cs = comps2[ci]
        itf = new_itfs[cs.name] if ci in swapped else cs.itf
        old_map, new_map = maps.get(cs.name, ({}, {}))
        if ci in swapped:
            out = translate(out, old_map, new_map)
        if ci in swapped and (out not in itf.variables or itf.variables[out].causality != "output"):
            itf, out = cs.itf, translate(out, new_map, old_map)   # missing in the new FMU: reported already
            old_map, new_map = {}, {}
        d = itf.output_deps.get(out)
        names = [v.name for v in itf.of("input")] if d is None else list(d)
        if ci in swapped:
            names = [translate(n, new_map, old_map) for n in names]
        # Only inputs the scenario resolved can order anything; new unconnected inputs are problems.
        return tuple(n for n in names if n in cs.inputs)

    comps2 = [replace(cs, feedthrough_inputs=set()) for cs in comps]
    for i, cs in enumerate(comps2):
        for out in cs.outputs:
            cs.feedthrough_inputs.update(deps(i, out))
    loops = find_algebraic_loops(comps2, deps)
    for cycle in loops:
        names = sorted({comps2[c].name for c, _ in cycle})
        path = " -> ".join(f"{comps2[c].name}.{v}" for c, v in cycle)
        culprit = sorted({comps2[c].name for c, _ in cycle if c in swapped})
        report.problems.append(
            f"the feedthrough of the new {', '.join(culprit) or 'FMU'} closes an algebraic loop through "
            f"{', '.join(names)}: {path}; break it with `delay = 1` on one of its connections, or use an FMU "
            f"whose output there is state-only")
    if loops:
        return
    try:
        phase_a, _ = schedule(comps2, deps, st_old.algorithm)
    except ScenarioError:  # pragma: no cover - excluded by find_algebraic_loops
        return
    before, after = _order(comps, st_old.phase_a), _order(comps2, phase_a)
    if before != after:
        report.notes.append(f"stepping order changes: {' -> '.join(before)}  becomes  {' -> '.join(after)}")
    else:
        report.notes.append(f"stepping order unchanged: {' -> '.join(before)}")


def swap_report(path: str | Path, swaps: dict[str, str], no_fmi: bool = False,
                overrides: dict[str, Any] | None = None, fmu_dir: Path = FMU_DIR, *, stop: float | None = None,
                algorithm: str | None = None, strict: bool = False, fmu_path: Sequence[str | Path] = (),
                maps: dict[str, dict[str, str]] | None = None) -> SwapReport:
    """Diff every swapped component against its current interface, then check the swapped scenario.
    ``stop``, ``algorithm``, ``strict`` and ``fmu_path`` load both variants as ``check_scenario``
    loads one; ``maps`` (``--map``): a swapped component's FMU names for the scenario's port names.

    Raises :class:`ScenarioError` only when the scenario file itself cannot be read; everything
    the swap changes is in the returned report (``report.ok`` is False when it is unsafe).
    """
    from orchestration.master.api import check_loaded

    overrides = dict(overrides or {})
    report = SwapReport(str(path))
    problems: list[str] = []
    loading: dict[str, Any] = {"stop": stop, "algorithm": algorithm, "strict": strict, "fmu_path": fmu_path}
    scen = load_raw(path, problems, fmu_dir, **loading)
    if scen is None:
        raise ScenarioError(problems or ["incomplete scenario"], str(path))
    new_problems: list[str] = []
    scen_new = load_raw(path, new_problems, fmu_dir, swaps=swaps, maps=maps, **loading)
    for comp in swaps:
        if comp not in scen.components:
            report.problems.append(f"--swap {comp}=...: no component {comp!r}; components: {', '.join(scen.components)}")

    try:
        st_old = check_loaded(scen, problems, path, no_fmi, overrides, need_stop=False)
    except ScenarioError as exc:
        st_old = None
        report.notes.append(f"the scenario does not pass check without the swap either ({len(exc.problems)} "
                            f"problem{'s' if len(exc.problems) != 1 else ''}); the stepping order is not compared")
    peers: dict[str, Interface] = {}
    if st_old is not None:
        peers = {c.name: c.itf for c in st_old.components}
    else:
        for nm, c in scen.components.items():
            itf, _src, _p = _interface(c, no_fmi)
            if itf is not None:
                peers[nm] = itf

    new_itfs: dict[str, Interface] = {}
    for comp in swaps:
        if comp not in scen.components or scen_new is None or comp not in scen_new.components:
            continue
        c_new = scen_new.components[comp]
        new_itf, new_src, problem = _interface(c_new, no_fmi=False) if c_new.path is not None else (None, str(swaps[comp]), None)
        if c_new.path is None:
            problem = next((p.split(": ", 1)[1] for p in new_problems if p.startswith(f"[components.{comp}].fmu")),
                           f"{swaps[comp]!r} cannot be resolved")
        if new_itf is None:
            d = ComponentDiff(comp, _interface(scen.components[comp], no_fmi)[1], new_src)
            d.problems.append(f"--swap {comp}={swaps[comp]}: {problem}")
            report.diffs.append(d)
            continue
        new_itfs[comp] = new_itf
    for comp, new_itf in new_itfs.items():
        peers[comp] = new_itf
    for comp, new_itf in new_itfs.items():
        old_itf, old_src, problem = _interface(scen.components[comp], no_fmi)
        d = diff_component(comp, scen, old_itf, new_itf, scen_new.components[comp].path, overrides, st_old, peers,
                           new_map=scen_new.components[comp].map,
                           new_is_block=scen_new.components[comp].registry_name is not None)
        if old_itf is None:
            d.old_source = old_src
            d.notes.insert(0, f"{comp}: the current {old_src} cannot be read ({problem}); the new FMU is compared "
                              f"with the scenario only")
        report.diffs.append(d)
    if st_old is not None and new_itfs:
        names = {c: (scen.components[c].map, scen_new.components[c].map) for c in new_itfs}
        _loop_effect(st_old, new_itfs, report, names)

    try:
        report.structure = check_loaded(scen_new, new_problems, path, no_fmi, overrides, need_stop=False)
    except ScenarioError as exc:
        report.check_problems = list(exc.problems)
    return report
