"""``check --swap`` / ``run --swap``: the interface diff of a replacement FMU, culprit by culprit.

The compatible replacement is a native C FMU (tests/exchange/cfmu.py, compiled with gcc) that is
run; every incompatible one is a built FMU whose modelDescription.xml was edited, and is only
checked, never run (its binary still implements the original model).
"""
from __future__ import annotations

import re
import shutil
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from orchestration import ScenarioError, check_scenario, run_scenario
from orchestration.cli import main
from orchestration.exchange.swap.report import swap_report

from tests.core.helpers import scenario, write

from .helpers import derive_fmu, set_output_dependencies, variable

pytestmark = pytest.mark.fmu
PROJECT = Path(__file__).resolve().parents[2]
DEMO = PROJECT / "scenarios/demo/lag_loop.toml"
CASE_A = PROJECT / "scenarios/mpc/case_a.toml"
# The C lag uses the same exact ZOH formula as the Python block, compiled without FMA
# contraction: the loop through it repeats the PythonFMU loop to rounding.
SAME_AS_PYTHON = 1e-12


@pytest.fixture(scope="module")
def c_fmus(tmp_path_factory):
    if shutil.which("gcc") is None:
        pytest.skip("gcc is needed to compile the native stand-in FMUs")
    from tests.exchange.cfmu import build_lag, build_saturation_1

    d = tmp_path_factory.mktemp("cfmu_swap")
    return {"lag": build_lag(d), "sat": build_saturation_1(d)}


def _derive(fmus_built: Path, tmp_path: Path, block: str, name: str, edit) -> Path:
    return derive_fmu(fmus_built / f"{block}.fmu", tmp_path / f"{name}.fmu", edit)


def _scenario_with(tmp_path: Path, text_edit) -> Path:
    p = tmp_path / "scen.toml"
    p.write_text(text_edit(DEMO.read_text(encoding="utf-8")), encoding="utf-8")
    return p


# ---------------------------------------------------------------------------------------------
# a compatible native FMU
# ---------------------------------------------------------------------------------------------
def test_compatible_native_fmus_pass_the_check_and_run(fmus_built, c_fmus, tmp_path, capsys):
    swaps = ["--swap", f"plant={c_fmus['lag']}", "--swap", f"sat={c_fmus['sat']}"]
    before = DEMO.read_bytes()
    assert main(["check", str(DEMO), *swaps]) == 0
    out = capsys.readouterr().out
    assert "swap is safe" in out
    assert "stepping order unchanged: ref -> plant -> err -> ctrl -> sat" in out
    assert main(["run", str(DEMO), *swaps, "--out", str(tmp_path / "swapped"), "--no-plot", "-q"]) == 0
    out = capsys.readouterr().out
    assert "swap is safe" in out and "OK (FMU)" in out
    assert DEMO.read_bytes() == before            # the scenario file is not edited
    ref = run_scenario(DEMO)
    swapped = run_scenario(DEMO, swaps={"plant": str(c_fmus["lag"]), "sat": str(c_fmus["sat"])})
    assert swapped.ok, swapped.error
    np.testing.assert_allclose(swapped.signal("plant.y"), ref.signal("plant.y"), rtol=0, atol=SAME_AS_PYTHON)
    assert abs(swapped.signal("plant.y")[-1] - 0.8) < 1e-3   # the loop's analytic steady state 4/5


def test_swap_accepts_a_path_outside_the_project_and_reports_safe_notes(fmus_built, c_fmus):
    rep = swap_report(DEMO, {"plant": str(c_fmus["lag"])})
    assert rep.ok, rep.format()
    (d,) = rep.diffs
    assert d.component == "plant" and d.old_source == "fmus/lag.fmu"
    assert any("new model 'lag_c'" in n and "C stand-in" in n for n in d.notes)
    assert any("communication step 0.001 s" in n for n in d.notes)
    assert rep.structure is not None and rep.structure.components[rep.structure.index("plant")].itf.model_name == "lag_c"


