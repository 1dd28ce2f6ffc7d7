"""Bad input that gave a traceback (issue 29), and the inputs of the same kinds around it: each is
one clear line and exit 2 (or, for a sweep's own stored runs, a run done again).

* TOML nested deeper than the parser (or a check walking the data) can follow; ``--set`` too.
* SSP values and our annotations that are not numbers of their type; two components of one name.
* An OSP configuration named by a path relative to the working directory.
* A sweep resumed over a truncated stored table or a record that is not a record.
* A sweep pointed at a scheduler that accepts the connection and never answers.
* Exports that would write over their own inputs.
"""
from __future__ import annotations

import re
import socket
import threading
import time
import zipfile
from pathlib import Path

import pytest

from orchestration.cli import main
from orchestration.errors import EXIT_USAGE, ScenarioError
from orchestration.exchange.ssp_write import export_ssp
from orchestration.master.api import check_scenario
from orchestration.master.toml_read import MAX_NESTING

from tests.core.helpers import scenario, toml_text, write
from tests.exchange.test_ssp import OMS_SSD, ROOT_SSV, write_ssp

from .conftest import DEMO

PROJECT = Path(__file__).resolve().parents[2]


def _cli(argv: list[str], capsys) -> tuple[int, str]:
    code = main(argv)
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, err


# ----------------------------------------------------------------------------------------------
# TOML nested too deeply
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("depth, why", [
    (5000, "tables or arrays nested too deeply"),          # the parser's recursion runs out
    (MAX_NESTING + 8, f"tables or arrays nested more than {MAX_NESTING} levels deep"),   # parsed, then refused
])
def test_a_toml_nested_too_deeply_is_refused_in_one_line(tmp_path, capsys, depth, why):
    """Issue 29: a RecursionError."""
    deep = "[" * depth + "]" * depth
    scen = write(tmp_path, f"[simulation]\nstop = 1\nstep = 0.1\n[components.a]\nfmu = \"lag\"\nx = {deep}\n")
    code, err = _cli(["check", str(scen), "--no-fmi"], capsys)
    assert code == EXIT_USAGE and f"  - refused TOML: {why}" in err, err
    sweep = write(tmp_path, f"[sweep]\nscenario = \"scen.toml\"\n[parameters]\na.x = {deep}\n", "sweep.toml")
    for argv in (["check", str(sweep)], ["sweep", str(sweep), "--out", str(tmp_path / "o"), "-q"]):
        code, err = _cli(argv, capsys)
        assert code == EXIT_USAGE and f"  - refused TOML: {why}" in err, err


def test_a_scenario_as_deep_as_allowed_is_read(tmp_path):
    from orchestration.master.toml_read import loads_toml

    deep = "[" * (MAX_NESTING - 1) + "1" + "]" * (MAX_NESTING - 1)   # in a top-level table: MAX_NESTING levels
    assert loads_toml(f"x = {deep}\n")["x"]


def test_a_set_value_nested_too_deeply_is_refused(capsys):
    code, err = _cli(["check", str(DEMO), "--no-fmi", "--set", "plant.T=" + "[" * 3000 + "]" * 3000], capsys)
    assert code == EXIT_USAGE and err == "error: --set: brackets nested 3000 deep: expected at most 32\n"


