"""`check`: every validation rule, each with its message; all problems reported at once."""
from __future__ import annotations

import re

import pytest

from orchestration import ScenarioError, check_scenario
from orchestration.cli import main

from .helpers import scenario, toml_text, write


def good() -> dict:
    """A constant into a lag: the valid scenario every case below edits."""
    return scenario({"src": {"fmu": "constant", "parameters": {"value": 1.0}}, "plant": "lag"},
                    [("src.y", "plant.u")], stop=1.0, step=0.01, start=0.0)


def check(tmp_path, content):
    return check_scenario(write(tmp_path, content), no_fmi=True)


def problems(tmp_path, content) -> str:
    with pytest.raises(ScenarioError) as info:
        check(tmp_path, content)
    return str(info.value)


def test_good_scenario_passes(tmp_path):
    st = check(tmp_path, good())
    assert [c.name for c in st.components] == ["src", "plant"]


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match="no such scenario file"):
        check_scenario(tmp_path / "nope.toml")


def test_broken_toml(tmp_path):
    assert "broken TOML" in problems(tmp_path, "[simulation\nstop = 1")


def test_unknown_block_lists_available(tmp_path):
    d = good()
    d["components"]["plant"]["fmu"] = "lagg"
    msg = problems(tmp_path, d)
    assert "unknown block 'lagg' (did you mean lag?)" in msg and "available blocks:" in msg and "saturation_3" in msg


def test_unknown_component_in_connection_lists_components(tmp_path):
    d = good()
    d["connections"][0]["from"] = "srx.y"
    assert "unknown component 'srx' (did you mean 'src'?); components: src, plant" in problems(tmp_path, d)


def test_unknown_variable_lists_the_components_ports(tmp_path):
    d = good()
    d["connections"][0]["to"] = "plant.v"
    msg = problems(tmp_path, d)
    assert "plant has no variable 'v'" in msg and "its inputs: u" in msg


@pytest.mark.parametrize("source,expected", [
    ("src.yy", "connection src.yy -> plant.u: src has no variable 'yy' (did you mean 'y'?); its outputs: y"),
    ("srx.y", "connection srx.y -> plant.u: unknown component 'srx' (did you mean 'src'?); components: src, plant"),
    ("plant.u", "connection plant.u -> plant.u: plant.u is an input and cannot be a connection source"),
    ("src.y[2]", "connection src.y[2] -> plant.u: src has no variable 'y[2]'; its outputs: y"),
])
def test_a_bad_connection_source_is_one_problem(tmp_path, source, expected):
    """The root cause only: its destination is not also reported as "not connected"."""
    d = good()
    d["connections"][0]["from"] = source
    with pytest.raises(ScenarioError) as info:
        check(tmp_path, d)
    assert len(info.value.problems) == 1, info.value.problems
    assert info.value.problems[0].startswith(expected), info.value.problems[0]


def test_input_used_as_source(tmp_path):
    d = good()
    d["connections"].append({"from": "plant.u", "to": "plant.u"})
    msg = problems(tmp_path, d)
    assert "plant.u is an input and cannot be a connection source (expected an output); its outputs: y" in msg


def test_input_driven_twice(tmp_path):
    d = scenario({"src": {"fmu": "constant", "parameters": {"value": 1.0}}, "src2": "constant", "plant": "lag"},
                 [("src.y", "plant.u"), ("src2.y", "plant.u")])
    assert "plant.u is driven twice: by src.y and by src2.y" in problems(tmp_path, d)


