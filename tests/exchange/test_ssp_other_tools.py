"""What FMPy's fmpy.ssp runs of our SSP exports, and export-ssp --inline-parameters (issue 27).

fmpy.ssp (FMPy 0.3.32) steps Jacobi-like, labelling each row with the start of the step whose end
it holds (its row k is our Jacobi row k + 1), reads the parameter bindings without applying them
and applies no LinearTransformation. Each test states an oracle our master computes independently:

* the demo exported as it is: fmpy.ssp's run equals our Jacobi run of the demo *without* its
  parameters (every FMU at its own defaults), not the demo (plant.y 0.4998 where we give 0.8000);
* the demo exported with --inline-parameters: it equals our Jacobi run of the demo exactly;
* the heading loop (a set-point in degrees, factor pi/180 on its connection), bindings handed to
  fmpy.ssp: it equals our Jacobi run of the loop *without* the factor (about 2 rad where we give
  0.42 rad); --inline-parameters refuses it, naming the connection. libcosim, as the note says,
  applies the factor: its run of the same archive equals our Jacobi run with it.

The note in the archive (and printed) says each of these. fmpy.ssp runs in a subprocess: it frees
and unloads each FMU's library at the end (test_ssp.py says why that needs its own process).
"""
from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest

from orchestration import run_scenario
from orchestration.cli import main
from orchestration.exchange.ssp_other_tools import NOTE_NAME
from orchestration.exchange.ssp_write import export_ssp
from orchestration.formats.ssp_schema import SspError

from .conftest import DEMO, heading_loop

pytestmark = pytest.mark.fmu

FMPY_VS_JACOBI = 0.0      # the same FMUs, exchange order and arithmetic: identical (one row apart)
LIBCOSIM_VS_JACOBI = 1e-13   # libcosim's integer-nanosecond clock moves the last bit (test_libcosim.py)
LIBCOSIM_RUNNER = Path(__file__).with_name("libcosim_run.py")
NAMES = ("ref.y", "ctrl.y", "sat.y", "sat.delta", "plant.y")

FMPY_SCRIPT = textwrap.dedent("""
    import sys
    import numpy as np
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet, find_components, read_ssd
    path, out, bindings = sys.argv[1], sys.argv[2], sys.argv[3] == "bindings"
    ps = None
    if bindings:                # handed over as a user of FMPy has to: it applies none itself
        ps = ParameterSet(name="bindings")
        for c in find_components(read_ssd(path).system):
            for b in c.parameterBindings:
                for s in b.parameterValues:
                    for p in s.parameters:
                        ps.parameters.append(Parameter(name=c.name + "." + p.name, type=p.type, value=p.value))
    np.save(out, simulate_ssp(path, stop_time=5.0, step_size=0.001, parameter_set=ps))
""")


