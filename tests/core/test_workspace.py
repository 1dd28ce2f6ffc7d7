"""A new user's own workspace (issue 27): scenarios in a folder outside the project, FMUs from a
team library elsewhere, results that never land on another scenario's, a swap with another
tool's port names. Every test works through the command line from ``tmp_path`` (outside the
checkout) and checks the exit code and the message, never a traceback."""
from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from orchestration.cli import main
from orchestration.master.fmupath import ENV
from orchestration.master.owner import default_out
from orchestration.master.recorder import read_csv

from .helpers import lag_step, scenario, toml_text, write

pytestmark = pytest.mark.fmu
PROJECT = Path(__file__).resolve().parents[2]
FEEDTHROUGH = PROJECT / "tests" / "data" / "refmus" / "fmi2" / "Feedthrough.fmu"
# The lag's exact zero-order-hold update meets the analytic step response at the grid points.
EXACT = 1e-12


def _lag_response(t: np.ndarray, K: float = 2.0, T: float = 0.5) -> np.ndarray:
    return K * (1.0 - np.exp(-t / T))


@pytest.fixture
def home(tmp_path, monkeypatch, fmus_built):
    """A user's folder outside the checkout, a team library of FMUs in another, no FMU path set."""
    monkeypatch.delenv(ENV, raising=False)
    work = tmp_path / "work"
    lib = tmp_path / "team-lib"
    work.mkdir()
    lib.mkdir()
    shutil.copy(fmus_built / "lag.fmu", lib / "teamlag.fmu")
    shutil.copy(FEEDTHROUGH, lib / "Feedthrough.fmu")
    monkeypatch.chdir(work)
    assert PROJECT not in work.resolve().parents
    return work, lib


# ---------------------------------------------------------------------------------------------
# 1. the FMU search path
# ---------------------------------------------------------------------------------------------
def test_an_absolute_path_into_a_team_library_runs(home, capsys):
    work, lib = home
    scen = write(work, lag_step(stop=1.0, step=0.01, start=0.0, fmu=str(lib / "teamlag.fmu")), "loop.toml")
    assert main(["check", str(scen)]) == 0
    out = capsys.readouterr().out
    assert f"plant: {lib / 'teamlag.fmu'} (an absolute path)" in out
    assert main(["run", str(scen), "-q", "--no-plot"]) == 0, capsys.readouterr().err
    cols, data = read_csv(work / "results" / "loop" / "loop.csv")     # beside the scenario
    y = data[:, cols.index("plant.y")]
    np.testing.assert_allclose(y, _lag_response(data[:, 0]), rtol=0, atol=EXACT)


@pytest.mark.parametrize("how", ["--fmu-path", "fmu_path", "env"])
def test_a_relative_name_is_found_on_the_search_path(home, monkeypatch, capsys, how):
    work, lib = home
    data = lag_step(stop=0.1, step=0.01, start=0.0, fmu="teamlag.fmu")
    args: list[str] = []
    if how == "--fmu-path":
        args = ["--fmu-path", str(lib)]
        origin = "--fmu-path"
    elif how == "fmu_path":
        data["fmu_path"] = ["../team-lib"]      # relative to the scenario's folder
        origin = "fmu_path in the scenario"
    else:
        monkeypatch.setenv(ENV, f"{work / 'nonexistent'}:{lib}")
        origin = ENV
    scen = write(work, data, "loop.toml")
    assert main(["check", str(scen), *args]) == 0, capsys.readouterr().err
    assert f"plant: {lib / 'teamlag.fmu'} ({origin})" in capsys.readouterr().out


def test_the_search_order_is_scenario_folder_then_command_line_then_file_then_environment(home, monkeypatch,
                                                                                           fmus_built, capsys):
    work, lib = home
    folders = {name: work.parent / name for name in ("cli", "listed", "env")}
    for f in folders.values():
        f.mkdir()
        shutil.copy(fmus_built / "lag.fmu", f / "teamlag.fmu")
    monkeypatch.setenv(ENV, str(folders["env"]))
    data = lag_step(stop=0.1, step=0.01, start=0.0, fmu="teamlag.fmu")
    data["fmu_path"] = [str(folders["listed"])]
    scen = write(work, data, "loop.toml")

    def found() -> str:
        assert main(["check", str(scen), "--fmu-path", str(folders["cli"])]) == 0
        return next(line.strip() for line in capsys.readouterr().out.splitlines() if line.strip().startswith("plant:"))

    shutil.copy(fmus_built / "lag.fmu", work / "teamlag.fmu")
    assert found() == f"plant: {work / 'teamlag.fmu'} (the scenario's folder)"
    (work / "teamlag.fmu").unlink()
    assert found() == f"plant: {folders['cli'] / 'teamlag.fmu'} (--fmu-path)"
    (folders["cli"] / "teamlag.fmu").unlink()
    assert found() == f"plant: {folders['listed'] / 'teamlag.fmu'} (fmu_path in the scenario)"
    (folders["listed"] / "teamlag.fmu").unlink()
    assert found() == f"plant: {folders['env'] / 'teamlag.fmu'} ({ENV})"


