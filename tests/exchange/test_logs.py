"""FMU log messages (issue 29): received in C, bounded, printed by level, narrowed by category.

The FMUs are C stand-ins (``tests/exchange/cfmu.py``): a lag that logs one OK message per doStep
while logging is on, whatever the categories (``build_chatty_lag``), optionally reporting, as a
Warning, the categories fmi2SetDebugLogging gave it; and the Reference FMU ``Resource`` (FMI 2.0
and 3.0) without its resource file, which fails to instantiate with an Error message. Each test
runs with the C sink (``orchestration/fmi/_fmilog.c``) and, where it says so, with the Python one
that replaces it where the C module was not compiled.
"""
from __future__ import annotations

import ctypes
import json
import platform
import shutil
import sys
import tracemalloc
import zipfile
from pathlib import Path

import pytest

from orchestration import run_scenario
from orchestration.errors import UsageError
from orchestration.fmi import logs

from tests.core.helpers import scenario, write

from .cfmu import build_chatty_lag, build_lag

pytestmark = pytest.mark.fmu

REFMUS = Path(__file__).resolve().parents[1] / "data" / "refmus"
NARROWED = "logStatusWarning,logStatusError,logStatusFatal,logSolverTrouble"
REPORT = f"fmi2SetDebugLogging(loggingOn = 1, 4 categories: {NARROWED})"

RECEIVERS = ["c", "python"]


@pytest.fixture(params=RECEIVERS)
def receiver(request, monkeypatch):
    """Each test twice: with the C sink (skipped where it was not compiled) and with the Python one."""
    if request.param == "c":
        if logs.c_module() is None:
            pytest.skip("the C module orchestration.fmi._fmilog was not compiled")
    else:
        monkeypatch.setattr(logs, "_fmilog", None)
    return request.param


@pytest.fixture(scope="module")
def chatty_dir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("chatty")
    build_chatty_lag(d, "lag_chatty")
    build_chatty_lag(d, "lag_report", report_categories=True)
    build_chatty_lag(d, "lag_report_nocat", categories=False, report_categories=True)
    build_lag(d, "lag_quiet")
    return d


def _plant(tmp_path: Path, chatty_dir: Path, fmu: str, steps: int, name: str = "", **params) -> Path:
    shutil.copy(chatty_dir / f"{fmu}.fmu", tmp_path / f"{fmu}.fmu")
    comp = {"fmu": f"{fmu}.fmu", "inputs": {"u": 1.0}}
    if params:
        comp["parameters"] = params
    return write(tmp_path, scenario({"plant": comp}, stop=steps * 0.001, step=0.001,
                                    output={"variables": ["plant.y"], "interval": 1000}), f"{name or fmu}.toml")


def _stderr_lines(capsys, prefix: str = "plant: ") -> list[str]:
    return [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith(prefix)]


# -- the ring is bounded, the counts are right ---------------------------------------------------

def test_a_chatty_fmu_keeps_the_last_100_messages_and_counts_every_one(receiver, tmp_path, chatty_dir, capsys):
    r = run_scenario(_plant(tmp_path, chatty_dir, "lag_chatty", 5000))
    assert r.ok, r.error
    plant = r.log["components"]["plant"]
    assert plant["counts"] == {"OK": 5000}
    assert len(plant["messages"]) == logs.RING == 100
    # the FMU's format and arguments ("doStep from t = %g to t = %g"), formatted by the importer
    assert plant["messages"][-1] == {"status": "OK", "category": "logEvents", "message": "doStep from t = 4.999 to t = 5"}
    assert plant["messages"][0]["message"] == "doStep from t = 4.9 to t = 4.901"
    assert r.log["receiver"] == receiver
    assert _stderr_lines(capsys) == []        # --log warning (the default) prints no OK message


