"""``export-fmu --container master``: the subsystem FMU that runs this project's master inside.

Exact by construction (phase A when an output is read, phase B at doStep), so it takes the
subsystems FMPy's container refuses: the AUV Case 1 controller (ctrl, obs, comp, sat) and the
helideck SS2 controller with its estimator (ctrl, ade), both equal to the original bit for bit
(measured 0.0 on every recorded signal). The inner master is also driven in-process, without
loading the FMU, as PythonFMU's own tests drive a slave class.
"""
from __future__ import annotations

import math
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from orchestration.exchange.fmu_export.export_fmu import export_fmu
from orchestration.exchange.fmu_export.subsystem import ExportError, plan
from orchestration.exchange.fmu_export.subsystem_slave import InnerMaster
from orchestration.fmi.describe import read_fmu
from orchestration.master.api import check_scenario

from .test_subsystem import AUV_CASE1, HELIDECK_SS2, ROUNDOFF, _demo, _in_fmpy_simulate_fmu, _ours, _same_run

pytestmark = pytest.mark.fmu


def _inner(fmu: Path, tmp_path: Path) -> tuple[InnerMaster, list[str]]:
    """The FMU's inner master, from its unpacked resources, with the messages it logs."""
    with zipfile.ZipFile(fmu) as z:
        z.extractall(tmp_path / "unpacked")
    logged: list[str] = []
    return InnerMaster(tmp_path / "unpacked" / "resources", logged.append), logged


# ---- the plan ------------------------------------------------------------------------------------

def test_auto_takes_fmpy_where_it_is_exact_and_the_master_where_not(fmus_built, tmp_path):
    st = check_scenario(_demo(tmp_path))
    assert plan(st, ["ref", "err", "plant"], container="auto").container == "fmpy"
    sub = plan(st, ["err", "ctrl", "sat"], container="auto")
    assert sub.container == "master" and sub.chosen_because.startswith(
        "FMPy's container cannot reproduce it (2 reasons; the first: connection err.y -> ctrl.u")
    # along the inner chain err -> ctrl -> sat, every output depends on both inputs of err
    assert {e.name: e.deps for e in sub.outputs} == {
        "sat.y": ("err.u1", "err.u2"), "ctrl.y": ("err.u1", "err.u2"), "sat.delta": ("err.u1", "err.u2")}
    with pytest.raises(ExportError, match=r"--container: expected one of auto, fmpy, master, got 'c'"):
        plan(st, ["err"], container="c")


def test_the_master_takes_a_delayed_inner_connection_and_refuses_fmi3(fmus_built, tmp_path):
    scen = _demo(tmp_path, replace={'from = "plant.y"\nto = "err.u2"': 'from = "plant.y"\nto = "err.u2"\ndelay = 1'})
    st = check_scenario(scen)
    with pytest.raises(ExportError, match="a delayed connection between two members"):
        plan(st, ["err", "ctrl", "sat", "plant"], container="fmpy")
    sub = plan(st, ["err", "ctrl", "sat", "plant"], container="master")
    assert [(k.src, k.dst) for k in sub.delayed] == [("plant", "err")]
    with pytest.raises(ExportError, match=r"--fmi 3: the master container \(chosen by --container auto: "
                                          r"FMPy's container cannot reproduce it"):
        export_fmu(scen, tmp_path / "d.fmu", ["err", "ctrl", "sat", "plant"], fmi=3)


# ---- the inner master in-process -----------------------------------------------------------------

