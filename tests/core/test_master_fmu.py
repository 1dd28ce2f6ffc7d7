"""The master through real FMUs: analytic oracles, FMU = no-FMI, failures, state, validation."""
from __future__ import annotations

import math
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from orchestration import check_scenario, run_scenario
from orchestration.cli import main
from orchestration.master.recorder import read_csv

from .helpers import lag_step, scenario, write

pytestmark = pytest.mark.fmu
PROJECT = Path(__file__).resolve().parents[2]
EXACT = 1e-12


def test_every_built_fmu_passes_fmpy_validate(fmus_built):
    from fmpy.validation import validate_fmu
    from components.registry import block_paths

    names = sorted(block_paths())
    assert names, "no blocks registered"
    bad = {}
    for name in names:
        problems = validate_fmu(str(fmus_built / f"{name}.fmu"))
        if problems:
            bad[name] = problems
    assert not bad, bad


def test_model_description_has_units_dependencies_initial_unknowns(fmus_built):
    import xml.etree.ElementTree as ET

    root = ET.fromstring(zipfile.ZipFile(fmus_built / "fault.fmu").read("modelDescription.xml"))
    units = [u.get("name") for u in root.find("UnitDefinitions")]
    assert "s" in units
    by_name = {sv.get("name"): (i + 1, sv) for i, sv in enumerate(root.find("ModelVariables"))}
    assert by_name["t_seen"][1].find("Real").get("unit") == "s"
    outs = {int(u.get("index")): u.get("dependencies") for u in root.find("ModelStructure/Outputs")}
    assert outs[by_name["y"][0]] == str(by_name["u"][0])      # feedthrough u -> y
    assert outs[by_name["t_seen"][0]] == ""                    # state only: empty, not absent
    assert len(root.find("ModelStructure/InitialUnknowns")) == 2


def test_lag_step_response_through_the_fmu_is_exact(fmus_built, tmp_path):
    scen = write(tmp_path, lag_step(stop=2.0, step=0.01, start=0.0))
    res = run_scenario(scen)
    assert res.ok, res.error
    t = res.time
    np.testing.assert_allclose(res.signal("plant.y"), 2.0 * (1 - np.exp(-t / 0.5)), rtol=0, atol=1e-13)


def test_communication_points_are_t0_plus_k_h_never_accumulated(fmus_built, tmp_path):
    d = scenario({"f": {"fmu": "fault", "parameters": {"mode": 0}, "inputs": {"u": 0.0}}}, start=0.1, stop=10.1, step=0.1)
    res = run_scenario(write(tmp_path, d))
    k = np.arange(len(res.time))
    assert np.array_equal(res.time, 0.1 + k * 0.1)
    # t_seen at row k is the start of the previous step: t0 + (k-1) h exactly (t += h would drift).
    assert np.array_equal(res.signal("f.t_seen")[1:], 0.1 + (k[1:] - 1) * 0.1)


def test_multirate_component_steps_every_m_ticks_with_held_inputs(fmus_built, tmp_path):
    res = run_scenario(write(tmp_path, lag_step(stop=1.0, step=0.01, start=0.0, step_multiple=10)))
    assert res.ok
    y = res.signal("plant.y")
    # The lag steps 0.1 s at a time: constant over each 10-tick block, exact at the block starts.
    for j in range(10):
        block = y[10 * j:10 * j + 10]
        assert np.all(block == block[0])
        assert abs(block[0] - 2.0 * (1 - math.exp(-0.1 * j / 0.5))) < 1e-13


def _recursion(n, h, algorithm):
    """The demo loop's exact discrete recursion: r -> e = r - y -> u = sat(4 e) -> lag."""
    a = math.exp(-h / 0.5)
    y, ys, u_prev = 0.0, [], 0.0
    for k in range(n + 1):
        t = k * h
        r = 1.0 if t >= 1.0 - 1e-12 else 0.0
        ys.append(y)
        u = max(-2.0, min(2.0, 4.0 * (r - y)))
        if algorithm == "jacobi":
            u, u_prev = u_prev, u
        y = y * a + u * (1 - a)
    return np.array(ys)