def test_the_memory_a_chatty_run_takes_does_not_grow_with_its_length(receiver, tmp_path, chatty_dir):
    # Every Python allocation is traced: the old list of messages grew by ~0.3 kB per step.
    short = _plant(tmp_path, chatty_dir, "lag_chatty", 2_000, "short")
    long = _plant(tmp_path, chatty_dir, "lag_chatty", 40_000, "long")
    run_scenario(short)                        # warm: FMU extracted and its wrapper pooled
    peaks = []
    for scen in (short, long):
        tracemalloc.start()
        r = run_scenario(scen)
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
        assert r.ok, r.error
        assert len(r.log["components"]["plant"]["messages"]) == 100
    assert r.log["components"]["plant"]["counts"] == {"OK": 40_000}
    assert peaks[1] < peaks[0] + 200_000, peaks          # 38 000 more messages: not 11 MB more


# -- what reaches Python, the console and run.json ------------------------------------------------

def test_warnings_and_errors_reach_the_console_and_run_json(receiver, tmp_path, chatty_dir, capsys):
    # T = -1: fmi2ExitInitializationMode fails with an Error message (after the Warning the
    # categories report gives at fmi2SetDebugLogging)
    out = tmp_path / "out"
    r = run_scenario(_plant(tmp_path, chatty_dir, "lag_report", 100, T=-1.0), out_dir=out)
    assert not r.ok
    assert r.error.message == "T: expected a finite time constant > 0 s, got -1"
    assert _stderr_lines(capsys) == [f"plant: Warning [logStatusWarning]: {REPORT}",
                                     "plant: Error [logStatusError]: T: expected a finite time constant > 0 s, got -1"]
    info = json.loads((out / "run.json").read_text())
    assert info["log"]["level"] == "warning"
    assert info["log"]["components"]["plant"] == {
        "counts": {"Warning": 1, "Error": 1},
        "messages": [{"status": "Warning", "category": "logStatusWarning", "message": REPORT},
                     {"status": "Error", "category": "logStatusError",
                      "message": "T: expected a finite time constant > 0 s, got -1"}]}


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_an_instantiation_error_of_a_reference_fmu_reaches_run_json(receiver, version, tmp_path, capsys):
    # The Reference FMU Resource without its resource file: instantiate logs an Error and fails.
    with zipfile.ZipFile(REFMUS / version / "Resource.fmu") as src, \
            zipfile.ZipFile(tmp_path / "Resource.fmu", "w") as dst:
        for item in src.infolist():
            if not item.filename.startswith("resources/"):
                dst.writestr(item, src.read(item))
    scen = write(tmp_path, scenario({"r": "Resource.fmu"}, stop=0.1, step=0.01))
    r = run_scenario(scen, out_dir=tmp_path / "out")
    assert not r.ok
    assert r.error.message.startswith("Failed to open resource file") or \
        r.error.message.startswith("instantiation failed: Failed to open resource file"), r.error.message
    lines = _stderr_lines(capsys, "r: ")
    assert len(lines) == 1 and lines[0].startswith("r: Error [logStatusError]: Failed to open resource file "), lines
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["log"]["components"]["r"]["counts"] == {"Error": 1}


@pytest.mark.parametrize("level, printed", [("error", []), ("warning", ["Warning"]), ("info", ["Warning"] + ["OK"] * 50)])
def test_the_level_decides_what_is_printed_never_what_is_counted(receiver, level, printed, tmp_path, chatty_dir,
                                                                capsys):
    r = run_scenario(_plant(tmp_path, chatty_dir, "lag_report", 50), log=level)
    assert r.ok, r.error
    lines = _stderr_lines(capsys)
    assert [ln.split()[1] for ln in lines] == printed
    assert r.log["components"]["plant"]["counts"] == {"OK": 50, "Warning": 1}
    assert r.log["level"] == level


def test_log_debug_enables_every_category_and_prints_every_message(receiver, tmp_path, chatty_dir, capsys):
    r = run_scenario(_plant(tmp_path, chatty_dir, "lag_report", 30), log="debug")
    assert r.ok, r.error
    lines = _stderr_lines(capsys)
    # fmi2SetDebugLogging is not called (the FMU keeps every category), so no report of it
    assert len(lines) == 30 and all(ln.startswith("plant: OK [logEvents]: doStep from t = ") for ln in lines)
    assert lines[-1] == "plant: OK [logEvents]: doStep from t = 0.029 to t = 0.03"
    assert r.log["components"]["plant"]["counts"] == {"OK": 30}


