"""What other tools do with our SSP export, said in the archive, and ``export-ssp --inline-parameters``.

:func:`other_tools_note` is the note every export writes into the archive (NOTE_NAME) and prints:
what FMPy's ``fmpy.ssp`` and libcosim leave out of the scenario and which of our algorithms each
equals. Read from their code and measured on our exports (FMPy 0.3.32, libcosimpy 0.0.6;
tests/exchange/test_ssp_other_tools.py):

* ``fmpy.ssp.simulate_ssp`` steps every FMU once per step on the others' outputs of the step
  before (our Jacobi mode; it labels each row with the start of the step whose end it holds). It
  reads the parameter bindings but sets none (a user passes them as ``parameter_set``), applies
  no ``LinearTransformation`` or mapping transformation, starts every connector at 0.0, steps
  every FMU at one step (no step multiples), and runs FMI 1.0 and 2.0 co-simulation FMUs only.
* libcosim applies the bindings and linear transformations; its fixed-step algorithm is our
  Jacobi mode too.
* Neither reads our annotations (a delay, a step multiple, the algorithm).

:func:`inline_fmu` is ``--inline-parameters``: an FMU copy of one of our blocks whose defaults
are the scenario's values, so that a tool that applies no bindings (FMPy) runs the same model.
The copy holds ``resources/marine_fmu_defaults.json`` (components/fmu/core.INLINE_DEFAULTS),
which the face reads at instantiation, and a modelDescription.xml whose start values say the same.
"""
from __future__ import annotations

import io
import json
import xml.etree.ElementTree as ET
import zipfile
from typing import Any

from components.fmu.core import INLINE_DEFAULTS
from orchestration.formats.ssp_schema import SspError

#: The note's file in the archive (beside the FMUs; no SSP tool reads it).
NOTE_NAME = "resources/marine-fmu-notes.txt"
#: Where the note says to compare (the algorithm both other tools equal).
JACOBI = "`run SCENARIO --algorithm jacobi`"


def inline_values(cs) -> list[tuple[Any, Any]]:
    """(variable, value) of every value the SSD binds for component ``cs``: parameters, fixed
    inputs and String inputs' fixed values (as ssp_write's parameter bindings)."""
    fixed = [(v, cs.inputs[v.name].value) for v in cs.itf.of("input")
             if v.name in cs.inputs and cs.inputs[v.name].kind == "fixed"]
    return list(cs.params) + fixed + list(cs.start_values)


def transformed(st) -> list[str]:
    """``src -> dst (factor f, offset o)`` or ``src -> dst (map)`` of each transformed connection."""
    out = []
    for c in st.scenario.connections:
        if c.transform:
            kind = "map" if "map" in c.transform else \
                f"factor {c.transform.get('factor', 1.0):.10g}, offset {c.transform.get('offset', 0.0):.10g}"
            out.append(f"{c.src} -> {c.dst} ({kind})")
    return out


def inline_problems(st) -> list[str]:
    """Why ``--inline-parameters`` cannot make FMPy run this scenario as written (empty: it can)."""
    from orchestration.faces import built_face

    problems = [f"connection {t}: FMPy applies no transformation and --inline-parameters cannot fold one into an "
                f"FMU; export without --inline-parameters (libcosim and this project apply it) or put a gain "
                f"component into the scenario in its place" for t in transformed(st)]
    for cs in st.components:
        changed = [v.name for v, x in inline_values(cs) if v.start is None or x != v.start]
        if not changed:
            continue
        face = built_face(cs.fmu_path)
        if face is None or face[0] != "components.fmu.face":
            what = "an FMI 3.0 build of one of this project's blocks" if face else "not one of this project's blocks"
            problems.append(f"component {cs.name}: its FMU {cs.fmu_path.name} is {what}, so the defaults of "
                            f"{', '.join(changed)} cannot be rewritten (--inline-parameters rewrites the FMI 2.0 "
                            f"FMUs `make fmus` builds); export without --inline-parameters and give the tool the "
                            f"parameter bindings (fmpy.ssp: parameter_set=...)")
    return problems


def _start_text(var, value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if var.type == "Real" or isinstance(value, float):
        return repr(float(value))
    return str(value)


def inline_fmu(cs) -> bytes:
    """The archive of an FMU copy of component ``cs`` (one of our FMI 2.0 blocks) whose defaults
    are the scenario's values: INLINE_DEFAULTS added under resources/, modelDescription.xml's
    start values rewritten to match."""
    values = inline_values(cs)
    inputs = {v.name for v in cs.itf.of("input")}
    defaults = {"parameters": {v.name: x for v, x in values if v.name not in inputs},
                "inputs": {v.name: x for v, x in values if v.name in inputs}}
    out = io.BytesIO()
    with zipfile.ZipFile(cs.fmu_path) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info.filename)
            if info.filename == "modelDescription.xml":
                data = _rewrite_starts(data, {v.name: _start_text(v, x) for v, x in values}, cs.fmu_path.name)
            if info.filename != f"resources/{INLINE_DEFAULTS}":
                dst.writestr(info, data)
        dst.writestr(f"resources/{INLINE_DEFAULTS}", json.dumps(defaults, indent=1) + "\n")
    return out.getvalue()


