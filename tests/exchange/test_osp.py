"""Open Simulation Platform configurations and FMI 1.0 FMUs (issue 17).

The test system (``osp_system.py``): an FMI 1.0 C body and an FMI 2.0 C controller with OSP model
descriptions, connected by one VariableGroupConnection of two LinearMechanicalPorts, the
controller decimated (stepSize = 2 x BaseStepSize). It runs in our master (libcosim's fixed-step
algorithm = our Jacobi mode, the default for an OSP import) and in libcosim itself; the two agree
to ``OURS_VS_LIBCOSIM``: libcosim keeps time in integer nanoseconds and passes each FMU a step
converted from them, which can differ from our h in the last bit (measured: 6.7e-16 m/s on the
velocities, 2.8e-14 N on forces of up to 40 N, i.e. the same ulp times the gain K = 40).
"""
from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from orchestration import check_scenario, run_scenario
from orchestration.cli import main
from orchestration.errors import ScenarioError

from .osp_system import BASE_STEP, STOP, build_osp_system, osp_md

pytestmark = pytest.mark.fmu
OURS_VS_LIBCOSIM = 1e-13
RUNNER = Path(__file__).with_name("libcosim_run.py")
BODY_V = [f"vessel_body.v[{i}]" for i in (1, 2, 3)]
CTRL_F = [f"speed_ctrl.F[{i}]" for i in (1, 2, 3)]


@pytest.fixture(scope="module")
def osp_dir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("osp")
    build_osp_system(d)
    return d


def _copy(src: Path, dst: Path) -> Path:
    dst.mkdir(parents=True, exist_ok=True)
    for p in src.iterdir():
        if p.is_file():
            (dst / p.name).write_bytes(p.read_bytes())
    return dst / "OspSystemStructure.xml"


def test_an_osp_configuration_checks_as_libcosim_reads_it(osp_dir):
    st = check_scenario(osp_dir / "OspSystemStructure.xml")
    scen = st.scenario
    assert (scen.start, scen.stop, scen.step, scen.algorithm) == (0.0, STOP, BASE_STEP, "jacobi")
    assert list(scen.components) == ["vessel_body", "speed_ctrl"]            # "vessel body": a space
    assert scen.components["speed_ctrl"].step_multiple == 2
    assert scen.components["vessel_body"].parameters == {"m": 80.0}
    # the group connection: Force from the controller to the body, LinearVelocity back
    pairs = {(c.src, c.dst) for c in scen.connections}
    assert pairs == {(f"speed_ctrl.F[{i}]", f"vessel_body.F[{i}]") for i in (1, 2, 3)} | \
                    {(f"vessel_body.v[{i}]", f"speed_ctrl.v[{i}]") for i in (1, 2, 3)}
    assert any("FMI 1.0 declares no output dependencies" in n and "vessel_body" in n for n in st.notes)
    assert not [n for n in st.notes if "does not conform" in n]       # both model descriptions conform


