"""``export-fmu``: a subsystem of a scenario as one FMU (FMPy's Container FMU), and the scenario rewired.

What the container reproduces exactly is in docs/exchange.md ("A subsystem as one FMU"); the
subsystems exported here are of that kind, and their runs equal the original's to round-off
(measured: 0.0, bit for bit, in every comparison below). The ones it cannot reproduce (the AUV's
controller ctrl, obs, comp, sat; the helideck's ctrl and ade) are refused with the reason, and
``--allow-lag`` exports them anyway; ``--container master`` (test_subsystem_master.py) exports
them exactly.

Runs that load a subsystem FMU go through ``subsystem_run.py`` in a subprocess: the container frees
its members' libraries with its instance, and PythonFMU's library cannot be loaded again in the
same process.
"""
from __future__ import annotations

import re
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from orchestration import toml_read
from orchestration.cli import main
from orchestration.exchange.fmu_export.export_fmu import export_fmu
from orchestration.exchange.fmu_export.subsystem import ExportError, plan
from orchestration.fmi.describe import read_fmu
from orchestration.master.api import check_scenario

from tests.core.helpers import scenario, write

from .conftest import DEMO, PROJECT

pytestmark = pytest.mark.fmu

#: Our run with the subsystem FMU against the original: the same operations on the same numbers,
#: so round-off is all that may differ (measured 0.0 everywhere below).
ROUNDOFF = 1e-12
RUNNER = Path(__file__).with_name("subsystem_run.py")
AUV_CASE1 = PROJECT / "scenarios" / "auv" / "case1_ic1.toml"
HELIDECK_SS2 = PROJECT / "scenarios" / "helideck" / "ss2.toml"


def _run(*args: str) -> None:
    proc = subprocess.run([sys.executable, str(RUNNER), *args], capture_output=True, text=True, timeout=600,
                          cwd=PROJECT)
    assert proc.returncode == 0, proc.stderr[-3000:]


def _ours(scen: Path, tmp_path: Path, tag: str, stop: float | None = None, *sets: str) -> dict[str, np.ndarray]:
    out = tmp_path / f"{tag}.npz"
    _run("ours", str(scen), str(out), *([str(stop)] if stop is not None or sets else []), *sets)
    return dict(np.load(out))


def _max_differences(orig: dict, new: dict, name: str) -> dict[str, float]:
    """Per recorded signal of the original: max |difference| to the same signal of the new run
    (renamed ``name.member.var`` where it comes out of the subsystem FMU)."""
    out = {}
    for key, values in orig.items():
        other = new.get(key, new.get(f"{name}.{key}"))
        if other is not None:
            out[key] = float(np.max(np.abs(values - other)))
    return out


def _demo(tmp_path: Path, *, jacobi: bool = False, replace: dict[str, str] | None = None) -> Path:
    text = DEMO.read_text().replace("interval = 10", "interval = 1")
    if jacobi:
        text = text.replace("step = 0.001", 'step = 0.001\nalgorithm = "jacobi"', 1)
    for old, new in (replace or {}).items():
        assert text.count(old) == 1
        text = text.replace(old, new)
    return write(tmp_path, text, "demo.toml")


def _same_run(orig: Path, members: list[str], tmp_path: Path, stop: float | None = None, **kw) -> dict[str, float]:
    """Export ``members``, run the rewritten scenario; the max differences to the original."""
    done = export_fmu(orig, tmp_path / "sub.fmu", members, write=tmp_path / "new.toml", **kw)
    a = _ours(orig, tmp_path, "orig", stop)
    b = _ours(done.scenario, tmp_path, "new", stop)
    assert np.array_equal(a["time"], b["time"])
    diffs = _max_differences(a, b, "sub")
    assert len(diffs) == len(a)  # every recorded signal of the original is there
    return diffs