def test_gauss_seidel_demo_matches_the_exact_recursion(fmus_built):
    res = run_scenario(PROJECT / "scenarios/demo/lag_loop.toml", stop=2.0)
    ref = _recursion(2000, 0.001, "gs")[::10]
    np.testing.assert_allclose(res.signal("plant.y"), ref, atol=1e-13, rtol=0)


def test_no_fmi_equals_fmu_on_every_shipped_scenario(fmus_built):
    scenarios = sorted((PROJECT / "scenarios").rglob("*.toml"))
    scenarios = [s for s in scenarios if "sweeps" not in s.parts]
    assert scenarios
    for scen in scenarios:
        from orchestration import check_scenario
        st = check_scenario(scen, no_fmi=True)
        if any(c.registry_name is None for c in st.components):
            continue  # a third-party FMU has no Python twin
        horizon = st.scenario.start + min(st.scenario.n_steps, 100) * st.scenario.step
        a = run_scenario(scen, no_fmi=True, stop=horizon)
        b = run_scenario(scen, no_fmi=False, stop=horizon)
        assert a.ok == b.ok, (scen, a.error, b.error)
        assert a.columns == b.columns
        diff = np.nanmax(np.abs(a.table - b.table)) if a.table.size else 0.0
        assert diff <= EXACT, (scen, diff)


def test_failure_mid_run_stops_with_component_time_message_and_keeps_results(fmus_built, tmp_path):
    d = scenario({"src": "sine", "bad": {"fmu": "fault", "parameters": {"t_fail": 1.0, "mode": 1}}},
                 [("src.y", "bad.u")], stop=2.0, step=0.01, output={"interval": 1})
    scen = write(tmp_path, d)
    res = run_scenario(scen, out_dir=tmp_path / "out")
    assert not res.ok
    assert res.error.component == "bad"
    assert abs(res.error.time - 1.0) < 1e-9
    assert "injected failure" in res.error.message
    cols, data = read_csv(res.csv_path)
    assert cols[0] == "time [s]" and data[-1, 0] == pytest.approx(1.0)
    assert len(data) == 101
    # the CLI exits 1 and says where
    assert main(["run", str(scen), "--out", str(tmp_path / "cli"), "-q", "--no-plot"]) == 1


def test_nan_output_stops_the_run_naming_the_variable(fmus_built, tmp_path):
    d = scenario({"bad": {"fmu": "fault", "parameters": {"t_fail": 0.5, "mode": 2}, "inputs": {"u": 1.0}}},
                 stop=1.0, step=0.1)
    res = run_scenario(write(tmp_path, d))
    assert not res.ok and res.error.component == "bad" and res.error.variable == "y"
    assert res.error.time == pytest.approx(0.6)
    assert "NaN" in res.error.message


def test_invalid_parameter_is_refused_by_check_with_the_blocks_message(fmus_built, tmp_path):
    from orchestration import ScenarioError

    scen = write(tmp_path, lag_step(stop=1.0, step=0.1, start=0.0, T=-0.5))
    for no_fmi in (False, True):
        with pytest.raises(ScenarioError, match=r"plant \(lag\): invalid parameters: T: expected a finite time "
                                                r"constant > 0 s, got -0\.5"):
            run_scenario(scen, no_fmi=no_fmi)


def test_invalid_parameter_is_reported_by_the_fmu(fmus_built, tmp_path):
    """An FMU that check does not know as one of ours (here a copy under another name) is not
    checked in-process; the face then reports the parameter at initialisation."""
    import shutil

    shutil.copy(fmus_built / "lag.fmu", tmp_path / "other_lag.fmu")
    res = run_scenario(write(tmp_path, lag_step(stop=1.0, step=0.1, start=0.0, fmu="other_lag.fmu", T=-0.5)))
    assert not res.ok and res.error.component == "plant"
    assert "T: expected a finite time constant > 0 s, got -0.5" in res.error.message