def test_unit_mismatch(tmp_path):
    # The generic blocks leave units unspecified, so the rule is checked on two declared units.
    from orchestration.fmi.describe import Interface, Variable
    from orchestration.master.scenario import Component, Connection, Scenario
    from orchestration.master.structure import resolve
    from pathlib import Path

    a = Interface("a", "python", "a")
    a.variables["y"] = Variable("y", 0, "output", "continuous", "Real", "m")
    a.output_deps["y"] = ()
    b = Interface("b", "python", "b")
    b.variables["u"] = Variable("u", 0, "input", "continuous", "Real", "rad")
    scen = Scenario(Path("x.toml"), 0.0, 1.0, 0.1, "gauss-seidel",
                    {"a": Component("a", "a", None, None), "b": Component("b", "b", None, None)},
                    [Connection("a.y", "b.u")], None, 1)
    probs: list[str] = []
    resolve(scen, {"a": a, "b": b}, True, probs)
    assert probs[0] == "connection a.y -> b.u: unit mismatch a.y [m] -> b.u [rad]"
    # An empty unit is "unspecified" and matches anything (OMSimulator #1428 reported a false mismatch).
    b.variables["u"].unit = ""
    probs = []
    resolve(scen, {"a": a, "b": b}, True, probs)
    assert probs == []


def test_unconnected_input_is_an_error_unless_set(tmp_path):
    d = good()
    del d["connections"]
    assert "plant: input u is not connected; connect it or set a value in [components.plant.inputs]" in problems(tmp_path, d)
    d["components"]["plant"]["inputs"] = {"u": 2.0}
    check(tmp_path, d)


@pytest.mark.parametrize("key,value,expected", [
    ("stop", -1.0, "expected stop > start"),
    ("stop", float("nan"), "expected a finite number of seconds"),
    ("step", 0.0, "expected a step > 0 s"),
    ("step", float("inf"), "expected a finite number of seconds"),
    ("step", 0.3, "not a whole number of steps"),
])
def test_bad_times(tmp_path, key, value, expected):
    d = good()
    d["simulation"][key] = value
    assert expected in problems(tmp_path, d)


@pytest.mark.parametrize("value", [0, 1.5, -2, "two"])
def test_step_multiple_must_be_a_positive_integer(tmp_path, value):
    d = good()
    d["components"]["plant"]["step_multiple"] = value
    assert "step_multiple: expected a positive integer" in problems(tmp_path, d)


def test_duplicate_component_names_are_refused(tmp_path):
    text = toml_text(good()) + '\n[components.plant]\nfmu = "lag"\n'
    assert "broken TOML" in problems(tmp_path, text)


def test_an_absolute_path_outside_the_project_is_taken_as_it_is(tmp_path):
    """A team library's absolute path is the user's choice (issue 27): it is not refused for
    being outside the project, only reported when there is no file there."""
    d = good()
    d["components"]["plant"]["fmu"] = "/etc/passwd.fmu"
    with pytest.raises(ScenarioError) as info:
        check_scenario(write(tmp_path, d))
    assert info.value.problems == ["[components.plant]: FMU file /etc/passwd.fmu does not exist"]


def test_unknown_keys_and_parameters_with_suggestions(tmp_path):
    d = good()
    d["simulation"]["stpo"] = 3
    d["components"]["plant"]["parameters"] = {"TT": 1.0}
    msg = problems(tmp_path, d)
    assert "[simulation]: unknown key 'stpo' (did you mean 'stop'?)" in msg
    assert "plant has no parameter 'TT' (did you mean 'T'?); available: T, K, x0" in msg


def test_all_problems_are_reported_at_once(tmp_path):
    d = good()
    d["simulation"]["step"] = -1
    d["connections"][0]["to"] = "plant.w"
    d["components"]["extra"] = {"fmu": "nosuch"}
    msg = problems(tmp_path, d)
    assert "expected a step > 0 s" in msg and "unknown block 'nosuch'" in msg