# ----------------------------------------------------------------------------------------------
# SSP values and annotations
# ----------------------------------------------------------------------------------------------
@pytest.mark.fmu
@pytest.mark.parametrize("in_ssv, old, new, match", [
    (True, 'name="plant.T"><ssv:Real value="0.5"', 'name="plant.T"><ssv:Real value="fast"',
     r"system 'root': parameter 'plant\.T': ssv:Real value: expected a number, got 'fast'$"),
    (False, '<ssv:Real value="4"/>', '<ssv:Real value="fast"/>',
     r"component 'ctrl': parameter 'k': ssv:Real value: expected a number, got 'fast'$"),
    (True, 'name="ref.y0"><ssv:Real value="0"/>', 'name="ref.y0"><ssv:Integer value="1.5"/>',
     r"parameter 'ref\.y0': ssv:Integer value: expected an integer, got '1\.5'$"),
    (True, 'name="ref.y0"><ssv:Real value="0"/>', 'name="ref.y0"><ssv:Boolean value="yes"/>',
     r"parameter 'ref\.y0': ssv:Boolean value: expected true, false, 1 or 0, got 'yes'$"),
    (False, 'stepSize="0.001000"', 'stepSize="fast"',     # another tool's step: not guessed from the FMUs instead
     r"annotation 'org\.openmodelica': FixedStepMaster stepSize: expected a number, got 'fast'$"),
    (True, 'name="ref.y0"><ssv:Real value="0"/></ssv:Parameter>', 'name="ref.y0"/>',
     r"parameter 'ref\.y0': no value \(expected an ssv:Real, Integer, Boolean, String or Enumeration element\)$"),
])
def test_an_ssp_value_not_of_its_type_is_named(fmus_built, tmp_path, in_ssv, old, new, match):
    """Issue 29: an SSV Real value "fast" gave a ValueError (the SSD's schema does not see an .ssv)."""
    text = ROOT_SSV if in_ssv else OMS_SSD
    assert old in text
    ssd, ssv = (OMS_SSD, ROOT_SSV.replace(old, new)) if in_ssv else (OMS_SSD.replace(old, new), ROOT_SSV)
    ssp = write_ssp(tmp_path / "bad.ssp", ssd, fmus_built, {"resources/root.ssv": ssv})
    with pytest.raises(ScenarioError) as info:
        check_scenario(ssp)
    assert len(info.value.problems) == 1 and re.search(match, info.value.problems[0]), info.value


@pytest.mark.fmu
def test_two_ssp_components_of_one_name_are_named_once(fmus_built, tmp_path, capsys):
    """Issue 29: the second replaced the first, and its connections were reported as going to an
    "unknown component"."""
    ssd = OMS_SSD.replace('<ssd:Component name="sat"', '<ssd:Component name="plant"')
    ssp = write_ssp(tmp_path / "dup.ssp", ssd, fmus_built, {"resources/root.ssv": ROOT_SSV})
    code, err = _cli(["check", str(ssp)], capsys)
    assert code == EXIT_USAGE
    assert err == (f"error: {ssp}: 1 problem:\n  - dup.ssp: 2 elements of system 'root' are named 'plant': expected "
                   f"unique names (connections and parameter values name components by them)\n")


def _annotated_ssp(tmp_path: Path) -> Path:
    """An export with every annotation of ours: step, output interval, a step multiple, a delay."""
    data = scenario({"src": {"fmu": "step", "parameters": {"t_step": 0.1}}, "s": "sum",
                     "plant": {"fmu": "lag", "step_multiple": 2}},
                    [("src.y", "s.u1"), ("plant.y", "s.u2", {"delay": 1, "initial": 0.25}), ("s.y", "plant.u")],
                    stop=1.0, step=0.01, output={"variables": ["plant.y"], "interval": 5})
    with pytest.warns(UserWarning):
        return export_ssp(write(tmp_path, data), tmp_path / "annotated.ssp")


@pytest.mark.fmu
@pytest.mark.parametrize("old, new, match", [
    ('step="0.01"', 'step="fast"', r"annotation mf:Simulation step: expected a number, got 'fast'"),
    ('outputInterval="5"', 'outputInterval="five"',
     r"annotation mf:Simulation outputInterval: expected an integer, got 'five'"),
    ('stepMultiple="2"', 'stepMultiple="2.5"',
     r"component 'plant': annotation mf:Component stepMultiple: expected an integer, got '2\.5'"),
    ('delay="1"', 'delay="one"', r"connection plant\.y -> s\.u2: annotation mf:Connection delay: expected an "
                                 r"integer, got 'one'"),
    ('initial="0.25"', 'initial="low"', r"annotation mf:Connection initial: expected a number, got 'low'"),
])
def test_an_annotation_of_ours_that_is_not_a_number_is_named(fmus_built, tmp_path, old, new, match):
    src = _annotated_ssp(tmp_path)
    with zipfile.ZipFile(src) as z:
        files = {n: z.read(n) for n in z.namelist()}
    ssd = files["SystemStructure.ssd"].decode()
    assert old in ssd
    files["SystemStructure.ssd"] = ssd.replace(old, new).encode()
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(bad, "w") as z:
        for n, b in files.items():
            z.writestr(n, b)
    with pytest.raises(ValueError, match=match):
        check_scenario(bad)