def test_fmu_state_rollback_repeats_bit_identically(fmus_built, tmp_path):
    """PythonFMU defect E (docs/fmi-notes.md): the lag's state x is not a registered variable; it must still roll back."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    path = str(fmus_built / "lag.fmu")
    md = read_model_description(path)
    unzip = extract(path, str(tmp_path / "lag"))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="lag1")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    h = 0.01

    def run(k0, n):
        out = []
        for k in range(k0, k0 + n):
            fmu.setReal([vr["u"]], [math.sin(k * h)])
            out.append(fmu.getReal([vr["y"]])[0])
            fmu.doStep(k * h, h)
        return out

    run(0, 50)
    state = fmu.getFMUstate()
    a = run(50, 50)
    fmu.setFMUstate(state)
    b = run(50, 50)
    fmu.freeFMUstate(state)
    fmu.terminate()
    fmu.fmi2FreeInstance(fmu.component)  # not freeInstance(): unloading PythonFMU's library crashes a reload
    assert a == b and a[0] != a[-1]


def test_fmus_from_another_build_are_refused_with_a_clear_message(fmus_built, tmp_path):
    """PythonFMU defect B: a lag.fmu whose bundled code differs from the loaded one is refused."""
    src = fmus_built / "lag.fmu"
    dst = tmp_path / "lag.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "resources/mfmu_lag.py":
                data = data.replace(b'BUILD_HASH = "', b'BUILD_HASH = "0000')
            zout.writestr(item, data)
    scen = write(tmp_path, lag_step(stop=1.0, step=0.1, start=0.0, fmu="lag.fmu"))
    # A fresh process: in this one, mfmu_lag is already imported (which is exactly defect B). `check`
    # refuses this FMU before it runs (test_scenario_validation); switched off here, the face's own
    # refusal at t = 0 is what is left, as in a host that does not check.
    code = ("import sys; import orchestration.master.structure as s; s.stale_build_problem = lambda path: None; "
            "from orchestration import run_scenario; r = run_scenario(sys.argv[1]); "
            "print(r.error); sys.exit(0 if not r.ok else 3)")
    out = subprocess.run([sys.executable, "-c", code, str(scen)], capture_output=True, text=True, cwd=PROJECT,
                         timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "plant failed at t = 0 s" in out.stdout and "was built from components version" in out.stdout


def test_cli_run_writes_results_plot_and_exits_zero(fmus_built, tmp_path, capsys):
    rc = main(["run", str(PROJECT / "scenarios/demo/lag_loop.toml"), "--out", str(tmp_path), "-q"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "results:" in out and (tmp_path / "lag_loop.csv").is_file() and (tmp_path / "lag_loop.png").is_file()
    assert (tmp_path / "run.json").is_file() and (tmp_path / "lag_loop.npz").is_file()
    assert main(["info", "lag"]) == 0
    assert main(["list"]) == 0


def test_jacobi_is_a_one_step_exchange_delay(fmus_built, tmp_path):
    text = (PROJECT / "scenarios/demo/lag_loop.toml").read_text().replace("step = 0.001", 'step = 0.001\nalgorithm = "jacobi"')
    scen = write(tmp_path, text, "lag_loop_jacobi.toml")
    res = run_scenario(scen, stop=2.0)
    assert res.ok
    # Jacobi: each block reads the others' outputs of this tick before any input changes, so
    # every edge delays one tick; compare to the GS run shifted by the chain's delay.
    gs = run_scenario(PROJECT / "scenarios/demo/lag_loop.toml", stop=2.0)
    assert not np.allclose(res.signal("plant.y"), gs.signal("plant.y"))
    assert abs(res.signal("plant.y")[-1] - gs.signal("plant.y")[-1]) < 1e-3


def test_time_dependent_blocks_agree_bit_for_bit_between_fmu_and_no_fmi(fmus_built, tmp_path):
    """The FMU evaluates outputs at its own clock (previous point + step), which differs from
    t0 + k*h by an ulp at some ticks; the no-FMI mode keeps the same clock so the runs agree."""
    d = scenario({"src": {"fmu": "sine", "parameters": {"frequency": 3.7}},
                  "plant": {"fmu": "lag", "parameters": {"T": 0.05}}}, [("src.y", "plant.u")], stop=30.0, step=0.01)
    scen = write(tmp_path, d)
    a = run_scenario(scen, no_fmi=True)
    b = run_scenario(scen, no_fmi=False)
    assert np.array_equal(a.table, b.table)


def test_sys_path_grows_by_one_entry_per_fmu_file_not_per_instantiation(fmus_built):
    """PythonFMU defect C: every instantiation prepends its resources folder to sys.path."""
    import sys as _sys

    run_scenario(PROJECT / "scenarios/demo/lag_loop.toml", stop=0.01)
    n0 = len(_sys.path)
    for _ in range(10):
        assert run_scenario(PROJECT / "scenarios/demo/lag_loop.toml", stop=0.01).ok
    assert len(_sys.path) == n0


def test_python_fmus_share_one_loaded_copy_of_the_export_binary(fmus_built, tmp_path):
    """Identical PythonFMU binaries are hard links to one file (one loaded copy), and a
    different binary is left alone."""
    import os
    import shutil

    from orchestration.fmi.loader import FmuLoader

    loader = FmuLoader()                                     # fresh state: nothing extracted yet
    dirs = [Path(loader.extract((fmus_built / f"{n}.fmu").resolve(), n, True)) for n in ("gain", "lag", "sum")]
    libs = [next((d / "binaries").glob("*/*.so")) for d in dirs]
    assert os.path.samefile(libs[0], libs[1]) and os.path.samefile(libs[0], libs[2])
    assert loader.extract((fmus_built / "lag.fmu").resolve(), "lag", True) == str(dirs[1])   # once per file
    assert run_scenario(PROJECT / "scenarios/demo/lag_loop.toml", stop=0.1).ok   # still runs

    other = tmp_path / "x" / "binaries" / "linux64"
    other.mkdir(parents=True)
    shutil.copy(libs[0], other / "x.so")
    with open(other / "x.so", "ab") as fh:
        fh.write(b"\0")                                      # no longer byte-identical
    loader.share_binaries(tmp_path / "x")
    assert not os.path.samefile(libs[0], other / "x.so")


def test_fmpy_wrappers_are_reused_once_their_instance_is_freed(fmus_built):
    """Constructing FMPy's slave wrapper costs 3-4 ms per FMU: a later run takes the freed ones."""
    from orchestration.fmi.loader import FmuLoader
    from orchestration.master.execution import execute

    st = check_scenario(PROJECT / "scenarios/demo/lag_loop.toml")
    loader = FmuLoader()
    assert loader.pooled_wrappers() == []
    assert execute(st, stop=0.01, loader=loader).ok
    pooled = {id(f) for f in loader.pooled_wrappers()}
    assert len(pooled) == len(st.components)                                  # one per freed instance
    assert execute(st, stop=0.01, loader=loader).ok
    assert {id(f) for f in loader.pooled_wrappers()} == pooled                # the same objects again
    assert len(loader.pooled_wrappers()) == len(pooled)                       # none lost, none added