# ---------------------------------------------------------------------------------------------
# incompatible replacements: each reported with its culprit named
# ---------------------------------------------------------------------------------------------
def test_missing_variable_is_named_with_the_closest_names(fmus_built, tmp_path, capsys):
    fmu = _derive(fmus_built, tmp_path, "lag", "lag_renamed", lambda r: variable(r, "u").set("name", "u_in"))
    assert main(["check", str(DEMO), "--swap", f"plant={fmu}"]) == 2
    cap = capsys.readouterr()
    assert re.search(r"connection sat\.y -> plant\.u: lag_renamed\.fmu has no input 'u' .*the only Float64 continuous "
                     r"input it has: u_in; map it with --map u=u_in", cap.out)
    # The unconnected new input is what `check` says of a scenario written with that FMU: it
    # keeps its start value (a note), not a second problem (issue 27: one rule in both places).
    assert "plant: new input of lag_renamed.fmu not connected, it keeps its start value: u_in = 0" in cap.out
    assert "swap is NOT safe (1 problem)" in cap.out
    assert "error: the swap is not safe" in cap.err


def test_missing_parameter_the_scenario_sets_is_named(fmus_built, tmp_path):
    fmu = _derive(fmus_built, tmp_path, "lag", "lag_no_K", lambda r: variable(r, "K").set("name", "gain"))
    rep = swap_report(DEMO, {"plant": str(fmu)})
    assert not rep.ok
    assert any(re.match(r"\[components\.plant\.parameters\]: lag_no_K\.fmu has no parameter 'K' .*closest "
                        r"parameters it has: .*gain", p) for p in rep.all_problems), rep.format()


def test_vector_size_change_is_a_problem(fmus_built):
    rep = swap_report(DEMO, {"sat": str(fmus_built / "saturation_3.fmu")})
    assert any("sat.lower has 3 elements in saturation_3.fmu, expected 1" in p for p in rep.all_problems), rep.format()
    assert any("sat.y has 3 elements in saturation_3.fmu, expected 1" in p for p in rep.all_problems), rep.format()


def test_unit_change_of_a_parameter_the_scenario_sets(fmus_built, tmp_path, capsys):
    fmu = _derive(fmus_built, tmp_path, "lag", "lag_ms", lambda r: variable(r, "T")[0].set("unit", "ms"))
    # The normal check cannot see it (a parameter value carries no unit): only the diff does.
    check_scenario(DEMO, swaps={"plant": str(fmu)})
    assert main(["check", str(DEMO), "--swap", f"plant={fmu}"]) == 2
    assert "[components.plant.parameters]: plant.T changes unit: expected [s], got [ms] in lag_ms.fmu" in capsys.readouterr().out


def test_unit_change_on_a_connection_names_both_ends(fmus_built, tmp_path):
    fmu = _derive(fmus_built, tmp_path, "mpc_plant", "squid_deg", lambda r: variable(r, "y[4]")[0].set("unit", "deg"))
    rep = swap_report(CASE_A, {"plant": str(fmu)})
    assert not rep.ok
    assert ("connection plant.y -> est.y_m: plant.y[4] changes unit: expected [rad], got [deg] in squid_deg.fmu "
            "(connected to est.y_m[4] [rad])") in rep.all_problems, rep.format()
    assert any("unit mismatch plant.y[4] [deg] -> est.y_m[4] [rad]" in p for p in rep.check_problems)
    # The refused element is not reported a second time as "est: input y_m[4] is not connected".
    assert not any("not connected" in p for p in rep.all_problems), rep.format()


def test_unit_declared_where_it_was_unspecified_is_only_a_note(fmus_built, tmp_path):
    fmu = _derive(fmus_built, tmp_path, "lag", "lag_y_m", lambda r: variable(r, "y")[0].set("unit", "m"))
    rep = swap_report(DEMO, {"plant": str(fmu)})
    assert rep.ok, rep.format()
    assert any("plant.y: unit now declared [m] (was unspecified)" in n for n in rep.diffs[0].notes)


