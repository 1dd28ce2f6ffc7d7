"""Checks of a resolved scenario that go beyond the interfaces: what the run would otherwise fail on.

* This project's blocks validate their parameters when built (``Params.__post_init__``); the
  maths is FMI-free, so ``check`` builds each one's ``Params`` in-process and refuses a value the
  block would refuse at t = 0, with the block's own message.
* The run keeps every recorded row in memory until it ends; a record larger than the memory
  available is refused before anything runs.
* An FMI 3 FMU that declares a ``fixedInternalStepSize`` advances in whole internal steps: a
  communication step that is not a multiple of it is named (``check`` and ``check --swap`` use
  the one rule here, :func:`fixed_step_notes`).
* State save/restore where the scenario needs it, and step sizes an FMU declares it cannot take.
* A PythonFMU FMU of this project's blocks built from other code than the loaded ``components``
  (an SSP exported before a change): its face would refuse at t = 0; ``check`` reads its
  ``BUILD_HASH`` from the archive instead (:func:`stale_build_problem`).
"""
from __future__ import annotations

import os
import re
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import replace
from pathlib import Path

from orchestration.faces import built_face
from orchestration.files import PARTIAL, same_file_problem
from orchestration.fmi.describe import CO_SIMULATION, MODEL_EXCHANGE

_INDEX = re.compile(r"\[[0-9]+\]$")

# A communication step is "a whole number" of internal steps when the ratio is this close to an
# integer: ratios of decimal steps (0.001 / 0.0001) carry float rounding of a few ulps.
STEP_RATIO_TOL = 1e-9


def block_parameter_problems(comps: list, folder: Path | None = None) -> list[str]:
    """Build the ``Params`` of each of this project's blocks now (FMI-free, in-process), so that
    ``check`` refuses what the run would fail on at t = 0, with the block's own message.

    A parameter that names a file (``param(..., path=True)``: a table source's ``file``) is
    resolved first against the scenario's ``folder`` (:func:`scenario_file`), and the absolute
    path is what the run sets; a block that derives its outputs' units from its parameters
    (``output_units(params)``: a table's columns, from the file's header) gives them to the
    component's interface, so the recorded columns carry them.

    ``comps`` is the structure's CompStructure list (the type is not imported: structure imports
    this module). Third-party FMUs are not checked this way: their maths is not ours to import."""
    from components.core.block import ParamValues
    from components.registry import block_class

    out = []
    for cs in comps:
        if cs.registry_name is None:
            continue
        cls = block_class(cs.registry_name)
        where = f"[components.{cs.name}.parameters]"
        bad = _resolve_paths(cs, cls, folder, where)
        if bad:
            out += bad
            continue
        values = ParamValues(cls.Params)   # the assembly the FMU face and no-FMI use
        for var, v in cs.params:
            try:
                values.set(var.name, v)
            except KeyError:   # not a field of the block (a stale FMU): its interface was checked already
                pass
        try:
            params = values.params()
            units = cls.output_units(params) if hasattr(cls, "output_units") else {}
        except (ValueError, TypeError) as exc:   # the dataclasses' own "expected X, got Y"
            out.append(f"{where}: {cs.name} ({cs.registry_name}): invalid parameters: {exc}")
            continue
        if units:
            cs.itf = replace(cs.itf, variables={n: replace(v, unit=units[n]) if n in units else v
                                                for n, v in cs.itf.variables.items()})
    return out


def apply_block_declarations(comps: list) -> None:
    """What this project's blocks declare from their parameters, put on each CompStructure.

    * Units: a modelDescription's units are static, so a generic block (a gain, a sum, a PID)
      declares its signal ports' unit as "" (any) and takes the unit as a String parameter
      (``Block.UNIT_PARAMS``); each such port gets the unit the scenario gave, in a copy of the
      component's interface. The connection check then compares them as any declared units:
      deg into rad is refused (docs/fmu-face.md#units).
    * Inputs: ``OPTIONAL_INPUTS`` (a reset) may stay unconnected, held at their start values;
      ``unused_inputs`` (a signed sum's inputs past its signs) are not asked for, and a
      connection into one is refused.

    Blocks with invalid parameters were reported by :func:`block_parameter_problems` and keep
    their declared units."""
    import dataclasses

    from components.core.block import ParamValues
    from components.registry import block_class

    for cs in comps:
        if cs.registry_name is None:
            continue
        cls = block_class(cs.registry_name)
        scalars = {p.name: p.scalar_names() for p in cls.INPUTS}
        cs.optional_inputs = {n for port in getattr(cls, "OPTIONAL_INPUTS", ()) for n in scalars.get(port, ())}
        values = ParamValues(cls.Params)
        for var, v in cs.params:
            try:
                values.set(var.name, v)
            except KeyError:
                pass
        try:
            params = values.params()
        except (ValueError, TypeError):
            continue
        cs.unused_inputs = {n for port in cls.unused_inputs(params) for n in scalars.get(port, ())}
        units = {n: u for n, u in cls.port_units(params).items()
                 if n in cs.itf.variables and cs.itf.variables[n].unit != u}
        if units:
            variables = {n: (dataclasses.replace(v, unit=units[n]) if n in units else v)
                         for n, v in cs.itf.variables.items()}
            cs.itf = dataclasses.replace(cs.itf, variables=variables)