def _fmpy(ssp: Path, tmp_path: Path, bindings: bool = False) -> np.ndarray:
    script = tmp_path / "fmpy_run.py"
    script.write_text(FMPY_SCRIPT)
    out = tmp_path / f"{ssp.stem}.npy"
    proc = subprocess.run([sys.executable, str(script), str(ssp), str(out), "bindings" if bindings else "none"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return np.load(out)


def _jacobi(text: str, path: Path):
    """Our Jacobi run of scenario text ``text`` (every step recorded), written to ``path``."""
    path.write_text(text.replace("interval = 10", "interval = 1"))
    res = run_scenario(path, algorithm="jacobi")
    assert res.ok, res.error
    return res


def _libcosim(ssp: Path, tmp_path: Path):
    pytest.importorskip("libcosimpy", reason="libcosimpy is an optional extra (Python >= 3.11)")
    out = tmp_path / "libcosim.npz"
    proc = subprocess.run([sys.executable, str(LIBCOSIM_RUNNER), str(ssp), "0.001", "5.0", str(out), *NAMES],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return np.load(out)


def _same(fmpy: np.ndarray, ours, names=NAMES) -> None:
    assert len(fmpy) == len(ours.time) - 1
    for name in names:
        np.testing.assert_allclose(fmpy[name], ours.signal(name)[1:], rtol=0, atol=FMPY_VS_JACOBI, err_msg=name)


def _note(ssp: Path) -> str:
    with zipfile.ZipFile(ssp) as z:
        return z.read(NOTE_NAME).decode()


def _without_parameters(text: str) -> str:
    """The scenario with every [components.X.parameters] table removed: each FMU at its defaults."""
    out, skip = [], False
    for line in text.splitlines(keepends=True):
        if line.startswith("["):
            skip = line.strip().endswith(".parameters]")
        if not skip:
            out.append(line)
    return "".join(out)


def test_fmpy_runs_the_demo_export_without_its_parameters_and_the_note_says_so(fmus_built, tmp_path, capsys):
    ssp = tmp_path / "lag_loop.ssp"
    assert main(["export-ssp", str(DEMO), str(ssp)]) == 0
    printed = capsys.readouterr().out
    note = _note(ssp)
    for text in (printed, note):
        assert "Parameters: FMPy (fmpy.ssp) ignores the SSD's parameter bindings (of ref, err, ctrl, sat, plant)" in text
        assert "this project's Jacobi mode, not the scenario's gauss-seidel" in text
        assert "`run SCENARIO --algorithm jacobi`" in text
    fmpy = _fmpy(ssp, tmp_path)
    defaults = _jacobi(_without_parameters(DEMO.read_text()), tmp_path / "defaults.toml")
    _same(fmpy, defaults)                                      # FMPy ran the FMUs' own defaults
    ours = _jacobi(DEMO.read_text(), tmp_path / "demo.toml")
    assert fmpy["plant.y"][-1] == pytest.approx(0.4998, abs=1e-4)
    assert ours.signal("plant.y")[-1] == pytest.approx(0.8, abs=1e-3)


def test_with_inline_parameters_fmpy_runs_the_demo_as_our_jacobi_mode_exactly(fmus_built, tmp_path, capsys):
    ssp = tmp_path / "inlined.ssp"
    assert main(["export-ssp", str(DEMO), str(ssp), "--inline-parameters"]) == 0
    assert "with --inline-parameters the FMU copies of ref, err, ctrl, sat, plant carry the scenario's values" \
        in capsys.readouterr().out
    with zipfile.ZipFile(ssp) as z:
        assert sorted(n for n in z.namelist() if n.endswith(".fmu")) == [
            "resources/gain_ctrl.fmu", "resources/lag_plant.fmu", "resources/saturation_1_sat.fmu",
            "resources/step_ref.fmu", "resources/sum_err.fmu"]
        with zipfile.ZipFile(z.open("resources/saturation_1_sat.fmu")) as fmu:
            defaults = json.loads(fmu.read("resources/marine_fmu_defaults.json"))
            md = fmu.read("modelDescription.xml").decode()
    assert defaults == {"parameters": {"lower[1]": -2.0, "upper[1]": 2.0}, "inputs": {}}
    assert 'name="lower[1]"' in md and 'start="-2.0"' in md
    fmpy = _fmpy(ssp, tmp_path)
    _same(fmpy, _jacobi(DEMO.read_text(), tmp_path / "demo.toml"))
    again = run_scenario(ssp)                                  # our own import: the same model as the TOML
    assert again.ok and np.array_equal(again.table, run_scenario(DEMO).table)


def test_fmpy_ignores_the_heading_loop_s_deg_to_rad_factor_and_inlining_it_is_refused(fmus_built, tmp_path):
    scen = heading_loop(tmp_path, interval=10)
    notes: list[str] = []
    ssp = export_ssp(scen, tmp_path / "heading.ssp", note=notes.append)
    trans = ("Transformations: FMPy (fmpy.ssp) ignores every LinearTransformation and mapping transformation, so "
             "it passes these values unchanged: ref.y -> err.u1 (factor 0.01745329252, offset 0)")
    assert any(n.startswith(trans) for n in notes) and trans in _note(ssp)
    fmpy = _fmpy(ssp, tmp_path, bindings=True)
    text = scen.read_text()
    unconverted = _jacobi(text.replace("factor = 0.017453292519943295   # deg -> rad\n", ""), tmp_path / "raw.toml")
    _same(fmpy, unconverted)                                   # FMPy passed degrees into the radian loop
    ours = _jacobi(text, tmp_path / "converted.toml")
    assert ours.signal("plant.y")[-1] == pytest.approx(0.8 * math.radians(30), abs=1e-3)
    assert fmpy["plant.y"][-1] == pytest.approx(2.0, abs=1e-3)       # the saturated loop, 30 "rad" asked
    lc = _libcosim(ssp, tmp_path)
    rows = np.rint(lc["time"] / 0.001).astype(int)              # every 10th step: the scenario's interval
    for name in NAMES:
        np.testing.assert_allclose(lc[name], ours.signal(name)[rows], rtol=0, atol=LIBCOSIM_VS_JACOBI, err_msg=name)
    with pytest.raises(SspError, match=r"export-ssp --inline-parameters heading2.ssp: connection ref.y -> err.u1 "
                                       r"\(factor 0.01745329252, offset 0\): FMPy applies no transformation and "
                                       r"--inline-parameters cannot fold one into an FMU"):
        export_ssp(scen, tmp_path / "heading2.ssp", inline_parameters=True)
    assert not (tmp_path / "heading2.ssp").exists()


def test_inline_parameters_refuses_a_third_party_fmu_with_bound_values(fmus_built, tmp_path, capsys, c_fmu_dir):
    """A C FMU's defaults are compiled into it: rewriting its model description would not change
    what it runs, so its bound values cannot be inlined (exit 2, the component named)."""
    shutil.copy(c_fmu_dir / "lag_c.fmu", tmp_path / "lag_c.fmu")
    scen = tmp_path / "c.toml"
    scen.write_text(DEMO.read_text().replace('fmu = "lag"', 'fmu = "lag_c.fmu"', 1))
    assert main(["export-ssp", str(scen), str(tmp_path / "c.ssp"), "--inline-parameters"]) == 2
    err = capsys.readouterr().err
    assert "component plant: its FMU lag_c.fmu is not one of this project's blocks, so the defaults of T cannot be " \
           "rewritten" in err, err
    assert not (tmp_path / "c.ssp").exists()


def test_the_note_of_a_variable_step_scenario_says_other_tools_step_at_the_fixed_step(fmus_built, tmp_path, capsys):
    scen = Path(__file__).resolve().parents[2] / "scenarios" / "demo" / "variable_step.toml"
    ssp = tmp_path / "variable_step.ssp"
    assert main(["export-ssp", str(scen), str(ssp)]) == 0
    for text in (capsys.readouterr().out, _note(ssp)):
        assert "Variable step: the scenario's error-controlled communication step (variable_step)" in text
        assert "FMPy and libcosim step at the fixed base step" in text
    ssp_fixed = tmp_path / "lag_loop.ssp"
    assert main(["export-ssp", str(DEMO), str(ssp_fixed)]) == 0
    assert "Variable step" not in _note(ssp_fixed)