def test_feedthrough_that_closes_a_loop_names_the_cycle(fmus_built, tmp_path, capsys):
    fmu = _derive(fmus_built, tmp_path, "lag", "lag_ft", lambda r: set_output_dependencies(r, "y", ["u"]))
    assert main(["check", str(DEMO), "--swap", f"plant={fmu}"]) == 2
    out = capsys.readouterr().out
    assert "plant.y now depends directly on u (feedthrough added)" in out
    assert re.search(r"the feedthrough of the new plant closes an algebraic loop through ctrl, err, plant, sat: "
                     r".*sat\.y -> plant\.u -> plant\.y -> err\.u2", out), out
    assert out.count("algebraic loop") == 1       # the master's own loop message is not repeated


# src --> plant (lag) --> out (gain); components declared downstream first
CHAIN = scenario({"out": "gain", "plant": "lag", "src": "step"}, [("src.y", "plant.u"), ("plant.y", "out.u")],
                 start=0.0, stop=1.0, step=0.01)


def test_feedthrough_without_a_loop_reports_the_new_stepping_order(fmus_built, tmp_path):
    scen = write(tmp_path, CHAIN, "chain.toml")
    fmu = _derive(fmus_built, tmp_path, "lag", "lag_ft", lambda r: set_output_dependencies(r, "y", ["u"]))
    rep = swap_report(scen, {"plant": str(fmu)})
    assert rep.ok, rep.format()
    # A state-only plant is read before its source; with feedthrough it must wait for src.y.
    assert "stepping order changes: plant -> out -> src  becomes  src -> plant -> out" in rep.notes, rep.notes


def test_feedthrough_removed_is_a_note(fmus_built, tmp_path):
    fmu = _derive(fmus_built, tmp_path, "saturation_1", "sat_state_only",
                  lambda r: set_output_dependencies(r, "y", []))
    rep = swap_report(DEMO, {"sat": str(fmu)})
    assert rep.ok, rep.format()
    assert any("sat.y no longer depends directly on u (feedthrough removed)" in n for n in rep.diffs[0].notes)


def _no_state(root: ET.Element) -> None:
    root.find("CoSimulation").set("canGetAndSetFMUstate", "false")


@pytest.mark.parametrize("where, edit", [
    ("[simulation].needs_state", lambda t: t.replace("step = 0.001\n", "step = 0.001\nneeds_state = true\n")),
    ("[components.plant].needs_state", lambda t: t.replace('fmu = "lag"\n', 'fmu = "lag"\nneeds_state = true\n')),
])
def test_no_state_capability_where_the_scenario_needs_it(fmus_built, tmp_path, capsys, where, edit):
    scen = _scenario_with(tmp_path, edit)
    fmu = _derive(fmus_built, tmp_path, "lag", "lag_nostate", _no_state)
    assert main(["check", str(scen), "--swap", f"plant={fmu}"]) == 2
    assert (f'plant: {where} = true needs FMU state save/restore, but lag_nostate.fmu declares '
            f'canGetAndSetFMUstate="false"') in capsys.readouterr().out


def test_no_state_capability_is_a_note_when_nothing_needs_it(fmus_built, tmp_path):
    fmu = _derive(fmus_built, tmp_path, "lag", "lag_nostate", _no_state)
    rep = swap_report(DEMO, {"plant": str(fmu)})
    assert rep.ok, rep.format()
    assert any("lag_nostate.fmu cannot save and restore its state" in n for n in rep.diffs[0].notes)