@pytest.mark.parametrize("edit", ["typo", "no_step", "no_table"])
def test_a_simulation_table_without_stop_or_step_still_checks_the_rest(tmp_path, edit):
    """Without a usable stop or step nothing can run, but the components, connections and
    outputs are still checked: one `check` lists every problem of the file."""
    d = good()
    if edit == "typo":
        d["simulation"]["stpo"] = d["simulation"].pop("stop")
    elif edit == "no_step":
        del d["simulation"]["step"]
    else:
        del d["simulation"]
    d["components"]["plant"]["parameters"] = {"TT": 1.0}
    d["connections"].append({"from": "srcc.y", "to": "plant.u"})
    d["output"] = {"variables": ["plant.yy"]}
    msg = problems(tmp_path, d)
    assert re.search(r"\[simulation\]: missing '(stop|step)'", msg), msg
    assert "plant has no parameter 'TT' (did you mean 'T'?)" in msg
    assert "unknown component 'srcc' (did you mean 'src'?)" in msg
    assert "[output].variables: plant has no variable 'yy' (did you mean 'y'?); its outputs: y" in msg


def test_algebraic_loop_is_named_and_a_delay_breaks_it(tmp_path):
    d = scenario({"a": "gain", "b": {"fmu": "sum", "inputs": {"u2": 1.0}}},
                 [("a.y", "b.u1"), ("b.y", "a.u")], stop=1.0, step=0.1)
    assert check(tmp_path, d).loops is not None      # solved by default (issue 25)
    d["simulation"]["algebraic_loops"] = "refuse"
    msg = problems(tmp_path, d)
    assert "algebraic loop through a, b" in msg and "delay = 1" in msg
    d["connections"][1].update(delay=1, initial=0.0)
    assert check(tmp_path, d).loops is None


def test_plant_controller_pair_is_not_a_false_loop(tmp_path):
    # lag (state-only output) <-> gain (feedthrough): a per-FMU graph would call this a loop.
    d = scenario({"plant": "lag", "ctrl": "gain"}, [("plant.y", "ctrl.u"), ("ctrl.y", "plant.u")], stop=1.0, step=0.1)
    st = check(tmp_path, d)
    assert st.phase_a[0][0] == 0  # the plant's output is got first


def test_cli_check_exit_codes(tmp_path, capsys):
    good_path = write(tmp_path, good(), "good.toml")
    d = good()
    d["connections"][0]["to"] = "plant.v"
    bad = write(tmp_path, d, "bad.toml")
    assert main(["check", str(good_path), "--no-fmi"]) == 0
    assert main(["check", str(bad), "--no-fmi"]) == 2
    err = capsys.readouterr().err
    assert "plant has no variable 'v'" in err and "Traceback" not in err
    assert main(["check", str(tmp_path / "missing.toml")]) == 2
    assert main(["frobnicate"]) == 2


def test_plot_entries_must_be_recorded_outputs(tmp_path):
    d = good()
    d["output"] = {"variables": ["plant.y"], "plot": ["plant.y", "src.y"]}
    assert "[output].plot: 'src.y' is not a recorded output; recorded: plant.y" in problems(tmp_path, d)
    d["output"] = {"plot": ["plant.y", "src.y"]}
    check(tmp_path, d)


def test_unconnected_vector_input_is_named_by_its_port(tmp_path):
    d = scenario({"sat": "saturation_3", "src": "constant"}, [("src.y", "sat.u[2]")], stop=1.0, step=0.1)
    assert "sat: inputs u[1], u[3] are not connected" in problems(tmp_path, d)
    del d["connections"]
    assert "sat: input u is not connected" in problems(tmp_path, d)


# -- bad input never gives a traceback (issue 15) ---------------------------------------------------
def cli(argv: list[str], capsys) -> tuple[int, str]:
    """The CLI in-process: (exit code, stderr); a traceback would fail the test by itself."""
    code = main(argv)
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, err


@pytest.mark.parametrize("table,key,value,expected", [
    ("parameters", "T", "fast", r"^\[components\.plant\.parameters\]: T is Real, got 'fast'; expected a number$"),
    ("parameters", "T", {"a": 1}, r"^\[components\.plant\]\.parameters\.T: expected a number, a boolean, a text or a "
                                  r"list of numbers, got \{'a': 1\}$"),
    ("parameters", "T", 10**400, r"^\[components\.plant\]\.parameters\.T: expected a number, a boolean, a text or a "
                                 r"list of numbers, got 1000"),
    ("inputs", "u", "x", r"^\[components\.plant\.inputs\]: u is Real, got 'x'; expected a number$"),
])
def test_a_string_or_table_for_a_number_is_one_problem(tmp_path, table, key, value, expected):
    d = good()
    d["components"]["plant"][table] = {key: value}
    if table == "inputs":
        del d["connections"]
    with pytest.raises(ScenarioError) as info:
        check(tmp_path, d)
    assert len(info.value.problems) == 1, info.value.problems   # no follow-on "u is not connected"
    assert re.search(expected, info.value.problems[0]), info.value.problems[0]