# ----------------------------------------------------------------------------------------------
# an OSP configuration by a relative path
# ----------------------------------------------------------------------------------------------
@pytest.mark.fmu
def test_an_osp_configuration_by_a_relative_path_finds_its_fmus(fmus_built, tmp_path, monkeypatch, capsys):
    """Issue 29: ``check osp/OspSystemStructure.xml`` looked for osp/osp/step.fmu."""
    assert main(["export-osp", str(DEMO), str(tmp_path / "osp")]) == 0
    capsys.readouterr()
    monkeypatch.chdir(tmp_path)
    code, _ = _cli(["check", "osp/OspSystemStructure.xml"], capsys)
    assert code == 0
    code, _ = _cli(["run", "osp/OspSystemStructure.xml", "--out", "res", "-q", "--no-plot", "--stop", "0.1"], capsys)
    assert code == 0 and (tmp_path / "res" / "OspSystemStructure.csv").is_file()


# ----------------------------------------------------------------------------------------------
# exports over their inputs
# ----------------------------------------------------------------------------------------------
@pytest.mark.fmu
def test_no_export_writes_over_what_it_reads(fmus_built, tmp_path, capsys):
    """Issue 29: export-fmu OUT equal to a member FMU overwrote it, so did --write-scenario."""
    member = tmp_path / "plant.fmu"
    member.write_bytes((fmus_built / "lag.fmu").read_bytes())
    data = scenario({"src": {"fmu": "step", "parameters": {"t_step": 0.1}}, "plant": {"fmu": "plant.fmu"}},
                    [("src.y", "plant.u")], stop=0.1, step=0.01)
    scen = write(tmp_path, data)
    before = {p: p.read_bytes() for p in (member, scen)}
    cases = [
        (["export-fmu", str(scen), str(member), "--components", "plant"],
         f"export-fmu {member}: it is the FMU of component plant {member}, which the command reads"),
        (["export-fmu", str(scen), str(tmp_path / "sub.fmu"), "--components", "plant", "--write-scenario", str(scen)],
         f"--write-scenario {scen}: it is the scenario {scen}, which the command reads"),
        (["export-fmu", str(scen), str(tmp_path / "sub.fmu"), "--components", "plant", "--write-scenario",
          str(tmp_path / "sub.fmu")], "it is the FMU file the export writes"),
        (["export-ssp", str(scen), str(tmp_path / "x.ssp")], None),
        (["export-ssp", str(tmp_path / "x.ssp"), str(tmp_path / "x.ssp")],
         f"export-ssp {tmp_path / 'x.ssp'}: it is the scenario {tmp_path / 'x.ssp'}, which the command reads"),
        (["export-osp", str(scen), str(tmp_path / "osp")], None),
        (["export-osp", str(tmp_path / "osp" / "OspSystemStructure.xml"), str(tmp_path / "osp")],
         f"the export writes {tmp_path / 'osp' / 'OspSystemStructure.xml'}: it is the scenario"),
    ]
    for argv, match in cases:
        code, err = _cli(argv, capsys)
        if match is None:
            assert code == 0, err
            continue
        assert code == EXIT_USAGE and match in err, (argv, err)
    assert all(p.read_bytes() == b for p, b in before.items())
    assert not (tmp_path / "sub.fmu").exists()


# ----------------------------------------------------------------------------------------------
# sweeps: stored runs that cannot be read, a scheduler that never answers
# ----------------------------------------------------------------------------------------------
SWEEP = """
[sweep]
scenario = "loop.toml"
[parameters]
plant.K = {{ values = [1.0, 2.0] }}
[metrics]
{metrics}
"""


@pytest.mark.fmu
def test_a_resumed_sweep_runs_again_what_it_cannot_read_back(fmus_built, tmp_path, capsys):
    """Issue 29: a truncated NPZ gave BadZipFile, a record ``[]`` an AttributeError."""
    from orchestration.sweep import run_sweep

    (tmp_path / "loop.toml").write_text(toml_text(scenario(
        {"src": {"fmu": "step", "parameters": {"t_step": 0.1}}, "plant": {"fmu": "lag"}}, [("src.y", "plant.u")],
        stop=0.3, step=0.01)), encoding="utf-8")
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP.format(metrics='y = { fn = "final", signal = "plant.y" }'), encoding="utf-8")
    out = tmp_path / "out"
    first = run_sweep(path, workers=1, out_dir=out, progress=False, plots=False)
    assert first.ok and first.executed == [0, 1]
    npz = out / first.records[0]["result"]
    npz.write_bytes(npz.read_bytes()[:100])                       # truncated
    (out / "runs" / f"{first.records[1]['key']}.json").write_text("[]\n", encoding="utf-8")
    # a new metric: run 0's table is read back to re-evaluate it; run 1 has no record
    path.write_text(SWEEP.format(metrics='y = { fn = "final", signal = "plant.y" }\n'
                                         'p = { fn = "max", signal = "plant.y" }'), encoding="utf-8")
    code = main(["sweep", str(path), "--workers", "1", "--out", str(out), "-q", "--no-plot"])
    assert code == 0 and "Traceback" not in capsys.readouterr().err
    again = run_sweep(path, workers=1, out_dir=out, progress=False, plots=False)
    assert again.ok and again.executed == [] and set(again.records[0]["metrics"]) == {"y", "p"}