def test_the_inner_master_evaluates_on_read_and_steps_on_do_step(fmus_built, tmp_path):
    done = export_fmu(_demo(tmp_path), tmp_path / "ecs.fmu", ["err", "ctrl", "sat"], container="master")
    itf = read_fmu(done.fmu)
    vr = {n: v.vr for n, v in itf.variables.items()}
    inner, logged = _inner(done.fmu, tmp_path)
    inner.setup(0.0, 5.0)
    inner.initialise()
    inner.set_real([vr["err.u1"], vr["err.u2"]], [1.0, 0.75])
    # ctrl = 4 (u1 - u2) = 1.0, inside the saturation's limits: this tick's inputs, on read
    assert inner.get_real([vr["ctrl.y"], vr["sat.y"], vr["sat.delta"]]) == [1.0, 1.0, 0.0]
    inner.set_real([vr["err.u2"]], [0.0])
    y, delta = inner.get_real([vr["sat.y"], vr["sat.delta"]])
    assert y < 4.0 and delta == pytest.approx(y - 4.0)
    assert inner.do_step(0.0, 0.001) and inner.do_step(0.001, 0.002)      # two base steps in one
    assert not inner.do_step(0.001, 0.001)
    assert math.isnan(inner.get_real([vr["sat.y"]])[0])              # failed: NaN from now on, as a face does
    assert logged == ["doStep failed at t = 0.003 s: ValueError: expected a step of a whole number of base steps "
                      "(0.001 s) from t = 0.003 s, got doStep(t = 0.001 s, h = 0.001 s)"]
    inner.close()


def test_an_exposed_parameter_is_fixed_once_the_inner_master_started(fmus_built, tmp_path):
    done = export_fmu(_demo(tmp_path), tmp_path / "ecs.fmu", ["err", "ctrl", "sat"], container="master",
                      parameters=["ctrl.k"])
    vr = {n: v.vr for n, v in read_fmu(done.fmu).variables.items()}
    assert read_fmu(done.fmu).variables["ctrl.k"].variability == "fixed"
    inner, logged = _inner(done.fmu, tmp_path)
    inner.set_real([vr["ctrl.k"], vr["err.u1"]], [0.5, 1.0])
    assert inner.get_real([vr["ctrl.y"], vr["ctrl.k"]]) == [0.5, 0.5]   # the value set before it started
    inner.set_real([vr["ctrl.k"]], [2.0])
    assert logged == ["setReal failed at t = 0 s: ValueError: parameter ctrl.k is fixed once the subsystem is "
                      "initialised, got a new value 2.0"]
    inner.close()


def test_a_host_running_other_orchestration_or_block_code_is_refused_naming_both_versions(fmus_built, tmp_path):
    """The bundled packages are loaded once by name (defect B): in a host that runs another version
    of orchestration or of a member's block, the FMU would silently run that code, so it refuses."""
    import json

    from orchestration.exchange.fmu_export.subsystem_slave import CONFIG, orchestration_version

    done = export_fmu(_demo(tmp_path), tmp_path / "ecs.fmu", ["err", "ctrl", "sat"], container="master")
    vr = {n: v.vr for n, v in read_fmu(done.fmu).variables.items()}
    inner, logged = _inner(done.fmu, tmp_path)
    assert inner.failure is None and logged == []          # exported from the code this process runs
    config = tmp_path / "unpacked" / "resources" / CONFIG
    built = json.loads(config.read_text())["built_with"]
    assert built["orchestration"] == orchestration_version()
    assert sorted(built["blocks"]) == ["ctrl", "err", "sat"] and built["blocks"]["ctrl"]["block"] == "gain"

    def refused(edit) -> str:
        cfg = json.loads(config.read_text())
        edit(cfg)
        config.write_text(json.dumps(cfg))
        inner = InnerMaster(config.parent, (logged := []).append)
        inner.setup(0.0, 5.0)
        inner.initialise()
        assert math.isnan(inner.get_real([vr["ctrl.y"]])[0]) and not inner.do_step(0.0, 0.001)
        assert len(logged) == 1, logged                      # said once, at instantiation
        return logged[0]

    here = orchestration_version()
    message = refused(lambda cfg: cfg["built_with"].update(orchestration="0123456789abcdef"))
    assert message.startswith("this subsystem FMU was exported with orchestration version 0123456789abcdef, but "
                              "the orchestration package already loaded in this process (")
    assert f"has version {here};" in message and "export it again" in message
    message = refused(lambda cfg: (cfg["built_with"].update(orchestration=here),
                                   cfg["built_with"]["blocks"]["ctrl"].update(files="fedcba9876543210")))
    assert message.startswith("this subsystem FMU was exported with version fedcba9876543210 of the files member "
                              "ctrl's block gain runs, but the components package already loaded in this process")
    assert refused(lambda cfg: cfg.pop("built_with")).startswith(
        "this subsystem FMU records no versions of the code it was exported with")