def test_a_list_of_strings_for_a_vector_parameter_is_one_problem(tmp_path):
    d = good()
    d["components"]["sat"] = {"fmu": "saturation_3", "parameters": {"lower": ["a"]}, "inputs": {"u": 0.0}}
    with pytest.raises(ScenarioError, match=r"\[components\.sat\]\.parameters\.lower: expected a number, a boolean, "
                                            r"a text or a list of numbers, got \['a'\]") as info:
        check(tmp_path, d)
    assert len(info.value.problems) == 1


def test_a_string_for_a_delayed_connections_initial_value_is_one_problem(tmp_path):
    d = good()
    d["connections"][0].update(delay=1, initial="a")
    with pytest.raises(ScenarioError, match=r"connection #1 \(src\.y -> plant\.u\): initial expected a number or a "
                                            r"list of numbers, got 'a'") as info:
        check(tmp_path, d)
    assert len(info.value.problems) == 1


def test_a_non_number_given_through_the_api_is_a_problem(tmp_path):
    with pytest.raises(ScenarioError, match=r"\[components\.plant\.parameters\]: T is Real, got 'fast'; expected a number"):
        check_scenario(write(tmp_path, good()), no_fmi=True, overrides={"plant.T": "fast"})


@pytest.mark.parametrize("stop,step,expected", [
    (1e12, 0.001, "stop - start = 1e+12 s is 1e+15 steps of 0.001 s"),
    (1e300, 1e-300, "stop - start = 1e+300 s is inf steps of 1e-300 s"),   # the ratio overflows
])
def test_more_steps_than_the_limit_are_refused(tmp_path, capsys, stop, step, expected):
    d = good()
    d["simulation"].update(stop=stop, step=step)
    code, err = cli(["check", str(write(tmp_path, d)), "--no-fmi"], capsys)
    assert code == 2
    assert f"[simulation]: {expected}, more than the limit of 1e+09 base steps; expected a shorter run" in err, err


def test_a_record_larger_than_the_memory_available_is_refused(tmp_path, monkeypatch):
    from orchestration.master import checks

    monkeypatch.setattr(checks, "available_memory", lambda: 10_000)
    # time + src.y + plant.y = 3 columns x 101 rows x 8 bytes = 2424 bytes: fits
    check(tmp_path, good())
    d = good()
    d["simulation"]["stop"] = 10.0    # 3 x 1001 x 8 = 24024 bytes: does not
    with pytest.raises(ScenarioError, match=r"\[output\]: the record needs 3 columns x 1001 rows x 8 bytes = "
                                            r"2\.4e-05 GB, more than the 1e-05 GB of memory available"):
        check(tmp_path, d)
    d["output"] = {"interval": 10}
    check(tmp_path, d)


def test_memory_available_is_known_on_this_machine():
    from orchestration.master.checks import available_memory

    assert available_memory() > 1e6


@pytest.mark.parametrize("out,expected", [
    ("file", r"--out \S+: expected a folder to write into, but it is an existing file"),
    ("file/sub", r"--out \S+/sub: the results cannot be written there \(Not a directory\)"),
    ("/proc/marine-fmu", r"--out /proc/marine-fmu: the results cannot be written there"),
])
def test_run_out_that_cannot_be_written_is_refused_before_running(tmp_path, capsys, out, expected):
    (tmp_path / "file").write_text("x")
    target = out if out.startswith("/") else str(tmp_path / out)
    code, err = cli(["run", str(write(tmp_path, good())), "--no-fmi", "-q", "--no-plot", "--out", target], capsys)
    assert code == 2 and re.search(expected, err), err