def test_needs_state_is_checked_without_a_swap_too(fmus_built, tmp_path):
    _derive(fmus_built, tmp_path, "lag", "lag_nostate", _no_state)
    scen = _scenario_with(tmp_path, lambda t: t.replace('fmu = "lag"\n', 'fmu = "lag_nostate.fmu"\nneeds_state = true\n'))
    with pytest.raises(ScenarioError, match=r"plant: \[components\.plant\]\.needs_state = true needs FMU state "
                                            r"save/restore, but lag_nostate\.fmu declares"):
        check_scenario(scen)
    bad = _scenario_with(tmp_path, lambda t: t.replace("step = 0.001\n", "step = 0.001\nneeds_state = 1\n"))
    with pytest.raises(ScenarioError, match=r"\[simulation\]\.needs_state: expected true or false, got 1"):
        check_scenario(bad)


def test_variable_step_needed_but_not_supported(fmus_built, tmp_path):
    # Plant every 3 base steps over 5000 steps: the last step is 2 base steps long.
    scen = _scenario_with(tmp_path, lambda t: t.replace('fmu = "lag"\n', 'fmu = "lag"\nstep_multiple = 3\n'))
    fmu = _derive(fmus_built, tmp_path, "lag", "lag_fixed",
                  lambda r: r.find("CoSimulation").set("canHandleVariableCommunicationStepSize", "false"))
    rep = swap_report(scen, {"plant": str(fmu)})
    assert any(re.match(r"plant: steps every 3 base steps \(0\.003 s\), and the run \(5000 base steps\) ends with a "
                        r"shorter step of 0\.002 s, but lag_fixed\.fmu declares canHandleVariableCommunicationStepSize",
                        p) for p in rep.all_problems), rep.format()
    rep = swap_report(DEMO, {"plant": str(fmu)})      # constant step: fine
    assert rep.ok, rep.format()


def test_default_experiment_step_that_does_not_divide_is_a_warning_note(fmus_built, tmp_path):
    def edit(root):
        ET.SubElement(root, "DefaultExperiment", {"stepSize": "0.0004"})
    fmu = _derive(fmus_built, tmp_path, "lag", "lag_de", edit)
    rep = swap_report(DEMO, {"plant": str(fmu)})
    assert rep.ok
    assert any("warning: lag_de.fmu suggests a step of 0.0004 s" in n for n in rep.diffs[0].notes)


FMI3_LAG = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="lag3" instantiationToken="{{x}}" generationTool="hand-written">
  <CoSimulation modelIdentifier="lag3" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUState="true"
    {fixed}/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="T" valueReference="1" causality="parameter" variability="fixed" start="1" unit="s"/>
    <Float64 name="K" valueReference="2" causality="parameter" variability="fixed" start="1"/>
    <Float64 name="u" valueReference="3" causality="input" start="0"/>
    <Float64 name="y" valueReference="4" causality="output"/>
  </ModelVariables>
  <ModelStructure><Output valueReference="4" dependencies=""/></ModelStructure>