# -- categories ------------------------------------------------------------------------------------

def test_only_the_error_and_warning_categories_are_enabled(receiver, tmp_path, chatty_dir):
    r = run_scenario(_plant(tmp_path, chatty_dir, "lag_report", 10))
    assert r.ok, r.error
    warnings = [m["message"] for m in r.log["components"]["plant"]["messages"] if m["status"] == "Warning"]
    assert warnings == [REPORT]              # logEvents and logAll are left out


def test_an_fmu_without_log_categories_is_left_as_instantiated(receiver, tmp_path, chatty_dir):
    r = run_scenario(_plant(tmp_path, chatty_dir, "lag_report_nocat", 10))
    assert r.ok, r.error
    assert r.log["components"]["plant"]["counts"] == {"OK": 10}     # no fmi2SetDebugLogging call


def test_the_categories_recognised_as_errors_and_warnings():
    cats = [("logEvents", "Log events"), ("logStatusWarning", ""), ("logStatusDiscard", ""),
            ("logStatusError", "Log error messages"), ("logStatusFatal", ""), ("logStatusPending", ""),
            ("logAll", "Log all messages, errors too"), ("logFmi2Call", "Log FMI calls"),
            ("LOG_NLS", "Nonlinear solver warnings"), ("Assertion", "assert() failures: errors of the model")]
    assert logs.enabled_categories(cats, "warning") == ["logStatusWarning", "logStatusDiscard", "logStatusError",
                                                        "logStatusFatal", "LOG_NLS", "Assertion"]
    assert logs.enabled_categories(cats, "error") == logs.enabled_categories(cats, "info")
    assert logs.enabled_categories(cats, "debug") is None
    assert logs.enabled_categories([], "warning") is None
    assert logs.enabled_categories([("logEvents", ""), ("logAll", "")], "warning") is None   # none: leave as is


# -- the two sinks ---------------------------------------------------------------------------------

def _sinks():
    out = [logs.PySink]
    if logs.c_module() is not None:
        out.append(logs.c_module().Sink)
    return out


@pytest.mark.parametrize("make", _sinks(), ids=lambda m: m.__module__.rsplit(".", 1)[-1])
def test_a_sink_counts_keeps_the_last_and_forwards_from_its_threshold(make):
    got = []
    s = make("comp", 1, lambda *a: got.append(a), 3)
    for i in range(5):
        s.add(0, "logEvents", f"ok {i}")
    s.add(1, b"logStatusWarning", b"careful")
    s.add(3, None, "x" * 600)
    s.add(9, "odd", "unknown status")
    assert s.counts() == (5, 1, 0, 1, 0, 0, 1)
    assert s.error_count == 2                    # Error and the unknown 9 (>= Discard) fail the run
    assert s.last_error() == "unknown status"
    assert s.messages() == [(1, "logStatusWarning", "careful"), (3, "", "x" * 508 + "..."), (9, "odd", "unknown status")]
    assert got == [(1, "logStatusWarning", "careful"), (3, "", "x" * 600), (9, "odd", "unknown status")]
    assert s.name == "comp"


def test_the_c_sink_reports_a_bad_capacity():
    if logs.c_module() is None:
        pytest.skip("the C module orchestration.fmi._fmilog was not compiled")
    with pytest.raises(ValueError, match=r"Sink: expected a capacity of 0 to 1000000 messages, got -1"):
        logs.c_module().Sink("comp", 1, None, -1)


def test_the_python_sink_gives_the_c_sinks_results(tmp_path, chatty_dir, monkeypatch):
    if logs.c_module() is None:
        pytest.skip("the C module orchestration.fmi._fmilog was not compiled")
    scen = _plant(tmp_path, chatty_dir, "lag_report", 300)
    c = run_scenario(scen, log="info")
    monkeypatch.setattr(logs, "_fmilog", None)
    py = run_scenario(scen, log="info")
    assert (c.log["receiver"], py.log["receiver"]) == ("c", "python")
    assert c.log["components"] == py.log["components"]
    assert (c.table == py.table).all()