@pytest.mark.parametrize("out,expected", [
    ("file/x.ssp", r"export-ssp \S+/file/x\.ssp: its folder \S+/file: expected a folder to write into, but it is "
                   r"an existing file"),
    ("folder.ssp", r"export-ssp \S+/folder\.ssp: expected the name of the \.ssp file to write, but it is a folder"),
    ("/proc/marine-fmu/x.ssp", r"export-ssp /proc/marine-fmu/x\.ssp: its folder /proc/marine-fmu: the results "
                               r"cannot be written there"),
])
def test_export_ssp_to_a_path_that_cannot_be_written_is_refused(tmp_path, capsys, out, expected):
    (tmp_path / "file").write_text("x")
    (tmp_path / "folder.ssp").mkdir()
    target = out if out.startswith("/") else str(tmp_path / out)
    code, err = cli(["export-ssp", str(write(tmp_path, good())), target], capsys)
    assert code == 2 and re.search(expected, err), err


def test_run_stop_off_the_step_grid_is_refused_as_in_the_file(tmp_path, capsys):
    scen = str(write(tmp_path, good()))
    code, err = cli(["run", scen, "--no-fmi", "-q", "--no-plot", "--out", str(tmp_path / "o"), "--stop", "0.5005"],
                    capsys)
    assert code == 2 and "--stop: stop - start = 0.5005 s is not a whole number of steps of 0.01 s" in err, err
    d = good()
    d["simulation"]["stop"] = 0.5005
    with pytest.raises(ScenarioError, match=r"\[simulation\]: stop - start = 0\.5005 s is not a whole number of steps"):
        check_scenario(write(tmp_path, d, "off_grid.toml"))
    code, _ = cli(["run", scen, "--no-fmi", "-q", "--no-plot", "--out", str(tmp_path / "o"), "--stop", "0.5"], capsys)
    assert code == 0


def test_check_stop_is_checked_as_run_checks_it(tmp_path, capsys):
    """`check --stop T` passes exactly what `run --stop T` accepts, and counts the steps to T."""
    scen = str(write(tmp_path, good()))
    code, err = cli(["check", scen, "--no-fmi", "--stop", "0.5005"], capsys)
    assert code == 2 and "--stop: stop - start = 0.5005 s is not a whole number of steps of 0.01 s" in err, err
    code, err = cli(["check", scen, "--no-fmi", "--stop", "-1"], capsys)
    assert code == 2 and "--stop: expected a time after start (0.0 s), got -1.0" in err, err
    assert main(["check", scen, "--no-fmi", "--stop", "0.5"]) == 0
    assert "50 steps of 0.01 s" in capsys.readouterr().out


@pytest.mark.parametrize("command", ["run", "check"])
@pytest.mark.parametrize("stop", ["2", "inf"])
def test_a_stop_after_the_files_is_refused_rather_than_cut_back(tmp_path, capsys, command, stop):
    scen = str(write(tmp_path, good()))
    extra = ["-q", "--no-plot", "--out", str(tmp_path / "o")] if command == "run" else []
    code, err = cli([command, scen, "--no-fmi", "--stop", stop, *extra], capsys)
    assert code == 2, err
    assert re.search(r"--stop: expected a time up to the scenario's stop \(1 s\), got (2|inf): --stop shortens a "
                     r"run; for a longer one raise \[simulation\]\.stop", err), err
    assert not (tmp_path / "o" / "scen.csv").exists() and not (tmp_path / "o" / "scen.csv.partial").exists()