def _rewrite_starts(xml: bytes, starts: dict[str, str], fmu_name: str) -> bytes:
    root = ET.fromstring(xml)
    seen = set()
    for sv in root.iter("ScalarVariable"):
        name = sv.get("name")
        if name in starts:
            typed = next(iter(sv), None)
            if typed is None:
                raise SspError(f"{fmu_name}: variable {name!r} has no type element to hold its start value")
            typed.set("start", starts[name])
            seen.add(name)
    missing = sorted(set(starts) - seen)
    if missing:   # a bug here (the structure's variables come from this description): say so
        raise SspError(f"{fmu_name}: modelDescription.xml has no variables {', '.join(missing)}")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def other_tools_note(st, inline: bool) -> list[str]:
    """The note's paragraphs: what fmpy.ssp and libcosim run of this export, and which of our
    algorithms each equals."""
    bound = [cs.name for cs in st.components if inline_values(cs)]
    trans = transformed(st)
    delays = [f"{c.src} -> {c.dst}" for c in st.scenario.connections if c.delay]
    multi = [f"{cs.name} (every {cs.step_multiple} steps)" for cs in st.components if cs.step_multiple != 1]
    unsupported = [cs.name for cs in st.components if cs.itf.fmi_version.startswith("3") or
                   cs.interface == "model-exchange"]
    algorithm = ("the scenario's own algorithm" if st.algorithm == "jacobi" else
                 f"not the scenario's {st.algorithm} (the default of `run`)")
    notes = [f"Algorithm: FMPy's fmpy.ssp and libcosim both step every FMU on the others' outputs of the step "
             f"before: this project's Jacobi mode, {algorithm}. Compare them with {JACOBI}; fmpy.ssp labels "
             f"each row with the start of the step whose end values it holds (its row k is our row k + 1), and "
             f"it starts every connector at 0.0 where libcosim and this project pass the sources' initial values "
             f"along the connections before the first step (a source that starts away from 0 differs there)."]
    if bound and inline:
        notes.append(f"Parameters: FMPy (fmpy.ssp) ignores the SSD's parameter bindings; with --inline-parameters "
                     f"the FMU copies of {', '.join(bound)} carry the scenario's values as their defaults "
                     f"(resources/{INLINE_DEFAULTS} inside each, read at instantiation, and the start values in its "
                     f"modelDescription.xml), so FMPy runs the same model without being given them.")
    elif bound:
        notes.append(f"Parameters: FMPy (fmpy.ssp) ignores the SSD's parameter bindings (of {', '.join(bound)}): "
                     f"it reads them but sets no value, so it runs every FMU with its own defaults, another "
                     f"model. Give them to simulate_ssp(parameter_set=...) or export with --inline-parameters. "
                     f"libcosim applies them.")
    if trans:
        notes.append(f"Transformations: FMPy (fmpy.ssp) ignores every LinearTransformation and mapping "
                     f"transformation, so it passes these values unchanged: {'; '.join(trans)}. libcosim applies "
                     f"linear transformations.")
    if delays:
        notes.append(f"Delays: SSP 1.0 has none; the delays of {', '.join(delays)} are kept only in a marine-fmu "
                     f"annotation, which every other tool ignores (it runs them without the delay).")
    if multi:
        notes.append(f"Step multiples: kept only in a marine-fmu annotation; FMPy and libcosim step every FMU at the "
                     f"base step: {', '.join(multi)}.")
    if st.scenario.coupling.variable_step:
        notes.append("Variable step: the scenario's error-controlled communication step (variable_step) is this "
                     "project's own and is not in the SSD; FMPy and libcosim step at the fixed base step. Compare "
                     "them with this project's fixed step (variable_step = false).")
    if unsupported:
        notes.append(f"FMPy's fmpy.ssp runs FMI 1.0 and 2.0 co-simulation FMUs only, not {', '.join(unsupported)}.")
    notes.append("This project's master reads everything above back as written (run ARCHIVE.ssp).")
    return notes


__all__ = ["NOTE_NAME", "inline_fmu", "inline_problems", "inline_values", "other_tools_note", "transformed"]