def _in_fmpy_simulate_fmu(fmu: Path, ours: dict, inputs: dict[str, str], tmp_path: Path) -> dict:
    """``fmu`` run in fmpy.simulate_fmu over the demo's 5 s, its inputs fed from our run's signals
    (FMU input -> our column); its results, on our run's time grid."""
    np.savez(tmp_path / "inputs.npz", time=ours["time"], **{k: ours[v] for k, v in inputs.items()})
    out = tmp_path / "fmpy.npz"
    _run("fmpy", str(fmu), str(out), str(tmp_path / "inputs.npz"), "5.0", "0.001")
    res = dict(np.load(out))
    assert np.array_equal(res["time"], ours["time"])
    return res


# ---- the plan: interface, refusals -------------------------------------------------------------

def test_the_interface_has_member_names_units_descriptions_starts_and_inner_dependencies(fmus_built, tmp_path):
    done = export_fmu(_demo(tmp_path), tmp_path / "vp.fmu", ["ref", "err", "plant"], parameters=["plant.T"],
                      outputs=["err.y"])
    itf = read_fmu(done.fmu)
    assert itf.fmi_version == "2.0" and itf.model_identifier == "container_fmu" and not itf.problems()
    u = itf.variables["plant.u"]
    assert (u.causality, u.start, u.description) == ("input", 0.0, "input signal")
    assert itf.port_names("input") == ["plant.u"]
    assert itf.port_names("output") == ["err.y", "ref.y", "plant.y"]
    # T is exposed with the scenario's value (0.5, not the block's 1.0); K is baked in, not declared
    t = itf.variables["plant.T"]
    assert (t.causality, t.start, t.unit) == ("parameter", 0.5, "s")
    assert "plant.K" not in itf.variables
    # err.y reads plant.y and ref.y inside the FMU, both state-only: it depends on no input of the
    # FMU, so a master orders it without a false algebraic loop through plant.u
    assert itf.output_deps == {"err.y": (), "ref.y": (), "plant.y": ()}
    with zipfile.ZipFile(done.fmu) as z:
        names = z.namelist()
    assert "resources/container.json" in names and "binaries/linux64/container_fmu.so" in names
    assert {"resources/ref/modelDescription.xml", "resources/plant/modelDescription.xml"} <= set(names)


def test_an_output_fed_through_from_an_fmu_input_depends_on_it(fmus_built, tmp_path):
    itf = read_fmu(export_fmu(_demo(tmp_path, jacobi=True), tmp_path / "sp.fmu", ["sat", "plant"]).fmu)
    assert itf.output_deps == {"plant.y": (), "sat.y": ("sat.u",), "sat.delta": ("sat.u",)}


def test_every_reason_the_container_cannot_express_is_reported_at_once(fmus_built, tmp_path):
    data = toml_read.loads(_demo(tmp_path).read_text())
    data["components"]["plant"]["step_multiple"] = 2
    data["components"]["ctrl"]["needs_state"] = True
    data["connections"][1]["delay"] = 1      # plant.y -> err.u2
    st = check_scenario(write(tmp_path, data, "bad.toml"))
    with pytest.raises(ExportError) as exc:
        plan(st, ["err", "ctrl", "plant", "nope", "err"], outputs=["plant.z"], parameters=["ctrl.kk"])
    p = exc.value.problems
    assert "--components: 'err' is listed twice" in p
    assert any(x.startswith("--components: the scenario has no component 'nope'; available: ref, err,") for x in p)
    assert any(x.startswith("--components plant: it steps every 2 base steps") for x in p)
    assert any(x.startswith("--components ctrl: [components.ctrl].needs_state asks for FMU state save/restore")
               for x in p)
    assert any(x.startswith("connection plant.y -> err.u2: a delayed connection between two members") for x in p)
    assert any(x.startswith("--output plant.z: plant has no output 'z'") for x in p)
    assert any(x.startswith("--parameters ctrl.kk: ctrl has no parameter 'kk' (did you mean 'k'?)") for x in p)