def test_a_file_saved_with_a_byte_order_mark_reads_as_without(tmp_path, capsys):
    """Some Windows editors start UTF-8 files with a BOM; tomllib calls that line 1 broken."""
    scen = tmp_path / "bom.toml"
    scen.write_bytes(b"\xef\xbb\xbf" + write(tmp_path, good()).read_bytes())
    assert [c.name for c in check(tmp_path, scen.read_text(encoding="utf-8-sig")).components] == ["src", "plant"]
    assert [c.name for c in check_scenario(scen, no_fmi=True).components] == ["src", "plant"]
    sweep = tmp_path / "sweep.toml"
    sweep.write_bytes(b"\xef\xbb\xbf[sweep]\nscenario = \"bom.toml\"\nno_fmi = true\n"
                      b"[parameters]\nplant.T = { values = [0.5] }\n")
    code, err = cli(["check", str(sweep)], capsys)
    assert code == 0, err


def test_a_duplicate_key_is_named(tmp_path):
    text = toml_text(good()).replace("step = 0.01\n", "step = 0.01\nstop = 2.0\n")
    with pytest.raises(ScenarioError, match=r"broken TOML: Cannot overwrite a value .*: key 'simulation\.stop' is "
                                            r"set twice \(lines 3 and 5\)"):
        check(tmp_path, text)


def test_a_folder_given_as_the_scenario_is_called_a_folder(tmp_path):
    with pytest.raises(ScenarioError, match=r"is a folder, not a scenario file \(expected a \.toml, \.ssp, \.ssd or OspSystemStructure\.xml file\)"):
        check_scenario(tmp_path)


@pytest.mark.parametrize("ref", ["plant", "plant.", ".y", "plant y"])
def test_an_output_variable_without_a_component_is_one_problem(tmp_path, capsys, ref):
    d = good()
    d["output"] = {"variables": ["plant.y", ref]}
    code, err = cli(["check", str(write(tmp_path, d)), "--no-fmi"], capsys)
    assert code == 2, err
    assert err.endswith(f"1 problem:\n  - [output].variables: {ref!r} is not of the form 'component.variable'\n"), err


def test_a_folder_given_as_an_fmu_is_called_a_folder(tmp_path, capsys, fmus_built):
    """Not 'does not exist' (it does): `check`, `check --swap` and `info` say it is a folder."""
    (tmp_path / "lag.fmu").mkdir()
    d = good()
    d["components"]["plant"]["fmu"] = "lag.fmu"
    folder = r"lag\.fmu: a folder, not an FMU file \(expected a \.fmu zip archive\)"
    with pytest.raises(ScenarioError, match=r"\[components\.plant\]: " + folder):
        check_scenario(write(tmp_path, d))
    scen = str(write(tmp_path, good(), "good.toml"))
    code, err = cli(["info", str(tmp_path / "lag.fmu")], capsys)
    assert code == 2 and re.search("^error: " + folder, err), err
    assert main(["check", scen, "--swap", f"plant={tmp_path / 'lag.fmu'}"]) == 2
    assert re.search(r"--swap plant=.*: " + folder, capsys.readouterr().out)