def test_our_master_hosting_a_subsystem_fmu_from_other_code_fails_at_t0_with_the_reason(fmus_built, tmp_path):
    import json

    from orchestration import run_scenario

    done = export_fmu(_demo(tmp_path), tmp_path / "ecs.fmu", ["err", "ctrl", "sat"], container="master",
                      write=tmp_path / "new.toml")
    with zipfile.ZipFile(done.fmu) as z:
        items = [(i, z.read(i.filename)) for i in z.infolist()]
    with zipfile.ZipFile(done.fmu, "w") as z:
        for item, data in items:
            if item.filename == "resources/subsystem.json":
                cfg = json.loads(data)
                cfg["built_with"]["orchestration"] = "0123456789abcdef"
                data = json.dumps(cfg).encode()
            z.writestr(item, data)
    res = run_scenario(done.scenario, stop=0.01)
    # refused at fmi2Instantiate (our export library returns NULL when the slave reports an error
    # while being created), with the slave's reason
    assert not res.ok and str(res.error).startswith(
        "ecs failed at t = 0 s: instantiation failed: this subsystem FMU was exported with orchestration version "
        "0123456789abcdef, but the orchestration package already loaded in this process")


# ---- the FMU in other hosts ------------------------------------------------------------------------

def test_the_master_fmu_validates_and_runs_in_fmpy_simulate_fmu_with_inputs(fmus_built, tmp_path):
    from fmpy.validation import validate_fmu

    scen = _demo(tmp_path)
    done = export_fmu(scen, tmp_path / "ecsp.fmu", ["err", "ctrl", "sat", "plant"], container="master")
    assert validate_fmu(str(done.fmu)) == []
    proc = subprocess.run([sys.executable, "-m", "fmpy.cli", "validate", str(done.fmu)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "No problems found" in proc.stdout, proc.stdout + proc.stderr
    ours = _ours(scen, tmp_path, "ours")
    res = _in_fmpy_simulate_fmu(done.fmu, ours, {"err.u1": "ref.y"}, tmp_path)
    # The plant's state after each step comes from the whole chain err -> ctrl -> sat evaluated at
    # that tick with that tick's input: bit for bit ours. (FMPy samples the feedthrough outputs
    # after a step but before the next input, so those are not compared.)
    np.testing.assert_allclose(res["plant.y"], ours["plant.y"], rtol=0, atol=ROUNDOFF)
    assert res["ctrl.y"][0] == ours["ctrl.y"][0] and res["plant.y"][-1] == pytest.approx(0.8, abs=1e-3)


def test_a_native_c_member_runs_inside_through_the_fmi_layer(fmus_built, c_fmu_dir, tmp_path):
    (tmp_path / "lag_c.fmu").write_bytes((c_fmu_dir / "lag_c.fmu").read_bytes())
    scen = _demo(tmp_path, replace={'fmu = "lag"': 'fmu = "lag_c.fmu"'})
    diffs = _same_run(scen, ["err", "ctrl", "sat", "plant"], tmp_path, container="master")
    with zipfile.ZipFile(tmp_path / "sub.fmu") as z:
        assert "resources/members/plant.fmu" in z.namelist() and "resources/members/err.fmu" not in z.namelist()
    assert max(diffs.values()) <= ROUNDOFF, diffs


def test_the_demo_jacobi_subsystem_fmpy_refuses_runs_exactly_in_our_master_and_libcosim(fmus_built, tmp_path):
    scen = _demo(tmp_path, jacobi=True)
    diffs = _same_run(scen, ["ctrl", "sat"], tmp_path)           # auto: FMPy's container would run ahead
    assert max(diffs.values()) <= ROUNDOFF, diffs
    if sys.version_info < (3, 11):
        pytest.skip("libcosimpy >= 0.0.6 needs Python >= 3.11")
    pytest.importorskip("libcosimpy", reason="libcosimpy is an optional extra: pip install .[exchange]")
    from orchestration.exchange.ssp_write import export_ssp

    from .test_libcosim import LIBCOSIM_VS_JACOBI, RUNNER as LIBCOSIM_RUNNER

    ssp = export_ssp(tmp_path / "new.toml", tmp_path / "new.ssp")
    out = tmp_path / "libcosim.npz"
    signals = ("ref.y", "plant.y", "sub.ctrl.y", "sub.sat.y", "sub.sat.delta")
    proc = subprocess.run([sys.executable, str(LIBCOSIM_RUNNER), str(ssp), "0.001", "5.0", str(out), *signals],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and "error" not in proc.stderr, proc.stderr[-2000:]
    lc = np.load(out)
    ours = _ours(scen, tmp_path, "ours")
    for name in signals:
        np.testing.assert_allclose(lc[name], ours[name.removeprefix("sub.")], rtol=0, atol=LIBCOSIM_VS_JACOBI,
                                   err_msg=name)


# ---- the two subsystems ------------------------------------------------------------------

def test_auv_case1_controller_exported_equals_the_original_bit_for_bit(fmus_built, tmp_path):
    diffs = _same_run(AUV_CASE1, ["ctrl", "obs", "comp", "sat"], tmp_path)   # auto: the master
    assert read_fmu(tmp_path / "sub.fmu").generation_tool.endswith("--container master (PythonFMU)")
    assert max(diffs.values()) == 0.0, max(diffs.items(), key=lambda kv: kv[1])


def test_helideck_ss2_controller_and_estimator_exported_equal_the_original_bit_for_bit(fmus_built, tmp_path):
    diffs = _same_run(HELIDECK_SS2, ["ctrl", "ade"], tmp_path, stop=4.0)
    assert read_fmu(tmp_path / "sub.fmu").generation_tool.endswith("--container master (PythonFMU)")
    assert max(diffs.values()) == 0.0, max(diffs.items(), key=lambda kv: kv[1])


def test_transformed_connections_inside_and_across_the_master_container_run_exactly(fmus_built, tmp_path):
    from orchestration import toml_read

    from tests.core.helpers import write

    data = toml_read.loads(_demo(tmp_path).read_text())
    for c in data["connections"]:
        if (c["from"], c["to"]) == ("plant.y", "err.u2"):
            c.update(factor=0.5, offset=0.1)         # inside the subsystem: the inner master applies it
        if (c["from"], c["to"]) == ("ref.y", "err.u1"):
            c.update(factor=1.5)                     # across its boundary: the outer scenario keeps it
    scen = write(tmp_path, data, "tr.toml")
    diffs = _same_run(scen, ["err", "ctrl", "sat", "plant"], tmp_path)    # auto: FMPy's container refuses
    assert max(diffs.values()) <= ROUNDOFF, diffs
    assert "factor = 1.5" in (tmp_path / "new.toml").read_text()


def test_the_command_line_says_which_container_auto_chose_and_why(fmus_built, tmp_path, capsys):
    from orchestration.cli import main

    assert main(["export-fmu", str(_demo(tmp_path)), str(tmp_path / "c.fmu"), "--components", "err,ctrl,sat"]) == 0
    out = capsys.readouterr().out
    assert "FMI 2.0 co-simulation FMU (this project's master in a PythonFMU FMU) of err, ctrl, sat" in out
    assert "--container auto chose the master: FMPy's container cannot reproduce it (2 reasons" in out
    assert read_fmu(tmp_path / "c.fmu").model_identifier == "c"