def unused_input_problems(comps: list, driven: dict) -> list[str]:
    """A connection into an input the block's parameters leave unused (``Block.unused_inputs``)."""
    out = []
    for (ci, name), src in sorted(driven.items()):
        if name in comps[ci].unused_inputs:
            cs = comps[ci]
            out.append(f"{cs.name}.{name}: connected from {src}, but {cs.name} ({cs.registry_name}) does not use "
                       f"this input with its parameters (e.g. a sum_n's inputs past its signs)")
    return out


def _resolve_paths(cs, cls, folder: Path | None, where: str) -> list[str]:
    """Replace each file parameter's text in ``cs.params`` by the absolute path it names."""
    from components.core.block import param_specs

    paths = {s.name for s in param_specs(cls.Params) if s.path}
    problems = []
    for k, (var, v) in enumerate(cs.params):
        if var.name in paths and isinstance(v, str) and v:
            found, problem = scenario_file(folder, v)
            if problem:
                problems.append(f"{where}: {cs.name}.{var.name}: {problem}")
            else:
                cs.params[k] = (var, str(found))
    return problems


def scenario_file(folder: Path | None, text: str) -> tuple[Path | None, str | None]:
    """The file a scenario's parameter names: a relative path is taken from the scenario's folder
    (never from the current directory), ``~`` is not expanded, and it must be an existing regular
    file (not a folder or a device); (its absolute, resolved path, None) or (None, the problem)."""
    if "\0" in text or "\n" in text:
        return None, f"expected a file path, got {text!r}"
    p = Path(text)
    if not p.is_absolute():
        if folder is None:
            return None, f"{text!r} is a relative path, and this scenario has no folder to take it from"
        p = folder / p
    try:
        p = p.resolve(strict=True)
    except (OSError, RuntimeError):
        return None, f"no such file: {p}"
    if not p.is_file():
        return None, f"{p} is not a regular file"
    return p, None


def record_size_problems(n_recorded: int, n_steps: int, interval: int, where: str = "[output]") -> list[str]:
    """Refuses a record that would not fit in memory: the run keeps every recorded row (time and
    the recorded variables, 8 bytes each) until it ends."""
    avail = available_memory()
    rows = n_steps // interval + 1
    need = (n_recorded + 1) * rows * 8
    if avail is None or need <= avail:
        return []
    return [f"{where}: the record needs {n_recorded + 1} columns x {rows} rows x 8 bytes = {need / 1e9:.3g} GB, "
            f"more than the {avail / 1e9:.3g} GB of memory available; expected fewer variables, a larger "
            f"[output].interval or a shorter run"]


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation (Linux's MemAvailable), or None if unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None


def step_attributes(path: Path | None) -> dict[str, float]:
    """``fixedInternalStepSize`` (FMI 3, key "fixed") and ``DefaultExperiment@stepSize`` (key
    "default") from an FMU's raw modelDescription.xml ({} where absent or unreadable)."""
    out: dict[str, float] = {}
    if path is None or not Path(path).is_file():
        return out
    try:
        with zipfile.ZipFile(path) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError, LookupError, ValueError):
        return out
    cs = root.find("CoSimulation")
    de = root.find("DefaultExperiment")
    for key, el, attr in (("fixed", cs, "fixedInternalStepSize"), ("default", de, "stepSize")):
        try:
            if el is not None and el.get(attr) is not None:
                out[key] = float(el.get(attr))
        except ValueError:
            pass
    return out


def whole_steps(step: float, of: float) -> bool:
    """``step`` is a whole number (>= 1) of steps ``of``, up to the rounding of decimal steps."""
    ratio = step / of
    return not (abs(ratio - round(ratio)) > STEP_RATIO_TOL * max(1.0, ratio) or round(ratio) < 1)