</fmiModelDescription>
"""


def _fmi3_fmu(tmp_path: Path, fixed: str, edit=lambda xml: xml) -> Path:
    from orchestration.fmi.describe import current_platform_fmi3

    p = tmp_path / "lag3.fmu"
    with zipfile.ZipFile(p, "w") as z:
        z.writestr("modelDescription.xml", edit(FMI3_LAG.format(fixed=fixed)))
        z.writestr(f"binaries/{current_platform_fmi3()}/lag3.so", b"never loaded: the check reads XML only")
    return p


def test_fixed_internal_step_that_does_not_divide_the_step_is_the_same_warning_in_check_and_swap(fmus_built, tmp_path):
    fmu = _fmi3_fmu(tmp_path, 'fixedInternalStepSize="0.0003"')
    rep = swap_report(DEMO, {"plant": str(fmu)})
    warning = ("plant: warning: lag3.fmu has a fixed internal step of 0.0003 s, which does not divide its "
               "communication step of 0.001 s")
    assert rep.ok, rep.format()
    assert any(n.startswith(warning) for n in rep.diffs[0].notes), rep.format()
    assert any("plant: FMI 2.0 -> FMI 3.0" in n for n in rep.diffs[0].notes)
    # plain check of the same scenario says the same, through the same rule
    st = check_scenario(DEMO, swaps={"plant": str(fmu)})
    assert [n for n in st.notes if n.startswith(warning)] == [n for n in rep.diffs[0].notes if n.startswith(warning)]
    fmu = _fmi3_fmu(tmp_path, 'fixedInternalStepSize="0.0001"')
    rep = swap_report(DEMO, {"plant": str(fmu)})
    assert rep.ok and not any("fixed internal step" in n for n in rep.diffs[0].notes), rep.format()
    assert not any("fixed internal step" in n for n in check_scenario(DEMO, swaps={"plant": str(fmu)}).notes)


def test_an_fmi3_fmu_with_x86_64_linux_binaries_is_not_said_to_lack_linux64(fmus_built, tmp_path):
    rep = swap_report(DEMO, {"plant": str(_fmi3_fmu(tmp_path, ""))})
    lost = [n for n in rep.diffs[0].notes if "has no binaries for" in n]
    assert lost and all("linux64" not in n for n in lost), rep.format()
    assert any("lag3.fmu has no binaries for win64" in n for n in lost)


def test_the_swap_compares_exact_fmi_types(fmus_built, tmp_path):
    # FMI 2 Real -> FMI 3 Float64 is the same type; Float64 -> Float32 is not
    rep = swap_report(DEMO, {"plant": str(_fmi3_fmu(tmp_path, ""))})
    assert not any("changes type" in p for p in rep.all_problems), rep.format()
    f32 = _fmi3_fmu(tmp_path, "", lambda xml: xml.replace('<Float64 name="T"', '<Float32 name="T"'))
    rep = swap_report(DEMO, {"plant": str(f32)})
    assert any("plant.T changes type: expected Float64, got Float32 in lag3.fmu" in p for p in rep.all_problems), \
        rep.format()


def test_no_binary_for_this_platform_and_lost_binaries(fmus_built, tmp_path):
    def strip(src: Path, dst: Path, keep: str) -> Path:
        with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
            for item in zin.infolist():
                if not item.filename.startswith("binaries/") or item.filename.startswith(f"binaries/{keep}/"):
                    zout.writestr(item, zin.read(item.filename))
        return dst
    win_only = strip(fmus_built / "lag.fmu", tmp_path / "lag_win.fmu", "win64")
    rep = swap_report(DEMO, {"plant": str(win_only)})
    assert any(re.match(r"plant: lag_win\.fmu cannot be run: no binary for this platform \(linux64\); binaries in the "
                        r"FMU: win64", p) for p in rep.all_problems), rep.format()
    linux_only = strip(fmus_built / "lag.fmu", tmp_path / "lag_linux.fmu", "linux64")
    rep = swap_report(DEMO, {"plant": str(linux_only)})
    assert rep.ok
    assert any("lag_linux.fmu has no binaries for win64" in n for n in rep.diffs[0].notes)


def test_unknown_component_and_missing_file(fmus_built, tmp_path, capsys):
    assert main(["check", str(DEMO), "--swap", "pump=x.fmu", "--swap", f"plant={tmp_path / 'nope.fmu'}"]) == 2
    out = capsys.readouterr().out
    assert "--swap pump=...: no component 'pump'; components: ref, err, ctrl, sat, plant" in out
    assert re.search(r"--swap plant=.*nope\.fmu: FMU file .*nope\.fmu does not exist", out)
    # The header names what is being replaced, also when the replacement cannot be read.
    assert re.search(r"^swap plant: fmus/lag\.fmu -> .*nope\.fmu$", out, re.M), out
    assert main(["check", str(DEMO), "--swap", "plant=lagg"]) == 2
    assert re.search(r"^swap plant: fmus/lag\.fmu -> lagg$", capsys.readouterr().out, re.M)


def test_a_swap_keeps_the_algorithm_given_on_the_command_line(fmus_built, tmp_path, capsys):
    """`--swap` with `--algorithm jacobi` checks and runs Jacobi, as without the swap."""
    import json

    swap = ["--swap", f"plant={fmus_built / 'lag.fmu'}", "--algorithm", "jacobi"]
    assert main(["check", str(DEMO), *swap]) == 0
    assert "5000 steps of 0.001 s, jacobi)" in capsys.readouterr().out
    assert main(["run", str(DEMO), *swap, "--out", str(tmp_path), "--no-plot", "-q"]) == 0
    assert json.loads((tmp_path / "run.json").read_text())["algorithm"] == "jacobi"
    from orchestration.master.api import run_structure

    swapped = run_structure(swap_report(DEMO, {"plant": str(fmus_built / "lag.fmu")}, algorithm="jacobi").structure)
    assert swapped.table.tobytes() == run_scenario(DEMO, algorithm="jacobi").table.tobytes()
    assert swapped.table.tobytes() != run_scenario(DEMO).table.tobytes()


def test_run_refuses_an_unsafe_swap_before_any_fmu_loads(fmus_built, tmp_path, capsys):
    fmu = _derive(fmus_built, tmp_path, "lag", "lag_ms", lambda r: variable(r, "T")[0].set("unit", "ms"))
    out_dir = tmp_path / "out"
    assert main(["run", str(DEMO), "--swap", f"plant={fmu}", "--out", str(out_dir), "--no-plot", "-q"]) == 2
    assert "plant.T changes unit" in capsys.readouterr().out
    assert not out_dir.exists()


def test_swap_report_reads_the_scenario_once_per_variant(fmus_built, c_fmus, monkeypatch):
    """The original and the swapped scenario are each read once; their checks and the run reuse them."""
    import orchestration.exchange.swap.report as swap_mod
    import orchestration.master.api as api_mod

    reads: list[str] = []
    real = swap_mod.load_raw

    def counting(*args, **kwargs):
        reads.append("swapped" if kwargs.get("swaps") else "original")
        return real(*args, **kwargs)

    monkeypatch.setattr(swap_mod, "load_raw", counting)
    monkeypatch.setattr(api_mod, "load_raw", counting)
    rep = swap_report(DEMO, {"plant": str(c_fmus["lag"])})
    assert rep.ok and rep.structure is not None
    assert sorted(reads) == ["original", "swapped"]


def test_a_connection_with_a_factor_may_join_different_units_in_the_swap_too(fmus_built, tmp_path):
    from tests.exchange.test_transforms import _deg_rad

    p = _deg_rad(tmp_path, {"factor": 0.017453292519943295})
    same = tmp_path / "rad2.fmu"
    shutil.copy(tmp_path / "rad.fmu", same)
    rep = swap_report(p, {"b": str(same)})
    assert rep.ok, rep.format()
    # the unit the factor was written for changes: still a problem
    deg = tmp_path / "deg2.fmu"
    shutil.copy(tmp_path / "deg.fmu", deg)
    rep = swap_report(p, {"b": str(deg)})
    assert any("b.u changes unit: expected [rad], got [deg]" in x for x in rep.all_problems), rep.format()


def test_the_per_component_diff_needs_only_the_two_interfaces_and_the_scenario():
    """swap_diff.diff_component on its own: no FMU read, no check of the scenario (st_old None)."""
    import copy

    from components.registry import block_class
    from orchestration.exchange.swap.diff import diff_component
    from orchestration.fmi.describe import from_block
    from orchestration.master.scenario import load_raw

    problems: list[str] = []
    scen = load_raw(DEMO, problems)
    assert problems == [] and scen is not None
    old = from_block(block_class("lag"), "lag")
    new = copy.deepcopy(old)
    new.variables["T"].unit = "ms"
    old.variables["T"].unit = "s"
    d = diff_component("plant", scen, old, new, None, {}, None, {})
    assert d.problems == ["[components.plant.parameters]: plant.T changes unit: expected [s], got [ms] in lag"]
    assert diff_component("plant", scen, old, copy.deepcopy(old), None, {}, None, {}).problems == []