def test_a_model_exchange_member_and_a_non_float_crossing_are_refused(fmus_built, tmp_path):
    from .test_model_exchange import REFMUS

    for name in ("VanDerPol", "Feedthrough"):
        (tmp_path / f"{name}.fmu").write_bytes((REFMUS / "fmi2" / f"{name}.fmu").read_bytes())
    data = scenario({"osc": {"fmu": "VanDerPol.fmu", "interface": "model-exchange"},
                     "ft": "Feedthrough.fmu", "src": "Feedthrough.fmu", "g": "gain"},
                    [("osc.x0", "g.u"), ("src.Int32_output", "ft.Int32_input")], output={"variables": ["g.y"]})
    st = check_scenario(write(tmp_path, data))
    with pytest.raises(ExportError) as exc:
        plan(st, ["osc", "ft"])
    assert exc.value.problems == [
        "--components osc: it runs as model-exchange; the container embeds co-simulation FMUs only (it has no "
        "solver for a model-exchange member)",
        "input ft.Int32_input is of type Integer; only Float64 (FMI 2 Real) variables cross the container and its "
        "inner connections in this version"]


def test_a_gauss_seidel_inner_connection_that_would_lag_is_refused_unless_allowed(fmus_built, tmp_path):
    st = check_scenario(_demo(tmp_path))
    with pytest.raises(ExportError) as exc:
        plan(st, ["err", "ctrl", "sat"])
    assert exc.value.problems[0] == (
        "connection err.y -> ctrl.u: err.y depends at the same tick on the subsystem inputs err.u1, err.u2; the "
        "container updates its inner connections only after a step, so ctrl.u would lag one step behind this "
        "scenario's Gauss-Seidel tick; export it with --container master (exact: this project's master inside the "
        "FMU), or members whose inner connections depend on no subsystem input, or accept the lag with --allow-lag")
    assert len(exc.value.problems) == 2          # ctrl.y -> sat.u too
    sub = plan(st, ["err", "ctrl", "sat"], allow_lag=True)
    assert len(sub.lagged) == 2


def test_a_jacobi_output_that_would_run_ahead_is_refused(fmus_built, tmp_path):
    st = check_scenario(_demo(tmp_path, jacobi=True))
    with pytest.raises(ExportError, match=r"output sat.y depends at the same tick on sat.u, which the container "
                                          r"sets from another member right after each step"):
        plan(st, ["ctrl", "sat"])


# ---- the FMU in other hosts -------------------------------------------------------------------