@pytest.mark.parametrize("mode", ["raw", "ffi"])
def test_every_fmi_call_path_gives_bit_identical_results(fmus_built, monkeypatch, mode):
    """The C module, bare PyDLL pointers and FMPy's ctypes functions are three ways of making the
    same calls (orchestration.fmi.calls: one CallPath class each, picked by calls.choose)."""
    from orchestration.fmi import calls

    seen = []
    orig = calls.choose

    def spy(*args, **kw):
        path = orig(*args, **kw)
        seen.append(path.name)
        return path
    monkeypatch.setattr(calls, "choose", spy)
    scen = PROJECT / "scenarios/auv/case2_ic1.toml"
    ref = run_scenario(scen, stop=1.0)
    assert set(seen) == {"c" if calls.c_module() is not None else "raw"}
    seen.clear()
    monkeypatch.setenv("MARINE_FMU_CALLS", mode)
    other = run_scenario(scen, stop=1.0)
    assert ref.ok and other.ok
    assert set(seen) == {mode}
    assert np.array_equal(ref.table, other.table)


def test_an_unknown_call_path_is_refused_by_name(fmus_built, monkeypatch):
    from orchestration.errors import UsageError

    monkeypatch.setenv("MARINE_FMU_CALLS", "fast")
    with pytest.raises(UsageError, match="MARINE_FMU_CALLS: expected one of c, raw, ffi, got 'fast'"):
        run_scenario(PROJECT / "scenarios/demo/lag_loop.toml", stop=0.01)