def fixed_step_notes(cs, n_steps: int, h: float) -> list[str]:
    """Warnings for a co-simulation component whose FMU declares a fixed internal step that does
    not divide its communication step (step_multiple x h) or its shorter last step.

    A warning, not a refusal: the Modelica Reference FMUs (fixedInternalStepSize 0.1 s to 1 s)
    then advance in whole internal steps only, so a stateful one reports at t the value of the
    last whole internal step before t (Dahlquist at a 0.25 s step: its value of 0.2 s at 0.25 s),
    while a stateless one (Feedthrough) is exact at any step. FMI 3.0 leaves the choice to the
    importer; the master cannot tell the two kinds apart from the model description."""
    if cs.interface != "co-simulation" or not cs.itf.fmi_version.startswith("3"):
        return []
    fixed = step_attributes(cs.fmu_path).get("fixed")
    if fixed is None or fixed <= 0:
        return []
    m = cs.step_multiple
    short = n_steps % m if m > 1 else 0
    out = []
    for label, step in (("communication step", m * h), ("last step", short * h)):
        if step > 0 and not whole_steps(step, fixed):
            out.append(f"{cs.name}: warning: {Path(cs.itf.source).name} has a fixed internal step of {fixed:g} s, "
                       f"which does not divide its {label} of {step:g} s: it advances in whole internal steps, so "
                       f"its outputs may lag the communication points; choose step_multiple (or the base step) so "
                       f"it does")
    return out


def state_problems(scen, comps: list) -> list[str]:
    """State save/restore where the scenario needs it (sweeps from a snapshot, rollback)."""
    out = []
    for cs in comps:
        where = scen.state_needed(cs.name)
        if where and cs.interface == MODEL_EXCHANGE:
            out.append(f"{cs.name}: {where} = true needs FMU state save/restore, which this master does not "
                       f"offer for a model-exchange component (its solver's state is not saved)")
        elif where and not cs.itf.can_get_set_state:
            out.append(f"{cs.name}: {where} = true needs FMU state save/restore, but "
                       f"{Path(cs.itf.source).name} declares canGetAndSetFMUstate=\"false\"")
    return out


def variable_step_problems(comps: list, n_steps: int, h: float,
                           where: str = "stop - start") -> list[str]:
    """Components whose FMU cannot take the step sizes this run would give it.

    The master's steps are constant (m*h for a component with step multiple m) except the last
    one of a component whose m does not divide the number of base steps; an FMU that declares
    ``canHandleVariableCommunicationStepSize="false"`` cannot take that shorter step.
    """
    out = []
    for cs in comps:
        m = cs.step_multiple
        if m > 1 and n_steps % m and not cs.itf.can_handle_variable_step and cs.interface == CO_SIMULATION:
            out.append(f"{cs.name}: {Path(cs.itf.source).name} declares canHandleVariableCommunicationStepSize="
                       f"\"false\", but with step_multiple = {m} its last step would be {(n_steps % m) * h:g} s "
                       f"instead of {m * h:g} s ({where} = {n_steps} base steps, not a multiple of {m}); "
                       f"expected {where} to be a multiple of {m * h:g} s")
    return out


def declared_feedthrough(comps: list, declared: dict[str, dict[str, list[str]]], problems: list[str],
                         notes: list[str]) -> None:
    """Apply a scenario's ``feedthrough`` tables (component -> output -> the inputs it depends on
    directly) to the components' interfaces, and say where FMI 1.0's silence is assumed.

    FMI 1.0 declares no output dependencies, so each output of an FMI 1.0 FMU is taken to depend
    on every input, which can make a false algebraic loop; the scenario may declare the truth
    (``feedthrough = {y = []}``: y depends on no input). A declaration replaces what an FMU of
    any version says."""
    for cs in comps:
        table = declared.get(cs.name) or {}
        where = f"[components.{cs.name}].feedthrough"
        if table:
            cs.itf.output_deps = dict(cs.itf.output_deps)
        for out, inputs in table.items():
            outs = cs.itf.port(out)
            if outs is None or any(v.causality != "output" for v in outs):
                problems.append(f"{where}: {cs.name} has no output {out!r}; its outputs: "
                                f"{', '.join(cs.itf.port_names('output')) or '(none)'}")
                continue
            deps: list[str] = []
            for name in inputs:
                scal = cs.itf.port(name)
                if scal is None or any(v.causality != "input" for v in scal):
                    problems.append(f"{where}.{out}: {cs.name} has no input {name!r}; its inputs: "
                                    f"{', '.join(cs.itf.port_names('input')) or '(none)'}")
                    continue
                deps += [v.name for v in scal]
            for v in outs:
                cs.itf.output_deps[v.name] = tuple(deps)
        if cs.itf.fmi_version.startswith("1"):
            left = [v.name for v in cs.itf.of("output") if cs.itf.output_deps.get(v.name) is None]
            if left and cs.inputs:
                port = _INDEX.sub("", left[0])
                notes.append(f"{cs.name}: FMI 1.0 declares no output dependencies, so "
                             f"{'every output is' if len(left) > 1 else left[0] + ' is'} taken to depend on every "
                             f"input; declare the true ones with feedthrough = {{{port} = [...]}} in "
                             f"[components.{cs.name}]")


