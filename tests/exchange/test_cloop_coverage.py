"""The C tick loop covers every operation of an FMU run: transformed connections (factor/offset,
map), String connections and recorded Strings, model-exchange components. Each case runs in both
loops and must be bit for bit the same, with the C run saying it ran in C (run.json ``loop``), and
each asserts the values themselves, so that a transformation skipped by both loops alike still
fails."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from orchestration import run_scenario
from orchestration.cli import main
from orchestration.master import cloop
from orchestration.master.recorder import read_csv
from tests.core.helpers import scenario, write
from tests.core.test_cloop import assert_same, both

pytestmark = [pytest.mark.fmu,
              pytest.mark.skipif(cloop.plan_module() is None, reason="the C loop module was not compiled")]
REFMUS = Path(__file__).resolve().parents[1] / "data" / "refmus"
F1, O1 = 0.1, 1.0 / 3.0          # factors and offsets whose products and sums round
F2, O2 = -1.7, 0.01


def _ran_in_c(out: Path) -> None:
    info = json.loads((out / "c" / "run.json").read_text())
    assert info["loop"] == "c" and info["loop_note"] is None, info["loop_note"]
    info = json.loads((out / "python" / "run.json").read_text())
    assert info["loop"] == "python" and info["loop_note"] == "MARINE_FMU_LOOP=python"


def _refmu(tmp_path: Path, version: str, model: str) -> str:
    name = f"{model}{version[3]}.fmu"
    shutil.copy(REFMUS / version / f"{model}.fmu", tmp_path / name)
    return name


def test_factor_and_offset_in_c_are_the_python_loops_to_the_bit(fmus_built, monkeypatch, tmp_path):
    """A sine through factor/offset, and a delayed feedback edge with its own factor/offset (its
    initial value read as given at tick 0), into a sum feeding a lag that steps every 3rd tick."""
    d = scenario({"src": {"fmu": "sine", "parameters": {"amplitude": 2.0, "frequency": 1.3}},
                  "err": {"fmu": "sum", "parameters": {"k1": 1.0, "k2": 1.0}},
                  "plant": {"fmu": "lag", "step_multiple": 3, "parameters": {"T": 0.2, "K": 1.0}}},
                 [("src.y", "err.u1", {"factor": F1, "offset": O1}),
                  ("plant.y", "err.u2", {"delay": 1, "initial": 0.5, "factor": F2, "offset": O2}),
                  ("err.y", "plant.u")], stop=1.0, step=0.01,
                 output={"variables": ["src.y", "plant.y", "err.y"], "interval": 1})
    a, b = both(monkeypatch, write(tmp_path, d), out_dir=tmp_path / "out")
    assert a.ok and a.table.shape == (101, 4)
    assert_same(a, b)
    _ran_in_c(tmp_path / "out")
    src, plant, err = (b.signal(n) for n in ("src.y", "plant.y", "err.y"))
    # err = (F1 src + O1) + (F2 plant(previous tick) + O2), each product and sum rounded once
    assert err[0] == (F1 * src[0] + O1) + 0.5
    np.testing.assert_array_equal(err[1:], (F1 * src[1:] + O1) + (F2 * plant[:-1] + O2))
    assert np.ptp(plant) > 0.1


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_maps_in_c_are_the_python_loops_and_unlisted_values_pass_unchanged(monkeypatch, tmp_path, version):
    """Stair's counter (1, 2, 3, ... every second) through a map that lists 2 and 5 only, and
    through factor/offset into a float input; a Boolean and an Enumeration map beside it."""
    stair, ft = _refmu(tmp_path, version, "Stair"), _refmu(tmp_path, version, "Feedthrough")
    integer = "Int32"
    d = scenario({"stair": stair, "a": {"fmu": ft, "inputs": {"Boolean_input": True, "Enumeration_input": "Option 1"}},
                  "b": ft},
                 [("stair.counter", f"b.{integer}_input", {"map": {"2": 20, "5": -5}}),
                  ("stair.counter", "b.Float64_continuous_input", {"factor": F1, "offset": O1}),
                  ("a.Boolean_output", "b.Boolean_input", {"map": {"true": False, "false": True}}),
                  ("a.Enumeration_output", "b.Enumeration_input", {"map": {"Option 1": "Option 2"}})],
                 stop=6.0, step=0.25,
                 output={"variables": ["stair.counter", f"b.{integer}_output", "b.Float64_continuous_output",
                                       "b.Boolean_output", "b.Enumeration_output"], "interval": 1})
    a, b = both(monkeypatch, write(tmp_path, d), out_dir=tmp_path / "out")
    assert a.ok, a.error
    assert_same(a, b)
    _ran_in_c(tmp_path / "out")
    counter = b.signal("stair.counter")
    assert set(counter) == {1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0}
    expected = np.where(counter == 2.0, 20.0, np.where(counter == 5.0, -5.0, counter))   # the rest unchanged
    np.testing.assert_array_equal(b.signal(f"b.{integer}_output"), expected)
    np.testing.assert_array_equal(b.signal("b.Float64_continuous_output"), F1 * counter + O1)
    assert set(b.signal("b.Boolean_output")) == {0.0} and set(b.signal("b.Enumeration_output")) == {2.0}


def test_a_failure_behind_a_transformed_connection_stops_both_loops_alike(fmus_built, monkeypatch, tmp_path):
    d = scenario({"src": "sine", "bad": {"fmu": "fault", "parameters": {"t_fail": 0.5, "mode": 1}}},
                 [("src.y", "bad.u", {"factor": F2, "offset": O2})], stop=1.0, step=0.01, output={"interval": 1})
    a, b = both(monkeypatch, write(tmp_path, d), out_dir=tmp_path / "out")
    assert not a.ok and a.error.component == "bad" and "injected failure" in a.error.message
    assert_same(a, b)
    _ran_in_c(tmp_path / "out")


# -- operations without a plan of their own: called back from C as their Python closures ------
def _string_chain(tmp_path: Path, version: str) -> Path:
    ft = _refmu(tmp_path, version, "Feedthrough")
    return write(tmp_path, scenario(
        {"a": {"fmu": ft, "inputs": {"String_input": "héllo, wörld", "Int32_input": 4}}, "b": ft, "c": ft},
        [("a.String_output", "b.String_input"), ("b.String_output", "c.String_input"),
         ("a.Int32_output", "c.Int32_input", {"map": {"4": 9}})], stop=0.5, step=0.1,
        output={"variables": ["c.String_output", "b.String_output", "c.Int32_output"], "interval": 1}))


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_string_connections_and_recorded_strings_run_in_c(monkeypatch, tmp_path, version):
    a, b = both(monkeypatch, _string_chain(tmp_path, version), out_dir=tmp_path / "out")
    assert a.ok, a.error
    assert_same(a, b)
    _ran_in_c(tmp_path / "out")
    expected = {"c.String_output": [(0.0, "héllo, wörld")], "b.String_output": [(0.0, "héllo, wörld")]}
    assert a.strings == b.strings == expected
    assert set(b.signal("c.Int32_output")) == {9.0}
    info = json.loads((tmp_path / "out" / "c" / "run.json").read_text())
    assert info["strings"]["c.String_output"] == [{"time": 0.0, "value": "héllo, wörld"}]


def _me_only(tmp_path: Path, version: str, model: str) -> str:
    from .test_model_exchange import model_exchange_only

    name = f"{model}_{version}_me.fmu"
    model_exchange_only(REFMUS / version / f"{model}.fmu", tmp_path / name)
    return name


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_model_exchange_components_run_in_c(fmus_built, monkeypatch, tmp_path, version):
    """Dahlquist (x' = -k x, CVode, stepping every 3rd of 40 ticks) into our gain, and a sine through factor/offset into Feedthrough's continuous input (an ME set
    wrapped by its transformation) and, delayed, into its discrete input, both Model Exchange."""
    dahlquist, ft = _me_only(tmp_path, version, "Dahlquist"), _me_only(tmp_path, version, "Feedthrough")
    d = scenario({"plant": {"fmu": dahlquist, "parameters": {"k": 0.5}, "tolerance": 1e-8, "step_multiple": 3},
                  "amp": {"fmu": "gain", "parameters": {"k": 3.0}},
                  "src": "sine", "ft": {"fmu": ft}},
                 [("plant.x", "amp.u"), ("src.y", "ft.Float64_continuous_input", {"factor": F1, "offset": O1}),
                  ("src.y", "ft.Float64_discrete_input", {"delay": 1, "initial": 0.75})],
                 stop=2.0, step=0.05,
                 output={"variables": ["plant.x", "amp.y", "src.y", "ft.Float64_continuous_output",
                                       "ft.Float64_discrete_output"], "interval": 1})
    a, b = both(monkeypatch, write(tmp_path, d), out_dir=tmp_path / "out", profile=True)
    assert a.ok, a.error
    assert_same(a, b)
    _ran_in_c(tmp_path / "out")
    x = b.signal("plant.x")
    held = 3 * (np.arange(len(x)) // 3)            # x is got at the ticks it steps, held in between
    np.testing.assert_allclose(x, np.exp(-0.5 * b.time[held]), rtol=0, atol=1e-6)
    np.testing.assert_array_equal(b.signal("amp.y"), 3.0 * x)
    np.testing.assert_array_equal(b.signal("ft.Float64_continuous_output"), F1 * b.signal("src.y") + O1)
    # the delayed edge: its initial value at tick 0 (the tick-0 closure), the previous tick's after
    delayed = b.signal("ft.Float64_discrete_output")
    assert delayed[0] == 0.75
    np.testing.assert_array_equal(delayed[1:], b.signal("src.y")[:-1])
    assert b.profile["plant"]["step"] > 0 and b.profile["ft"]["set"] > 0     # timed in C


@pytest.mark.parametrize("solver", ["cvode", "euler"])
def test_a_model_exchange_termination_ends_both_loops_alike(monkeypatch, tmp_path, solver):
    """Stair (Model Exchange; its Int32 counter left unconnected) asks to end the simulation at
    9 s from its doStep in phase B: the components after it still take that step, in both loops."""
    stair, ft = _me_only(tmp_path, "fmi2", "Stair"), _refmu(tmp_path, "fmi2", "Feedthrough")
    d = scenario({"src": "sine", "stair": {"fmu": stair, "solver": solver},
                  "ft": {"fmu": ft, "inputs": {"Int32_input": 3}}},
                 [("src.y", "ft.Float64_continuous_input", {"factor": F1, "offset": O1})], stop=10.0, step=0.2,
                 output={"variables": ["src.y", "ft.Float64_continuous_output", "ft.Int32_output"], "interval": 1})
    a, b = both(monkeypatch, write(tmp_path, d), out_dir=tmp_path / "out")
    assert a.ok and a.terminated is not None and a.terminated.component == "stair"
    assert_same(a, b)
    assert (a.terminated.time, str(a.terminated)) == (b.terminated.time, str(b.terminated))
    _ran_in_c(tmp_path / "out")
    assert b.time[-1] == pytest.approx(9.0) and b.table.shape[0] == 46
    np.testing.assert_array_equal(b.signal("ft.Float64_continuous_output"), F1 * b.signal("src.y") + O1)


def test_a_model_exchange_failure_stops_both_loops_alike_with_every_row(monkeypatch, tmp_path):
    # x' = -k x with k = 1000 and one Euler step of 0.01 s per tick: x grows by -9 per step
    d = scenario({"plant": {"fmu": _me_only(tmp_path, "fmi2", "Dahlquist"), "solver": "euler",
                            "parameters": {"k": 1000.0}}}, stop=10.0, step=0.01, output={"interval": 1})
    a, b = both(monkeypatch, write(tmp_path, d), out_dir=tmp_path / "out")
    assert not a.ok and a.error.component == "plant" and 0 < a.error.time < 10.0
    assert_same(a, b)
    rows = [read_csv(r.csv_path)[1] for r in (a, b)]
    assert len(rows[0]) > 1 and np.array_equal(rows[0], rows[1], equal_nan=True)


def test_an_exception_of_a_python_operation_is_raised_as_the_python_loop_raises_it(monkeypatch, tmp_path):
    """A closure that raises (here a String set whose FMU call fails at t = 0.3) stops the plan;
    the same exception, component and time come out of both loops, every row before it kept."""
    from orchestration.errors import SimulationError
    from orchestration.fmi import typed

    orig = typed.make_set_strings

    def failing(inst, names):
        put = orig(inst, names)

        def op(texts, t):
            if t >= 0.3 - 1e-12:
                raise SimulationError(inst.name, t, "SetString failed (injected by the test)", names[0])
            put(texts, t)
        return op
    monkeypatch.setattr("orchestration.master.strings.make_set_strings", failing)
    a, b = both(monkeypatch, _string_chain(tmp_path, "fmi3"), out_dir=tmp_path / "out")
    assert not a.ok and a.error.message == "SetString failed (injected by the test)"
    assert (a.error.component, a.error.time, a.error.variable) == ("b", 0.30000000000000004, "String_input")
    assert_same(a, b)
    _ran_in_c(tmp_path / "out")
    rows = [read_csv(r.csv_path)[1] for r in (a, b)]
    assert len(rows[0]) == 3 and np.array_equal(rows[0], rows[1])


def test_a_plan_with_a_python_operation_never_releases_the_gil():
    mod = cloop.plan_module()
    op = (5, 0, 0, print, print, 0, 0, 0, 0, 0, 0, 1, 1, 0, 0, 0, 0, 0)
    ext, progress, status = np.zeros(1), np.zeros(2, dtype=np.int64), np.zeros(2)   # status: runstatus.py's cells
    with pytest.raises(ValueError, match="expected release_all false for a plan with a GIL-holding operation"):
        mod.Plan((op,), 1, ext.ctypes.data, 1, 1, 0.0, 0.1, 1, 0, 0, 0, 0, 0, True, False, progress.ctypes.data,
                 None, (), status.ctypes.data, 0.0)
    with pytest.raises(TypeError, match="expected the two closures of a Python operation"):
        mod.Plan(((5,) + (0,) * 10 + (1,) + (0,) * 6,), 1, ext.ctypes.data, 1, 1, 0.0, 0.1, 1, 0, 0, 0, 0, 0, False,
                 False, progress.ctypes.data, None, (), status.ctypes.data, 0.0)


def test_the_c_loop_names_the_operations_it_calls_back_in_python(fmus_built, monkeypatch, tmp_path, capsys):
    """A model-exchange component (each of its operations), a String connection (its
    destination's set) and a recorded String output (its component's get) have no plan: the
    C loop calls them back, and ``--profile`` and run.json say which and why; a run whose every
    operation has a plan says nothing more than that it ran in C."""
    monkeypatch.delenv("MARINE_FMU_LOOP", raising=False)
    me, cs = _me_only(tmp_path, "fmi3", "Feedthrough"), _refmu(tmp_path, "fmi3", "Feedthrough")
    d = scenario({"src": "sine", "me": me, "cs": cs, "cs2": cs},
                 [("src.y", "me.Float64_continuous_input"), ("cs.String_output", "cs2.String_input")],
                 stop=0.2, step=0.05, output={"variables": ["me.Float64_continuous_output", "cs.String_output"]})
    out = tmp_path / "out"
    assert main(["run", str(write(tmp_path, d)), "--profile", "--out", str(out), "--no-plot", "-q"]) == 0
    note = ("5 of 9 operations called back in Python: me set, get, step (model exchange); "
            "cs2 set (String connection); cs get (recorded String output)")
    assert f"  loop: C executor, {note}\n" in capsys.readouterr().out
    info = json.loads((out / "run.json").read_text())
    assert (info["loop"], info["loop_note"], info["loop_callbacks"]) == ("c", None, note)
    res = run_scenario(write(tmp_path, scenario({"src": "sine", "g": "gain"}, [("src.y", "g.u")]), "plain.toml"))
    assert (res.loop, res.loop_callbacks, res.loop_text) == ("c", None, "C executor")
    monkeypatch.setenv("MARINE_FMU_LOOP", "python")
    res = run_scenario(write(tmp_path, d))
    assert (res.loop, res.loop_callbacks, res.loop_text) == ("python", None, "Python (MARINE_FMU_LOOP=python)")