def test_a_name_found_nowhere_lists_every_folder_looked_in(home, monkeypatch, capsys):
    work, lib = home
    monkeypatch.setenv(ENV, str(lib))
    scen = write(work, lag_step(stop=0.1, step=0.01, start=0.0, fmu="nosuch.fmu"), "loop.toml")
    assert main(["check", str(scen), "--fmu-path", str(lib)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert (f"[components.plant]: FMU file 'nosuch.fmu' not found; looked in: {work} (the scenario's folder); "
            f"{lib} (--fmu-path); {lib} ({ENV}); {PROJECT / 'fmus'} (the project's fmus/)") in err


def test_a_search_folder_that_is_not_one_is_named(home, capsys):
    work, _lib = home
    data = lag_step(stop=0.1, step=0.01, start=0.0)
    data["fmu_path"] = ["no-such-lib"]
    scen = write(work, data, "loop.toml")
    assert main(["check", str(scen), "--fmu-path", str(work / "missing")]) == 2
    err = capsys.readouterr().err
    assert f"--fmu-path {work / 'missing'}: expected a folder of FMUs, but it does not exist" in err
    assert f"fmu_path: 'no-such-lib' is not a folder (it resolves to {work / 'no-such-lib'})" in err


def test_an_ssp_source_outside_its_archive_is_still_refused(tmp_path):
    """The search path is a TOML scenario's: an SSP's FMUs stay inside the archive (unchanged)."""
    import zipfile

    from orchestration.errors import ScenarioError
    from orchestration.master.api import check_scenario

    text = ('<?xml version="1.0" encoding="UTF-8"?>\n<ssd:SystemStructureDescription '
            'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" version="1.0" name="s">'
            '<ssd:System name="s"><ssd:Elements><ssd:Component name="a" source="../../outside.fmu" '
            'type="application/x-fmu-sharedlibrary"/></ssd:Elements></ssd:System>'
            '</ssd:SystemStructureDescription>')
    ssp = tmp_path / "s.ssp"
    with zipfile.ZipFile(ssp, "w") as z:
        z.writestr("SystemStructure.ssd", text)
    with pytest.raises(ScenarioError, match=r"outside"):
        check_scenario(ssp)


# ---------------------------------------------------------------------------------------------
# 2. results placement and ownership
# ---------------------------------------------------------------------------------------------
def test_results_go_beside_the_scenario_and_run_json_names_it(home, capsys):
    work, lib = home
    a, b = work / "a", work / "b"
    a.mkdir()
    b.mkdir()
    sa = write(a, lag_step(stop=0.2, step=0.01, start=0.0, fmu=str(lib / "teamlag.fmu")), "loop.toml")
    sb = write(b, lag_step(stop=0.3, step=0.01, start=0.0, fmu=str(lib / "teamlag.fmu"), K=3.0), "loop.toml")
    for s in (sa, sb):
        assert main(["run", str(s.relative_to(work)), "-q", "--no-plot"]) == 0, capsys.readouterr().err
    for s, stop in ((sa, 0.2), (sb, 0.3)):
        out = s.parent / "results" / "loop"
        info = json.loads((out / "run.json").read_text())
        assert info["scenario"] == str(s)                        # absolute, though run with a relative path
        assert info["scenario_sha256"] == hashlib.sha256(s.read_bytes()).hexdigest()
        assert info["stop"] == pytest.approx(stop)
    assert not (PROJECT / "results" / "loop" / "run.json").exists() or \
        json.loads((PROJECT / "results" / "loop" / "run.json").read_text())["scenario"] not in (str(sa), str(sb))


def test_another_scenario_of_the_same_name_is_refused_then_overwrites_when_asked(home, capsys):
    work, lib = home
    a, b = work / "a", work / "b"
    a.mkdir()
    b.mkdir()
    sa = write(a, lag_step(stop=0.2, step=0.01, start=0.0, fmu=str(lib / "teamlag.fmu")), "loop.toml")
    sb = write(b, lag_step(stop=0.3, step=0.01, start=0.0, fmu=str(lib / "teamlag.fmu")), "loop.toml")
    out = work / "shared"
    assert main(["run", str(sa), "--out", str(out), "-q", "--no-plot"]) == 0
    before = (out / "loop.csv").read_bytes()
    capsys.readouterr()
    assert main(["run", str(sb), "--out", str(out), "-q", "--no-plot"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert f"--out {out}: it holds the results of another scenario, {sa} (its run.json)" in err
    assert "--overwrite to replace them" in err
    assert (out / "loop.csv").read_bytes() == before           # nothing of the first run was touched
    # The same scenario again replaces its own results, as before.
    assert main(["run", str(sa), "--out", str(out), "-q", "--no-plot"]) == 0
    assert main(["run", str(sb), "--out", str(out), "-q", "--no-plot", "--overwrite"]) == 0
    assert json.loads((out / "run.json").read_text())["scenario"] == str(sb)


def test_a_folder_with_another_stems_results_is_refused(home, capsys):
    """A run.json of an older version (a relative path) or none at all: the other scenario's
    result files still say whose the folder is."""
    work, lib = home
    s1 = write(work, lag_step(stop=0.1, step=0.01, start=0.0, fmu=str(lib / "teamlag.fmu")), "first.toml")
    s2 = write(work, lag_step(stop=0.1, step=0.01, start=0.0, fmu=str(lib / "teamlag.fmu")), "second.toml")
    out = work / "out"
    assert main(["run", str(s1), "--out", str(out), "-q", "--no-plot"]) == 0
    info = json.loads((out / "run.json").read_text())
    info["scenario"] = "first.toml"
    (out / "run.json").write_text(json.dumps(info))
    capsys.readouterr()
    assert main(["run", str(s2), "--out", str(out), "-q", "--no-plot"]) == 2
    assert "it holds the results of another scenario (first.csv)" in capsys.readouterr().err
    assert main(["run", str(s2), "--out", str(out), "-q", "--no-plot", "--overwrite"]) == 0
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == \
        ["run.json", "second.csv", "second.npz"]


def test_a_scenario_inside_the_project_keeps_the_projects_results_folder():
    assert default_out(PROJECT / "scenarios" / "demo" / "lag_loop.toml") == PROJECT / "results" / "lag_loop"
    assert default_out(PROJECT / "scenarios" / "sweeps" / "demo_gain.toml", "sweeps") == \
        PROJECT / "results" / "sweeps" / "demo_gain"


def test_a_sweep_outside_the_project_writes_beside_it_and_owns_its_folder(home, capsys):
    work, lib = home
    a, b = work / "a", work / "b"
    for d in (a, b):
        d.mkdir()
        write(d, lag_step(stop=0.1, step=0.01, start=0.0, fmu=str(lib / "teamlag.fmu")), "loop.toml")
        (d / "gains.toml").write_text(toml_text({"sweep": {"scenario": "loop.toml"},
                                                 "parameters": {"plant.K": {"values": [1.0, 2.0]}}}))
    assert main(["sweep", str(a / "gains.toml"), "--workers", "1", "-q", "--no-plot"]) == 0, capsys.readouterr().err
    out = a / "results" / "sweeps" / "gains"
    assert (out / "index.csv").is_file()
    assert json.loads((out / "sweep.json").read_text())["sweep"] == str(a / "gains.toml")
    capsys.readouterr()
    assert main(["sweep", str(b / "gains.toml"), "--workers", "1", "-q", "--no-plot", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"it holds the results of another sweep, {a / 'gains.toml'} (its sweep.json)" in err
    assert "Traceback" not in err
    assert main(["sweep", str(b / "gains.toml"), "--workers", "1", "-q", "--no-plot", "--out", str(out),
                 "--overwrite"]) == 0
    assert json.loads((out / "sweep.json").read_text())["sweep"] == str(b / "gains.toml")


# ---------------------------------------------------------------------------------------------
# 3. a swap with another tool's port names: the Modelica Reference FMU Feedthrough
# ---------------------------------------------------------------------------------------------
def _gain_loop(work: Path, ctrl: dict | None = None) -> Path:
    """constant 0.5 -> ctrl (gain k = 1) -> plant (lag, T = 0.5 s, K = 2): a unit gain is what the
    Feedthrough FMU is, so the swapped run has the same analytic answer."""
    comps = {"src": {"fmu": "constant", "parameters": {"value": 0.5}},
             "ctrl": ctrl or {"fmu": "gain", "parameters": {"k": 1.0}},
             "plant": {"fmu": "lag", "parameters": {"T": 0.5, "K": 2.0}}}
    data = scenario(comps, [("src.y", "ctrl.u"), ("ctrl.y", "plant.u")], stop=1.0, step=0.01, start=0.0,
                    output={"variables": ["plant.y", "ctrl.y"], "plot": ["ctrl.y"]})
    return write(work, data, "gain_loop.toml")


def test_swap_without_a_map_hints_the_only_real_continuous_input(home, capsys):
    work, lib = home
    scen = _gain_loop(work)
    assert main(["check", str(scen), "--swap", f"ctrl={lib / 'Feedthrough.fmu'}"]) == 2
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err
    assert ("connection src.y -> ctrl.u: Feedthrough.fmu has no input 'u' (used as ctrl.u); the only Float64 "
            "continuous input it has: Float64_continuous_input (other inputs: ") in cap.out
    assert "map it with --map u=Float64_continuous_input" in cap.out
    assert "the only Float64 continuous output it has: Float64_continuous_output" in cap.out


def test_swap_with_a_map_runs_and_names_follow_it(home, capsys):
    work, lib = home
    scen = _gain_loop(work)
    swap = ["--swap", "ctrl=Feedthrough.fmu", "--fmu-path", str(lib),   # a relative name, found on the path
            "--map", "u=Float64_continuous_input,y=Float64_continuous_output,k=Float64_tunable_parameter",
            "--set", "ctrl.k=0.25"]
    assert main(["check", str(scen), *swap]) == 0, capsys.readouterr()
    out = capsys.readouterr().out
    assert "swap is safe" in out
    # The other inputs are what `check` says of a scenario written with Feedthrough: notes.
    assert "ctrl: new inputs of Feedthrough.fmu not connected, they keep their start value: Float64_discrete_input = 0" in out
    assert main(["run", str(scen), *swap, "-q", "--out", str(work / "swapped")]) == 0, capsys.readouterr().err
    cols, data = read_csv(work / "swapped" / "gain_loop.csv")
    assert "ctrl.Float64_continuous_output" in cols and "plant.y" in cols     # recorded under the FMU's name
    np.testing.assert_allclose(data[:, cols.index("plant.y")], 0.5 * _lag_response(data[:, 0]), rtol=0, atol=EXACT)
    assert (work / "swapped" / "gain_loop.png").is_file()                     # [output].plot followed the map


def test_the_same_map_in_the_scenario_runs_as_the_swap_does(home, capsys):
    work, lib = home
    ctrl = {"fmu": str(lib / "Feedthrough.fmu"), "parameters": {"k": 1.0},
            "map": {"u": "Float64_continuous_input", "y": "Float64_continuous_output", "k": "Float64_fixed_parameter"}}
    scen = _gain_loop(work, ctrl)
    assert main(["check", str(scen)]) == 0, capsys.readouterr().err
    out = capsys.readouterr().out
    assert "ctrl: inputs of Feedthrough.fmu not connected, they keep their start value: Float64_discrete_input = 0" in out
    assert main(["run", str(scen), "-q", "--no-plot", "--out", str(work / "mapped")]) == 0, capsys.readouterr().err
    cols, data = read_csv(work / "mapped" / "gain_loop.csv")
    np.testing.assert_allclose(data[:, cols.index("plant.y")], 0.5 * _lag_response(data[:, 0]), rtol=0, atol=EXACT)


def test_a_map_target_the_fmu_does_not_have_is_named_with_the_closest(home, capsys):
    work, lib = home
    ctrl = {"fmu": str(lib / "Feedthrough.fmu"), "map": {"u": "Float64_continuous_inpt", "y": "Float64_continuous_output"}}
    scen = _gain_loop(work, ctrl)
    assert main(["check", str(scen)]) == 2
    err = capsys.readouterr().err
    assert ("connection src.y -> ctrl.Float64_continuous_inpt: ctrl has no variable 'Float64_continuous_inpt' "
            "(did you mean 'Float64_continuous_input'?)") in err


def test_a_map_that_is_not_names_to_names_is_refused(home, capsys):
    work, _lib = home
    scen = _gain_loop(work, {"fmu": "gain", "map": {"u": 3, "y": "out", "k": "out"}})
    assert main(["check", str(scen)]) == 2
    err = capsys.readouterr().err
    assert "[components.ctrl].map: u = 3: expected a port name = the name of one of the FMU's ports" in err
    assert "[components.ctrl].map: 'out' is the target of two names (y and k)" in err


def test_a_map_without_a_swap_or_with_two_is_a_usage_error(home, capsys):
    work, lib = home
    scen = _gain_loop(work)
    assert main(["check", str(scen), "--map", "u=x"]) == 2
    assert "--map u=x: expected a --swap COMP=PATH.fmu for the map to apply to" in capsys.readouterr().err
    two = ["--swap", f"ctrl={lib / 'Feedthrough.fmu'}", "--swap", f"plant={lib / 'teamlag.fmu'}"]
    assert main(["check", str(scen), *two, "--map", "u=x"]) == 2
    assert "--map u=x: expected COMP:old=new with 2 --swap options" in capsys.readouterr().err


def test_a_toml_connection_to_a_missing_port_hints_the_only_input(home, capsys):
    work, lib = home
    scen = _gain_loop(work, {"fmu": str(lib / "teamlag.fmu")})
    text = scen.read_text().replace('to = "ctrl.u"', 'to = "ctrl.v"')
    scen.write_text(text)
    assert main(["check", str(scen)]) == 2
    assert ("ctrl has no variable 'v' (its only input is 'u': for another FMU's names, map = {v = \"u\"} in "
            "[components.ctrl])") in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------
# 4. the smaller items
# ---------------------------------------------------------------------------------------------
def test_a_missing_fmu_is_one_problem_not_also_a_plot_problem(home, capsys):
    work, _lib = home
    data = lag_step(stop=0.1, step=0.01, start=0.0, fmu="gone.fmu")
    data["output"] = {"variables": ["plant.y"], "plot": ["plant.y"]}
    scen = write(work, data, "gone.toml")
    assert main(["check", str(scen)]) == 2
    err = capsys.readouterr().err
    assert "1 problem:" in err and "[components.plant]: FMU file 'gone.fmu' not found" in err
    assert "is not a recorded output" not in err


def test_the_plot_title_is_the_scenarios_title(home):
    from orchestration.master.api import run_scenario
    from orchestration.reports.plots import plot_title

    work, _lib = home
    data = lag_step(stop=0.1, step=0.01, start=0.0)
    scen = write(work, {"title": "Lag under a unit step", **data}, "titled.toml")
    assert plot_title(run_scenario(scen)) == "Lag under a unit step"
    assert plot_title(run_scenario(write(work, data, "untitled.toml"))) == "untitled.toml"


@pytest.mark.parametrize("t_fail", [0.0, 0.5])
def test_a_run_that_fails_on_nan_writes_its_plot(home, capsys, t_fail):
    work, _lib = home
    data = scenario({"bad": {"fmu": "fault", "parameters": {"t_fail": t_fail, "mode": 2}, "inputs": {"u": 1.0}}},
                    stop=1.0, step=0.1, start=0.0)
    scen = write(work, data, "nan.toml")
    out = work / "nan"
    assert main(["run", str(scen), "--out", str(out), "-q"]) == 1
    cap = capsys.readouterr()
    assert "output is nan (NaN/Inf)" in cap.err and "Traceback" not in cap.err
    assert f"plot:    {out / 'nan.png'}" in cap.out
    assert (out / "nan.png").stat().st_size > 0
    # --no-plot: no earlier run's plot is left beside these results.
    assert main(["run", str(scen), "--out", str(out), "-q", "--no-plot"]) == 1
    assert not (out / "nan.png").exists()


def test_a_new_users_session_in_a_subprocess(home):
    """The whole session as a shell runs it (the supervised `python -m orchestration`): a team
    library on MARINE_FMU_PATH, a scenario naming its FMU relatively, results beside it."""
    import os
    import subprocess
    import sys

    work, lib = home
    scen = write(work, lag_step(stop=0.5, step=0.01, start=0.0, fmu="teamlag.fmu"), "session.toml")
    env = dict(os.environ, **{ENV: str(lib)})
    run = [sys.executable, "-m", "orchestration"]
    check = subprocess.run(run + ["check", scen.name], cwd=work, env=env, capture_output=True, text=True, timeout=120)
    assert check.returncode == 0, check.stderr
    assert f"plant: {lib / 'teamlag.fmu'} ({ENV})" in check.stdout
    done = subprocess.run(run + ["run", scen.name, "-q"], cwd=work, env=env, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    out = work / "results" / "session"
    assert f"results: {out / 'session.csv'}" in done.stdout and (out / "session.png").is_file()
    cols, data = read_csv(out / "session.csv")
    np.testing.assert_allclose(data[:, cols.index("plant.y")], _lag_response(data[:, 0]), rtol=0, atol=EXACT)