def conformance(comps: list, scen, strict: bool, problems: list[str], notes: list[str]) -> None:
    """FMUs whose model description breaks the standard without making them unusable (FMPy's
    validation; orchestration/fmi/conformance.py): a warning note, or with ``strict`` a problem."""
    from orchestration.fmi.conformance import conformance_message, validation_problems

    for cs in comps:
        c = scen.components.get(cs.name)
        if c is None or c.registry_name is not None or cs.fmu_path is None or cs.itf.fmi_version == "python":
            continue
        found = validation_problems(cs.fmu_path)
        if not found:
            continue
        msg = conformance_message(cs.name, cs.fmu_path, found)
        if strict:
            problems.append(f"{msg}; refused by --strict")
        else:
            notes.append(f"warning: {msg}; loaded anyway (--strict refuses it)")


def interface_declarations(comps: list, scen, problems: list[str], notes: list[str]) -> None:
    """What the scenario declares about its FMUs' interfaces (``feedthrough``) and what FMPy's
    validation says of their model descriptions (warnings, or problems under ``--strict``)."""
    declared_feedthrough(comps, {n: c.feedthrough for n, c in scen.components.items()}, problems, notes)
    conformance(comps, scen, scen.strict, problems, notes)


def output_dir_problems(out: Path, what: str) -> list[str]:
    """Whether results can be written into folder ``out`` (created if missing), checked by
    creating it and a scratch file in it, before any FMU is loaded: permission bits say little
    to root, and a read-only file system or a path through a file says nothing until written."""
    if out.exists() and not out.is_dir():
        return [f"{what} {out}: expected a folder to write into, but it is an existing file"]
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as exc:
        return [f"{what} {out}: the results cannot be written there ({exc.strerror or exc})"]
    return []


def run_output_names(stem: str) -> list[str]:
    """The files a run may write into its output folder (``<stem>`` is the scenario file's stem)."""
    from orchestration.master.resultfiles import FORMATS
    return [name for fmt in FORMATS for name in (f"{stem}.{fmt}", f"{stem}.{fmt}{PARTIAL}")] + [
        "run.json", f"{stem}.png", "profile.csv"]


def run_output_problems(out: Path, st, what: str = "--out") -> list[str]:
    """The files a run of structure ``st`` writes into folder ``out``: none may be a folder (a
    rename onto it would fail only after the run), nor one of the run's inputs (the scenario file,
    an FMU)."""
    inputs = [("the scenario", Path(st.scenario.source))]
    inputs += [(f"the FMU of {cs.name}", Path(cs.fmu_path)) for cs in st.components if cs.fmu_path is not None]
    problems = []
    for name in run_output_names(Path(st.scenario.source).stem):
        target = out / name
        if target.is_dir():
            problems.append(f"{what} {out}: {name} is a folder there, where the run writes a file of that name; "
                            f"expected another --out or the folder moved away")
            continue
        same = same_file_problem(target, inputs, f"{what} {out}: the run writes")
        if same:
            problems.append(same)
    return problems


def stale_build_problem(path: Path) -> str | None:
    """Why a PythonFMU face of this project's blocks would refuse to instantiate here, read without
    instantiating it: its ``BUILD_HASH`` is not the hash of the ``components`` this process loaded
    (the face compares the two at t = 0, PythonFMU defect B); None for any other FMU."""
    from components.provenance import block_source_hash

    face = built_face(path)
    if face is None:
        return None
    face_module, module, built = face
    try:
        loaded = block_source_hash(module, face_module)
    except (OSError, ValueError):
        return None
    if loaded == built:
        return None
    return (f"{path.name} was built from version {built} of the code its block {module} runs, but this "
            f"checkout's components package has version {loaded}: it would fail at t = 0; rebuild it "
            f"(make fmus) and export again")
