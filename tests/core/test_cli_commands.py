"""The small commands a newcomer tries first: `list`, `info` and the seed reports, given good and bad input."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

from orchestration.cli import cmd_export_osp, cmd_export_ssp, main, make_parser

PROJECT = Path(__file__).resolve().parents[2]


def test_list_gives_every_shipped_scenario_with_its_title(capsys, monkeypatch):
    """Also where the standard library has no tomllib (Python 3.10 reads TOML with tomli)."""
    monkeypatch.setitem(sys.modules, "tomllib", None)     # `import tomllib` now fails, as on 3.10
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "  scenarios/demo/lag_loop.toml  - P control of a first-order lag with actuator saturation\n" in out
    shipped = sorted((PROJECT / "scenarios").rglob("*.toml"))
    assert all(f"  {p.relative_to(PROJECT)}  - " in out for p in shipped)


def test_info_of_an_unknown_name_suggests_the_built_fmus(capsys, fmus_built):
    assert main(["info", "lagg"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: no such FMU: lagg (did you mean lag? built: auv_compensator, "), err
    assert main(["info", "lag"]) == 0
    assert capsys.readouterr().out.startswith("lag.fmu: lag (FMI 2.0")


def test_info_of_a_missing_file_says_so(capsys, tmp_path):
    assert main(["info", str(tmp_path / "x.fmu")]) == 2
    assert capsys.readouterr().err == f"error: no such FMU file: {tmp_path / 'x.fmu'}\n"


@pytest.mark.parametrize("seed", ["auv", "helideck", "mpc"])
def test_a_report_given_bad_input_exits_2_with_the_message(tmp_path, capsys, monkeypatch, seed):
    """`python -m orchestration.reports.<seed>` as the CLI's commands: no traceback for an --out
    that is a file, nor for a scenario that does not check (here: as if the FMUs were not built)."""
    import importlib

    from orchestration.errors import ScenarioError

    report = importlib.import_module(f"orchestration.reports.{seed}")
    afile = tmp_path / "results.txt"
    afile.write_text("")
    assert report.main(["--out", str(afile)]) == 2
    assert capsys.readouterr().err == f"error: --out {afile}: expected a folder to write into, but it is an existing file\n"

    def not_built(*_args, **_kwargs):
        raise ScenarioError(["[components.plant]: FMU file fmus/x.fmu does not exist"], "case.toml")

    monkeypatch.setattr(report, "run_scenario", not_built)
    assert report.main(["--out", str(tmp_path / "out")]) == 2
    assert "error: case.toml: 1 problem:\n  - [components.plant]: FMU file" in capsys.readouterr().err


def test_bench_refuses_bad_options_before_running_anything(tmp_path, capsys, monkeypatch):
    from orchestration.bench import runner

    monkeypatch.setattr(runner, "all_cases", lambda: {"core": lambda repeat: pytest.fail("a case ran")})
    afile = tmp_path / "bench.txt"
    afile.write_text("")
    assert runner.main(["--only", "core", "cor", "--repeat", "0", "--out", str(afile)]) == 2
    assert capsys.readouterr().err == (
        "error: unknown case(s) ['cor']; available: core\n"
        "error: --repeat: expected a positive number of repeats, got 0\n"
        f"error: --out {afile}: expected a folder to write into, but it is an existing file\n")


def test_build_refuses_an_unknown_block_and_a_file_as_out_with_exit_2(tmp_path, capsys):
    """Named with the closest blocks, as check names them; never a SystemExit text from inside."""
    from orchestration.build import main as build_main

    for argv in (["--only", "lagg"], ["--fmi3", "lagg", "--out", str(tmp_path)]):
        assert build_main(argv) == 2
        assert capsys.readouterr().err.startswith("error: unknown block(s) lagg (did you mean lag?); available: ")
    afile = tmp_path / "fmus.txt"
    afile.write_text("")
    assert build_main(["--only", "lag", "--out", str(afile)]) == 2
    assert capsys.readouterr().err == f"error: --out {afile}: expected a folder to write into, but it is an existing file\n"


def test_an_mpc_case_that_fails_ends_the_report_with_exit_1_and_its_message(tmp_path, capsys, monkeypatch):
    from types import SimpleNamespace

    from orchestration.errors import SimulationError
    from orchestration.reports import mpc

    failed = SimpleNamespace(ok=False, error=SimulationError("plant", 12.5, "diverged", "theta"))
    monkeypatch.setattr(mpc, "run_scenario", lambda *args, **kwargs: failed)
    assert mpc.main(["--no-fmi", "--out", str(tmp_path)]) == 1
    assert capsys.readouterr().err == "error: plant.theta failed at t = 12.5 s: case_a.toml: diverged\n"


def test_make_check_checks_every_scenario_and_names_each_bad_one(tmp_path, fmus_built):
    """One bad scenario does not hide the next: every file is checked, the bad ones are listed, exit 2."""
    import subprocess

    good = '[simulation]\nstop = 1.0\nstep = 0.01\n[components.src]\nfmu = "constant"\n'
    (tmp_path / "a_bad.toml").write_text(good.replace('"constant"', '"nosuch_a"'), encoding="utf-8")
    (tmp_path / "b_good.toml").write_text(good, encoding="utf-8")
    (tmp_path / "c_bad.toml").write_text(good.replace("step = 0.01", "step = -1.0"), encoding="utf-8")
    done = subprocess.run(["make", "-s", "--no-print-directory", "-C", str(PROJECT), "check", f"SCENARIOS={tmp_path}"],
                          capture_output=True, text=True)
    assert done.returncode == 2, done
    assert "b_good.toml: OK" in done.stdout, done
    assert "unknown block 'nosuch_a'" in done.stderr and "expected a step > 0 s" in done.stderr, done
    assert f"make check: 2 of 3 files failed: {tmp_path}/a_bad.toml {tmp_path}/c_bad.toml\n" in done.stderr, done


def test_the_two_exports_to_other_formats_take_the_same_options():
    tail = ["s.toml", "out", "--set", "a.k=1", "--swap", "a=b.fmu", "--stop", "2.5"]
    ssp, osp = (vars(make_parser().parse_args([cmd] + tail)) for cmd in ("export-ssp", "export-osp"))
    assert (ssp.pop("func"), osp.pop("func")) == (cmd_export_ssp, cmd_export_osp)
    assert (ssp.pop("command"), osp.pop("command")) == ("export-ssp", "export-osp")
    assert ssp.pop("ssp_version") == "1.0"     # export-ssp's own option: the SSP version written
    assert ssp.pop("inline_parameters") is False     # export-ssp's own: FMU copies for tools without bindings
    assert ssp == osp == {"scenario": "s.toml", "out": "out", "set": ["a.k=1"], "swap": ["a=b.fmu"], "stop": 2.5}