def test_the_c_call_module_is_built_where_ci_requires_it():
    """``orchestration.fmi._fmicall`` is optional (setup.py, optional=True); CI sets
    MARINE_FMU_REQUIRE_C=1 so that a build that silently fell back to ctypes is noticed."""
    import os

    from orchestration.fmi.calls import c_module

    if os.environ.get("MARINE_FMU_REQUIRE_C") != "1":
        pytest.skip("MARINE_FMU_REQUIRE_C is not set (only CI requires the C module)")
    mod = c_module()
    assert mod is not None, "orchestration.fmi._fmicall was not compiled: is a C compiler installed?"
    with pytest.raises(TypeError):
        mod.vr_values(0, 0, 0)                 # wrong arity is refused, not called
    with pytest.raises(ValueError):
        mod.do_step(0, 0, 0.0, 0.01)           # a null function pointer is refused


def test_generic_blocks_through_their_fmus_against_closed_forms(fmus_built, tmp_path):
    """Constant, sine, table, gain, sum and saturation_3 through their FMUs, each against its formula."""
    comps = {
        "c": {"fmu": "constant", "parameters": {"value": 2.5}},
        "s": {"fmu": "sine", "parameters": {"amplitude": 2.0, "frequency": 0.5, "phase": 0.3, "offset": -1.0}},
        "tb": {"fmu": "table_4", "parameters": {"times": [0.0, 1.0, 2.0, 2.0], "values": [0.0, 4.0, -4.0, -4.0]}},
        "g": {"fmu": "gain", "parameters": {"k": -3.0}},
        "add": {"fmu": "sum", "parameters": {"k1": 1.0, "k2": 0.5}},
        "sat": {"fmu": "saturation_3", "parameters": {"lower": [-1.0, -2.0, 0.0], "upper": [1.0, 2.0, 0.5]}},
    }
    text = scenario(comps, [("s.y", "g.u"), ("c.y", "add.u1"), ("tb.y", "add.u2"), ("s.y", "sat.u[1]"),
                            ("tb.y", "sat.u[2]"), ("g.y", "sat.u[3]")], stop=3.0, step=0.01)
    res = run_scenario(write(tmp_path, text))
    assert res.ok, res.error
    t = res.time
    sine = -1.0 + 2.0 * np.sin(2 * np.pi * 0.5 * t + 0.3)
    table = np.interp(t, [0.0, 1.0, 2.0], [0.0, 4.0, -4.0])
    tol = 1e-12  # sin/interp evaluated at the FMU's clock, which may differ from t0 + k*h by an ulp
    np.testing.assert_array_equal(res.signal("c.y"), 2.5)
    np.testing.assert_allclose(res.signal("s.y"), sine, atol=tol, rtol=0)
    np.testing.assert_allclose(res.signal("tb.y"), table, atol=tol, rtol=0)
    np.testing.assert_allclose(res.signal("g.y"), -3.0 * sine, atol=3 * tol, rtol=0)
    np.testing.assert_allclose(res.signal("add.y"), 2.5 + 0.5 * table, atol=tol, rtol=0)
    expect = np.clip(np.column_stack([sine, table, -3.0 * sine]), [-1.0, -2.0, 0.0], [1.0, 2.0, 0.5])
    np.testing.assert_allclose(res.signal("sat.y"), expect, atol=3 * tol, rtol=0)
    np.testing.assert_allclose(res.signal("sat.delta"), expect - np.column_stack([sine, table, -3.0 * sine]),
                               atol=3 * tol, rtol=0)