def test_the_osp_test_system_runs_in_our_master_as_in_libcosim(osp_dir, tmp_path):
    pytest.importorskip("libcosimpy", reason="libcosimpy is an optional extra (Python >= 3.11)")
    out = tmp_path / "libcosim.npz"
    names = [n.replace("vessel_body", "vessel body").replace("speed_ctrl", "speed ctrl") for n in BODY_V + CTRL_F]
    proc = subprocess.run([sys.executable, str(RUNNER), str(osp_dir / "OspSystemStructure.xml"), str(BASE_STEP),
                           str(STOP), str(out), *names], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lc = np.load(out)
    ours = run_scenario(osp_dir / "OspSystemStructure.xml")
    assert ours.ok, ours.error
    for ours_name, lc_name in zip(BODY_V + CTRL_F, names):
        t = lc[f"time {lc_name}"]
        rows = np.rint(t / BASE_STEP).astype(int)   # libcosim samples after initialisation and each of the slave's steps
        assert np.all(np.isclose(ours.time[rows], t, rtol=0, atol=1e-12))
        np.testing.assert_allclose(lc[lc_name], ours.signal(ours_name)[rows], rtol=0, atol=OURS_VS_LIBCOSIM,
                                   err_msg=ours_name)
    # the set-points and K = 40 came through: v -> K v_ref / (d + K) with d = 20
    assert ours.signal("vessel_body.v[1]")[-1] == pytest.approx(40 / 60, rel=0.3)
    assert len(lc[f"time {names[3]}"]) - 1 == (len(lc[f"time {names[0]}"]) - 1) // 2     # decimation 2, step 0 in both


def test_gauss_seidel_by_option_meets_the_fmi1_false_loop(osp_dir):
    # FMI 1.0 declares no dependencies: the loop is taken as real, and solved (issue 25)
    st = check_scenario(osp_dir / "OspSystemStructure.xml", algorithm="gauss-seidel")
    assert st.loops is not None
    assert any(line.startswith("algebraic loop through vessel_body, speed_ctrl")
               for line in st.loops.describe([c.name for c in st.components]))


def test_feedthrough_key_declares_an_fmi1_output_state_only(osp_dir, tmp_path):
    toml = f"""
[simulation]
start = 0.0
stop = 1.0
step = 0.01
[components.body]
fmu = "{osp_dir / 'body.fmu'}"
feedthrough = {{v = []}}
[components.ctrl]
fmu = "{osp_dir / 'ctrl.fmu'}"
[[connections]]
from = "ctrl.F"
to = "body.F"
[[connections]]
from = "body.v"
to = "ctrl.v"
"""
    scen = osp_dir / "gs.toml"
    scen.write_text(toml)
    st = check_scenario(scen)
    assert st.algorithm == "gauss-seidel"
    assert not any("FMI 1.0" in n for n in st.notes)
    res = run_scenario(scen)
    assert res.ok, res.error
    # Gauss-Seidel: the controller sees this tick's velocity, F(0) = K v_ref with K = 50 (the FMU's start)
    assert res.signal("ctrl.F[1]")[0] == 50.0
    bad = osp_dir / "gs_bad.toml"
    bad.write_text(toml.replace("feedthrough = {v = []}", 'feedthrough = {w = ["F"], v = ["G"]}'))
    with pytest.raises(ScenarioError) as e:
        check_scenario(bad)
    msg = str(e.value)
    assert "[components.body].feedthrough: body has no output 'w'; its outputs: v" in msg
    assert "[components.body].feedthrough.v: body has no input 'G'; its inputs: F" in msg


def test_check_names_the_culprit_of_a_group_type_mismatch(osp_dir, tmp_path):
    cfg = _copy(osp_dir, tmp_path / "mismatch")
    (cfg.parent / "ctrl_OspModelDescription.xml").write_text(
        osp_md("thruster port", ("thrust", "F"), ("measured velocity", "v"), force_type="Torque"))
    assert main(["check", str(cfg)]) == 2
    with pytest.raises(ScenarioError, match=r"VariableGroupConnection speed ctrl:'thruster port' -- vessel "
                                            r"body:'hull port': group type mismatch: 'thrust' is a Torque, "
                                            r"'hull force' is a Force"):
        check_scenario(cfg)


def test_check_names_the_simulator_without_an_osp_model_description(osp_dir, tmp_path):
    cfg = _copy(osp_dir, tmp_path / "nomd")
    (cfg.parent / "body_OspModelDescription.xml").unlink()
    with pytest.raises(ScenarioError, match=r"simulator 'vessel body' has no OSP model description \(looked for "
                                            r"body_OspModelDescription.xml beside body.fmu or "
                                            r"OspSystemStructure.xml\), so its group 'hull port' is unknown"):
        check_scenario(cfg)


def test_check_names_an_unknown_group_with_the_groups_there_are(osp_dir, tmp_path):
    cfg = _copy(osp_dir, tmp_path / "nogroup")
    cfg.write_text(cfg.read_text().replace('name="hull port"', 'name="hull prt"'))
    with pytest.raises(ScenarioError, match=r"simulator 'vessel body' has no variable group 'hull prt'; its groups: "
                                            r"hull port, hull force, hull velocity"):
        check_scenario(cfg)


def test_group_sizes_and_units_are_checked(osp_dir, tmp_path):
    cfg = _copy(osp_dir, tmp_path / "units")
    md = cfg.parent / "ctrl_OspModelDescription.xml"
    md.write_text(md.read_text().replace('<Variable ref="F[3]" unit="N"/>', ""))
    with pytest.raises(ScenarioError, match=r"Force 'thrust' has 2 variables, 'hull force' has 3: expected the same"):
        check_scenario(cfg)
    md.write_text(osp_md("thruster port", ("thrust", "F"), ("measured velocity", "v")).replace(
        '<Variable ref="v[2]" unit="m/s"/>', '<Variable ref="v[2]" unit="km/h"/>'))
    with pytest.raises(ScenarioError, match=r"unit mismatch in LinearVelocity 'measured velocity': v\[2\] \[km/h\] "
                                            r"-> v\[2\] \[m/s\]"):
        check_scenario(cfg)


def test_a_non_osp_xml_file_gets_a_clear_message(tmp_path, capsys):
    p = tmp_path / "plant.xml"
    p.write_text('<?xml version="1.0"?>\n<fmiModelDescription fmiVersion="2.0"/>\n')
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err
    assert ("plant.xml: an XML file that is neither an OSP configuration (<OspSystemStructure>) nor an SSP system "
            "structure (<ssd:SystemStructureDescription>): its root element is <fmiModelDescription>") in err
    assert "broken TOML" not in err


def test_broken_xml_is_named_as_such_not_as_broken_toml(tmp_path):
    p = tmp_path / "OspSystemStructure.xml"
    p.write_text('<?xml version="1.0"?>\n<OspSystemStructure version="0.1"><Simulators>\n')
    with pytest.raises(ScenarioError, match=r"OspSystemStructure.xml: broken XML \(no element found: line 3"):
        check_scenario(p)


def test_the_format_is_told_by_content_not_suffix(osp_dir, tmp_path):
    cfg = _copy(osp_dir, tmp_path / "suffix")
    odd = cfg.with_name("system.toml")
    odd.write_bytes(cfg.read_bytes())
    assert check_scenario(odd).scenario.algorithm == "jacobi"
    assert check_scenario(cfg.parent).scenario.stop == STOP        # a folder, as libcosim takes one


def test_a_folder_run_names_its_plot_as_its_results(osp_dir, tmp_path, capsys):
    """`run FOLDER` writes OspSystemStructure.csv/.npz; the plot beside them has the same name."""
    cfg = _copy(osp_dir, tmp_path / "system")
    out = tmp_path / "out"
    assert main(["run", str(cfg.parent), "--out", str(out), "-q"]) == 0, capsys.readouterr().err
    assert {p.name for p in out.iterdir()} >= {"OspSystemStructure.csv", "OspSystemStructure.npz",
                                               "OspSystemStructure.png", "run.json"}


def test_stop_comes_from_the_command_line_when_the_configuration_has_none(osp_dir, tmp_path):
    from .osp_system import system_structure

    cfg = _copy(osp_dir, tmp_path / "noend")
    cfg.write_text(system_structure(end=None))
    with pytest.raises(ScenarioError) as info:
        check_scenario(cfg)
    # Once, in the configuration's terms: not also as a TOML key the file does not have.
    assert info.value.problems == ["OspSystemStructure.xml: no stop time: expected --stop T (the configuration has "
                                   "no <EndTime>)"]
    assert check_scenario(cfg, stop=0.5).scenario.n_steps == 50
    res = run_scenario(cfg, stop=0.5)
    assert res.ok and res.time[-1] == pytest.approx(0.5)


def test_check_of_a_configuration_without_a_stop_time_passes_with_a_note(osp_dir, tmp_path, capsys):
    """Checking needs no stop time (issue 27): `check` notes it and passes; `run` requires --stop."""
    from .osp_system import system_structure

    cfg = _copy(osp_dir, tmp_path / "noend")
    cfg.write_text(system_structure(end=None))
    assert main(["check", str(cfg)]) == 0, capsys.readouterr().err
    out = capsys.readouterr().out
    assert "OK (" in out and "no stop time, step 0.01 s" in out
    assert ("note: OspSystemStructure.xml: no stop time: expected --stop T (the configuration has no <EndTime>) "
            "(`check` needs none; `run` does)") in out
    assert main(["run", str(cfg), "--out", str(tmp_path / "out"), "-q", "--no-plot"]) == 2
    err = capsys.readouterr().err
    assert "no stop time: expected --stop T" in err and "Traceback" not in err
    assert main(["run", str(cfg), "--stop", "0.5", "--out", str(tmp_path / "out"), "-q", "--no-plot"]) == 0


def test_a_simulator_step_that_is_not_a_multiple_is_refused(osp_dir, tmp_path):
    from .osp_system import system_structure

    cfg = _copy(osp_dir, tmp_path / "step")
    cfg.write_text(system_structure(ctrl_step=0.015))
    with pytest.raises(ScenarioError, match=r"simulator 'speed ctrl': stepSize 0.015 s: expected a whole multiple "
                                            r"of BaseStepSize 0.01 s, got 1.5 times it"):
        check_scenario(cfg)


def test_export_ssp_of_an_osp_configuration_and_its_ssd_beside_the_fmus(osp_dir, tmp_path):
    ssp = tmp_path / "osp.ssp"
    assert main(["export-ssp", str(osp_dir / "OspSystemStructure.xml"), str(ssp)]) == 0
    ref = run_scenario(osp_dir / "OspSystemStructure.xml")
    from_ssp = run_scenario(ssp)
    assert from_ssp.ok and from_ssp.structure.algorithm == "jacobi"
    np.testing.assert_array_equal(from_ssp.table, ref.table)
    folder = tmp_path / "ssd"                   # libcosim's folder layout: the SSD beside its FMUs
    with zipfile.ZipFile(ssp) as z:
        z.extractall(folder)
    from_ssd = run_scenario(folder / "SystemStructure.ssd")
    np.testing.assert_array_equal(from_ssd.table, ref.table)