def test_a_bad_level_is_refused():
    with pytest.raises(UsageError, match=r"--log: expected one of error, warning, info, debug, got 'loud'"):
        run_scenario("no-such-file.toml", log="loud")


def test_the_cli_takes_log_on_run(tmp_path, chatty_dir, capsys):
    from orchestration.cli import main

    scen = _plant(tmp_path, chatty_dir, "lag_report", 20)
    assert main(["run", str(scen), "--out", str(tmp_path / "out"), "--no-plot", "-q", "--log", "error"]) == 0
    assert _stderr_lines(capsys) == []
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["log"]["level"] == "error" and info["log"]["components"]["plant"]["counts"] == {"OK": 20, "Warning": 1}
    assert main(["run", str(scen), "--log", "loud"]) == 2
    assert "argument --log: invalid choice: 'loud'" in capsys.readouterr().err


@pytest.mark.skipif(not (sys.platform.startswith("linux") and platform.machine() == "x86_64"),
                    reason="calls the variadic C logger through ctypes: integer arguments only, x86-64 Linux")
def test_the_c_loggers_format_as_vsnprintf_and_find_their_sink():
    mod = logs.c_module()
    if mod is None:
        pytest.skip("the C module orchestration.fmi._fmilog was not compiled")
    got = []
    sink = mod.Sink("comp", 0, lambda *a: got.append(a))
    other = mod.Sink("other", 0, None)
    log2 = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)
    log2 = ctypes.cast(mod.logger2_address, log2)
    log2(sink.environment, b"comp", 0, b"logEvents", b"plain, no conversion")   # taken as it is
    log2.argtypes = None                                                    # variadic from here on
    log2(ctypes.c_void_p(sink.environment), b"comp", 1, b"logStatusWarning", b"%s", b"preformatted")
    log2(ctypes.c_void_p(sink.environment), b"comp", 1, b"w", b"%s", None)
    log2(ctypes.c_void_p(sink.environment), b"comp", 3, b"logStatusError", b"%d of %s: %5.2s|%-4d|%%", 3, b"four",
         b"xyz", 7)
    # an FMU that drops componentEnvironment: the message goes to the sink of its instance name
    log2(None, b"other", 3, b"e", b"no environment %d", 42)
    log2(None, b"nobody", 3, b"e", b"lost")
    log3 = ctypes.cast(mod.logger3_address, ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int, ctypes.c_char_p,
                                                           ctypes.c_char_p))
    log3(sink.environment, 4, b"logStatusFatal", b"fmi3 %d, as it is")   # FMI 3: formatted by the FMU
    assert sink.messages() == [(0, "logEvents", "plain, no conversion"), (1, "logStatusWarning", "preformatted"),
                               (1, "w", "(null)"), (3, "logStatusError", "3 of four:    xy|7   |%"),
                               (4, "logStatusFatal", "fmi3 %d, as it is")]
    assert got == [(s, c, m) for s, c, m in sink.messages()]
    assert other.messages() == [(3, "e", "no environment 42")] and other.error_count == 1
    assert sink.error_count == 2 and sink.last_error() == "fmi3 %d, as it is"


def test_a_sweep_hands_its_level_to_every_run_and_refuses_a_bad_one(tmp_path, fmus_built, monkeypatch):
    from orchestration.sweep import run as sweep_run

    sweep = Path(__file__).resolve().parents[2] / "scenarios" / "sweeps" / "demo_gain.toml"
    with pytest.raises(UsageError, match=r"--log: expected one of error, warning, info, debug, got 'loud'"):
        sweep_run.run_sweep(sweep, workers=1, out_dir=tmp_path / "bad", log="loud", plots=False)
    sent = []
    monkeypatch.setattr(sweep_run, "run_serially", lambda payloads, on_result: sent.extend(payloads))
    sweep_run.run_sweep(sweep, workers=1, out_dir=tmp_path / "ok", log="debug", plots=False, limit=2)
    assert [p["log"] for p in sent] == ["debug", "debug"]