@pytest.mark.parametrize("fmi", [2, 3])
def test_the_fmu_validates_with_fmpy(fmus_built, tmp_path, fmi):
    from fmpy.validation import validate_fmu

    done = export_fmu(_demo(tmp_path), tmp_path / "vp.fmu", ["ref", "err", "plant"], fmi=fmi,
                      parameters=["plant.T"])
    assert validate_fmu(str(done.fmu)) == []
    proc = subprocess.run([sys.executable, "-m", "fmpy.cli", "validate", str(done.fmu)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "No problems found" in proc.stdout, proc.stdout + proc.stderr


def test_the_demo_subsystem_runs_in_fmpy_simulate_fmu_with_inputs_like_our_run(fmus_built, tmp_path):
    scen = _demo(tmp_path)
    done = export_fmu(scen, tmp_path / "vp.fmu", ["ref", "err", "plant"])
    ours = _ours(scen, tmp_path, "ours")
    res = _in_fmpy_simulate_fmu(done.fmu, ours, {"plant.u": "sat.y"}, tmp_path)
    for name in ("plant.y", "ref.y"):
        np.testing.assert_allclose(res[name], ours[name], rtol=0, atol=ROUNDOFF, err_msg=name)
    np.testing.assert_allclose(4.0 * res["err.y"], ours["ctrl.y"], rtol=0, atol=ROUNDOFF)   # ctrl = 4 err
    assert res["plant.y"][-1] == pytest.approx(0.8, abs=1e-3)


def test_the_demo_subsystem_runs_in_libcosim_like_our_jacobi_run(fmus_built, tmp_path):
    if sys.version_info < (3, 11):
        pytest.skip("libcosimpy >= 0.0.6 needs Python >= 3.11")
    pytest.importorskip("libcosimpy", reason="libcosimpy is an optional extra: pip install .[exchange]")
    from orchestration.exchange.ssp_write import export_ssp

    from .test_libcosim import LIBCOSIM_VS_JACOBI, RUNNER as LIBCOSIM_RUNNER

    scen = _demo(tmp_path, jacobi=True)
    done = export_fmu(scen, tmp_path / "sp.fmu", ["sat", "plant"], write=tmp_path / "new.toml")
    ssp = export_ssp(done.scenario, tmp_path / "new.ssp")
    out = tmp_path / "libcosim.npz"
    signals = ("ref.y", "ctrl.y", "sp.sat.y", "sp.sat.delta", "sp.plant.y")
    proc = subprocess.run([sys.executable, str(LIBCOSIM_RUNNER), str(ssp), "0.001", "5.0", str(out), *signals],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "error" not in proc.stderr, proc.stderr[-2000:]   # FMI Library reads the model description silently
    lc = np.load(out)
    ours = _ours(scen, tmp_path, "ours")
    for name in signals:
        # libcosim_run.py gives the sample after initialisation (step 0) too: sample k is our row k
        np.testing.assert_allclose(lc[name], ours[name.removeprefix("sp.")], rtol=0, atol=LIBCOSIM_VS_JACOBI,
                                   err_msg=name)


# ---- in our master, in place of the subsystem ----------------------------------------------

@pytest.mark.parametrize("fmi", [2, 3])
def test_the_demo_with_its_subsystem_fmu_equals_the_original(fmus_built, tmp_path, fmi):
    diffs = _same_run(_demo(tmp_path), ["ref", "err", "plant"], tmp_path, fmi=fmi)
    assert max(diffs.values()) <= ROUNDOFF, diffs


def test_the_demo_jacobi_with_its_subsystem_fmu_equals_the_original(fmus_built, tmp_path):
    diffs = _same_run(_demo(tmp_path, jacobi=True), ["sat", "plant"], tmp_path)
    assert max(diffs.values()) <= ROUNDOFF, diffs


def test_an_exposed_parameter_is_tunable_from_the_new_scenario(fmus_built, tmp_path):
    scen = _demo(tmp_path)
    done = export_fmu(scen, tmp_path / "vp.fmu", ["ref", "err", "plant"], parameters=["plant.T"],
                      write=tmp_path / "new.toml")
    a = _ours(scen, tmp_path, "orig", 5.0, "plant.T=0.25")
    b = _ours(done.scenario, tmp_path, "new", 5.0, "vp.plant.T=0.25")
    base = _ours(scen, tmp_path, "base")
    np.testing.assert_allclose(b["vp.plant.y"], a["plant.y"], rtol=0, atol=ROUNDOFF)
    assert np.max(np.abs(a["plant.y"] - base["plant.y"])) > 1e-2   # T = 0.25 did change the run


def test_a_native_c_member_fmu(fmus_built, c_fmu_dir, tmp_path):
    (tmp_path / "lag_c.fmu").write_bytes((c_fmu_dir / "lag_c.fmu").read_bytes())
    scen = _demo(tmp_path, replace={'fmu = "lag"': 'fmu = "lag_c.fmu"'})
    assert read_fmu(tmp_path / "lag_c.fmu").generation_tool != read_fmu(PROJECT / "fmus" / "lag.fmu").generation_tool
    diffs = _same_run(scen, ["ref", "err", "plant"], tmp_path)
    assert max(diffs.values()) <= ROUNDOFF, diffs


def test_an_fmi3_member_fmu(fmus_built, fmi3_dir, tmp_path):
    (tmp_path / "lag_fmi3.fmu").write_bytes((fmi3_dir / "lag_fmi3.fmu").read_bytes())
    scen = _demo(tmp_path, replace={'fmu = "lag"': 'fmu = "lag_fmi3.fmu"'})
    diffs = _same_run(scen, ["ref", "err", "plant"], tmp_path)      # an FMI 3.0 member in an FMI 2.0 container
    assert max(diffs.values()) <= ROUNDOFF, diffs


def test_auv_case1_with_its_vehicle_side_exported_equals_the_original(fmus_built, tmp_path):
    diffs = _same_run(AUV_CASE1, ["dist", "plant", "obs", "comp"], tmp_path)
    assert max(diffs.values()) <= ROUNDOFF, max(diffs.items(), key=lambda kv: kv[1])


def test_auv_case1_controller_is_refused_with_the_reason(fmus_built):
    with pytest.raises(ExportError) as exc:
        plan(check_scenario(AUV_CASE1), ["ctrl", "obs", "comp", "sat"])
    assert [p.split(":")[0] for p in exc.value.problems] == [
        "connection obs.delta_hat -> ctrl.delta_hat", "connection ctrl.tau_c -> sat.u",
        "connection sat.y -> obs.tau_a", "connection sat.delta -> comp.delta_tau"]


def test_helideck_ss2_with_its_deck_and_estimator_exported_equals_the_original(fmus_built, tmp_path):
    diffs = _same_run(HELIDECK_SS2, ["ship", "landing", "plant", "ade"], tmp_path, stop=8.0)
    assert max(diffs.values()) <= ROUNDOFF, max(diffs.items(), key=lambda kv: kv[1])


def test_helideck_ss2_controller_and_estimator_are_refused_with_the_reason(fmus_built):
    with pytest.raises(ExportError) as exc:
        plan(check_scenario(HELIDECK_SS2), ["ctrl", "ade"])
    assert [p.split(":")[0] for p in exc.value.problems] == [
        "connection ade.f_hat -> ctrl.f_hat", "connection ctrl.z2 -> ade.z2"]


# ---- --write-scenario and the command line ------------------------------------------------

def test_write_scenario_rewires_the_outer_connections(fmus_built, tmp_path):
    done = export_fmu(_demo(tmp_path), tmp_path / "out" / "vp.fmu", ["ref", "err", "plant"],
                      write=tmp_path / "out" / "new.toml", overrides={"ctrl.k": 3.0})
    data = toml_read.loads(done.scenario.read_text())
    assert sorted(data["components"]) == ["ctrl", "sat", "vp"]
    assert data["components"]["vp"] == {"fmu": "vp.fmu"}
    assert data["components"]["ctrl"]["parameters"] == {"k": 3.0}     # --set carried over
    assert data["connections"] == [{"from": "vp.err.y", "to": "ctrl.u"}, {"from": "ctrl.y", "to": "sat.u"},
                                   {"from": "sat.y", "to": "vp.plant.u"}]
    assert data["output"]["variables"] == ["vp.ref.y", "vp.plant.y", "ctrl.y", "sat.y", "sat.delta"]
    assert data["simulation"] == toml_read.loads(DEMO.read_text())["simulation"]
    check_scenario(done.scenario)


def test_the_command_line_builds_or_says_why_not(fmus_built, tmp_path, capsys):
    scen = _demo(tmp_path)
    assert main(["export-fmu", str(scen), str(tmp_path / "c.fmu"), "--components", "err,ctrl,sat",
                 "--container", "fmpy"]) == 2
    err = capsys.readouterr().err
    assert "2 problems" in err and "--allow-lag" in err and "--container master" in err
    assert not (tmp_path / "c.fmu").exists()
    assert main(["export-fmu", str(scen), str(tmp_path / "c.fmu"), "--components", "err,ctrl", "--components",
                 "sat", "--allow-lag", "--write-scenario", str(tmp_path / "c.toml")]) == 0
    out = capsys.readouterr().out
    assert "FMI 2.0 co-simulation FMU (FMPy's Container FMU) of err, ctrl, sat (2 inputs" in out
    assert "note (--allow-lag)" in out
    assert (tmp_path / "c.fmu").is_file() and (tmp_path / "c.toml").is_file()
    assert main(["export-fmu", str(scen), str(tmp_path / "c.zip"), "--components", "plant",
                 "--write-scenario", "/elsewhere/new.toml"]) == 2
    err = capsys.readouterr().err
    assert "expected the name of the .fmu file to write, ending in .fmu" in err


def test_a_written_scenario_elsewhere_names_the_fmu_by_its_absolute_path(fmus_built, tmp_path, capsys):
    """A scenario may name an FMU anywhere (issue 27): a new scenario in a folder that holds
    neither the FMU nor the project names it by its absolute path, and checks."""
    scen = _demo(tmp_path)
    fmu, elsewhere = tmp_path / "lib" / "plant_sub.fmu", tmp_path / "elsewhere" / "new.toml"
    fmu.parent.mkdir()
    assert main(["export-fmu", str(scen), str(fmu), "--components", "plant", "--write-scenario", str(elsewhere)]) == 0
    assert f'fmu = "{fmu.resolve()}"' in elsewhere.read_text()
    capsys.readouterr()
    assert main(["check", str(elsewhere)]) == 0, capsys.readouterr().err


def test_a_transformed_or_string_connection_between_members_is_refused(fmus_built, tmp_path):
    from .test_model_exchange import REFMUS

    data = toml_read.loads(_demo(tmp_path).read_text())
    data["connections"][1]["factor"] = 2.0      # plant.y -> err.u2
    with pytest.raises(ExportError) as exc:
        plan(check_scenario(write(tmp_path, data, "tr.toml")), ["err", "ctrl", "sat", "plant"])
    assert any(x.startswith("connection plant.y -> err.u2: a transformation (factor/offset or map) between two "
                            "members; FMPy's container copies values unchanged (use --container master")
               for x in exc.value.problems)
    st = check_scenario(write(tmp_path, data, "tr.toml"))
    assert plan(st, ["err", "ctrl", "sat", "plant"], container="master").container == "master"
    auto = plan(st, ["err", "ctrl", "sat", "plant"], container="auto")
    assert auto.container == "master" and "a transformation" in auto.chosen_because
    (tmp_path / "Feedthrough.fmu").write_bytes((REFMUS / "fmi2" / "Feedthrough.fmu").read_bytes())
    st = check_scenario(write(tmp_path, scenario({"a": "Feedthrough.fmu", "b": "Feedthrough.fmu"},
                                                 [("a.String_output", "b.String_input")]), "s.toml"))
    with pytest.raises(ExportError) as exc:
        plan(st, ["a", "b"])
    assert "connection a.String_output -> b.String_input: a String connection; only Float64 (FMI 2 Real) variables " \
           "cross the container and its inner connections in this version" in exc.value.problems


def test_an_fmpy_older_than_the_container_needs_is_refused_and_the_package_asks_for_it(fmus_built, tmp_path,
                                                                                      monkeypatch):
    """FMPy 0.3.28-0.3.31 have fmpy.container_fmu, but their container fails these tests: the
    package requires the release that passes them, and an older FMPy gets a message, not a broken FMU."""
    import fmpy

    from orchestration.exchange.fmu_export.subsystem_build import CONTAINER_FMPY, ExportBuildError

    bound = re.search(r'"fmpy>=([0-9.]+)"', (PROJECT / "pyproject.toml").read_text(encoding="utf-8"))
    assert bound is not None and bound.group(1) == CONTAINER_FMPY
    monkeypatch.setattr(fmpy, "__version__", "0.3.31")
    with pytest.raises(ExportBuildError, match=rf"expected FMPy >= {re.escape(CONTAINER_FMPY)} \(the container "
                                               rf"library of older releases .*\), got FMPy 0\.3\.31; upgrade FMPy "
                                               rf"or use --container master"):
        export_fmu(_demo(tmp_path), tmp_path / "old.fmu", ["ref", "err", "plant"], container="fmpy")
    assert not (tmp_path / "old.fmu").exists()


def test_the_export_summary_counts_one_of_a_kind_in_the_singular(fmus_built, tmp_path, capsys):
    scen = _demo(tmp_path)
    assert main(["export-fmu", str(scen), str(tmp_path / "c.fmu"), "--components", "ctrl,sat",
                 "--container", "master"]) == 0
    out = capsys.readouterr().out
    assert "of ctrl, sat (1 input, 3 outputs, 0 parameters, 1 inner connection, step 0.001 s)" in out, out