@pytest.fixture
def silent_server():
    """A TCP server on 127.0.0.1 that accepts every connection and never says a word."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    held: list[socket.socket] = []
    stop = threading.Event()

    def serve() -> None:
        srv.settimeout(0.1)
        while not stop.is_set():
            try:
                held.append(srv.accept()[0])
            except OSError:
                pass

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    try:
        yield f"tcp://127.0.0.1:{srv.getsockname()[1]}"
    finally:
        stop.set()
        t.join()
        for c in held:
            c.close()
        srv.close()


@pytest.mark.fmu
def test_a_scheduler_that_accepts_and_never_answers_is_refused_within_its_bound(fmus_built, tmp_path, capsys,
                                                                               silent_server, monkeypatch):
    """Issue 29: the sweep hung until the peer closed the connection."""
    pytest.importorskip("dask.distributed")
    from orchestration.sweep import dispatch

    monkeypatch.setattr(dispatch, "ANSWER_S", 1.0)
    (tmp_path / "loop.toml").write_text(toml_text(scenario(
        {"src": {"fmu": "step"}, "plant": {"fmu": "lag"}}, [("src.y", "plant.u")], stop=0.1, step=0.01)),
        encoding="utf-8")
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP.format(metrics=""), encoding="utf-8")
    t0 = time.monotonic()
    code, err = _cli(["sweep", str(path), "--scheduler", silent_server, "--out", str(tmp_path / "o"), "-q"], capsys)
    assert time.monotonic() - t0 < 30
    assert code == EXIT_USAGE and err == (f"error: --scheduler {silent_server}: it accepted the connection but sent "
                                          f"nothing within 1 s: expected a Dask scheduler (which begins its "
                                          f"handshake at once)\n"), err


@pytest.mark.fmu
def test_the_catalogue_is_never_written_over_an_fmu_it_reads(fmus_built, tmp_path, capsys):
    from orchestration.exchange.catalogue import main as catalogue

    fmu = tmp_path / "lag.fmu"
    fmu.write_bytes((fmus_built / "lag.fmu").read_bytes())
    before = fmu.read_bytes()
    assert catalogue(["--fmus", str(tmp_path), "--write", str(fmu)]) == EXIT_USAGE
    assert f"--write {fmu}: it is the FMU {fmu}, which the command reads" in capsys.readouterr().err
    assert fmu.read_bytes() == before
    assert catalogue(["--fmus", str(tmp_path), "--write", str(tmp_path / "README.md")]) == 0
    assert (tmp_path / "README.md").read_text(encoding="utf-8").startswith("# FMU interface catalogue")


def test_a_sweep_folder_whose_file_names_are_taken_is_refused_before_anything_runs(tmp_path, capsys):
    (tmp_path / "loop.toml").write_text(toml_text(scenario(
        {"src": {"fmu": "step"}, "plant": {"fmu": "lag"}}, [("src.y", "plant.u")], stop=0.1, step=0.01)),
        encoding="utf-8")
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP.format(metrics="").replace("[sweep]", "[sweep]\nno_fmi = true"), encoding="utf-8")
    out = tmp_path / "o"
    (out / "index.csv").mkdir(parents=True)
    (out / "runs").write_text("", encoding="utf-8")
    code, err = _cli(["sweep", str(path), "--out", str(out), "--workers", "1", "-q"], capsys)
    assert code == EXIT_USAGE
    assert (f"--out {out}: index.csv is a folder there, where the sweep writes a file of that name; "
            f"--out {out}: runs is a file there, where the sweep keeps a folder of that name") in err, err