def _zip_with_a_corrupt_member(path, member: str) -> None:
    import zipfile

    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", "<?xml version='1.0'?>\n<fmiModelDescription/>" + " " * 2000)
        z.writestr("resources/data.txt", "x" * 2000)
    with zipfile.ZipFile(path) as z:
        info = z.getinfo(member)
        start = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra)
    raw = bytearray(path.read_bytes())
    raw[start + info.compress_size // 2] ^= 0xFF      # inside the member's compressed data
    path.write_bytes(bytes(raw))


def test_a_corrupt_member_of_an_fmu_is_named(tmp_path):
    from orchestration.fmi.archive import ArchiveError, safe_extract

    _zip_with_a_corrupt_member(tmp_path / "bad.fmu", "modelDescription.xml")
    d = scenario({"x": {"fmu": "bad.fmu", "inputs": {"u": 0.0}}})
    with pytest.raises(ScenarioError, match=r"\[components\.x\]: bad\.fmu: the archive's member 'modelDescription\.xml'"
                                            r" is corrupt \(Bad CRC-32"):
        check_scenario(write(tmp_path, d))
    _zip_with_a_corrupt_member(tmp_path / "bad2.fmu", "resources/data.txt")
    with pytest.raises(ArchiveError, match=r"bad2\.fmu: the archive's member 'resources/data\.txt' is corrupt"):
        safe_extract(tmp_path / "bad2.fmu", tmp_path / "out")


def test_the_neighbour_of_an_unreadable_fmu_is_not_called_unconnected(tmp_path, fmus_built):
    (tmp_path / "junk.fmu").write_bytes(b"not a zip")
    d = scenario({"src": "junk.fmu", "sat": "saturation_3"}, [("src.y", "sat.u[1]"), ("src.y", "sat.u[2]")])
    with pytest.raises(ScenarioError) as info:
        check_scenario(write(tmp_path, d))
    assert info.value.problems == [
        "[components.src]: junk.fmu: not an FMU (not a zip archive)",
        "sat: inputs u[1], u[2] not checked: their source src could not be read (see above)",
        "sat: input u[3] is not connected; connect it or set a value in [components.sat.inputs]",
    ]


def test_our_blocks_parameters_are_checked_by_check(tmp_path, capsys, fmus_built):
    scen = str(write(tmp_path, good()))
    expected = ("[components.plant.parameters]: plant (lag): invalid parameters: T: expected a finite time constant "
                "> 0 s, got -1.0")
    for mode in ([], ["--no-fmi"]):
        code, err = cli(["check", scen, "--set", "plant.T=-1", *mode], capsys)
        assert code == 2 and expected in err, err
    d = good()
    d["components"]["plant"]["parameters"] = {"T": -0.5}
    with pytest.raises(ScenarioError, match=r"plant \(lag\): invalid parameters: T: expected a finite time constant "
                                            r"> 0 s, got -0\.5"):
        check_scenario(write(tmp_path, d))


def test_an_fmu_path_in_upper_case_is_a_path_not_a_block_name(tmp_path, capsys, monkeypatch, fmus_built):
    """``Lag.FMU`` (no folder in it) names a file in the scenario's folder, in a file and with --swap."""
    import shutil

    shutil.copyfile(fmus_built / "lag.fmu", tmp_path / "Lag.FMU")
    d = good()
    d["components"]["plant"]["fmu"] = "Lag.FMU"
    check_scenario(write(tmp_path, d))
    scen = str(write(tmp_path, good(), "good.toml"))
    monkeypatch.chdir(tmp_path)
    assert main(["check", scen, "--swap", "plant=Lag.FMU"]) == 0, capsys.readouterr()
    code, err = cli(["info", "Lag.FMU"], capsys)
    assert code == 0, err


def test_check_counts_one_connection_in_the_singular(tmp_path, capsys):
    code = main(["check", str(write(tmp_path, good())), "--no-fmi"])
    out = capsys.readouterr().out
    assert code == 0 and "OK (2 components, 1 connection, 100 steps of 0.01 s," in out, out


def test_check_refuses_a_block_fmu_built_from_other_code_without_running_it(tmp_path, fmus_built):
    """Its face would refuse at t = 0 (another BUILD_HASH); check reads the hash from the archive."""
    import zipfile

    with zipfile.ZipFile(fmus_built / "lag.fmu") as zin, zipfile.ZipFile(tmp_path / "lag.fmu", "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "resources/mfmu_lag.py":
                data = data.replace(b'BUILD_HASH = "', b'BUILD_HASH = "0000')
            zout.writestr(item, data)
    d = good()
    d["components"]["plant"]["fmu"] = "lag.fmu"
    with pytest.raises(ScenarioError, match=r"\[components\.plant\]: lag\.fmu was built from version 0000[0-9a-f]+ of "
                                            r"the code its block components\.[\w.]+ runs, but this checkout's "
                                            r"components package has version [0-9a-f]+: it would fail at t = 0"):
        check_scenario(write(tmp_path, d))
    d["components"]["plant"]["fmu"] = str(fmus_built / "lag.fmu")
    check_scenario(write(tmp_path, d))      # the FMU as built passes
