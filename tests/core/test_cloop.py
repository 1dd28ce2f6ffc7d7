"""The tick loop in C (orchestration/master/cloop.py) against the Python loop it replaces.

Every comparison is bit for bit: the C executor makes the same FMI calls with the same values in
the same order, so tables, failures and rows on disk must be identical, not close. The Python
loop stays as the fallback (no compiler, ``MARINE_FMU_LOOP=python``, no-FMI, an observer that
wraps the operations) and the run says which loop ran.
"""
from __future__ import annotations

import os
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from orchestration import run_scenario
from orchestration.errors import UsageError
from orchestration.master import cloop
from orchestration.master.observers import Observer
from orchestration.master.recorder import read_csv

from .helpers import lag_step, scenario, write

pytestmark = pytest.mark.fmu
PROJECT = Path(__file__).resolve().parents[2]
DEMO = PROJECT / "scenarios/demo/lag_loop.toml"
needs_c = pytest.mark.skipif(cloop.plan_module() is None, reason="the C loop module was not compiled")


def both(monkeypatch, path, **kw):
    """(Python run, C run) of one scenario, each checked to have used its loop."""
    out = []
    for want in ("python", "c"):
        monkeypatch.setenv("MARINE_FMU_LOOP", want)
        kw_run = dict(kw)
        if "out_dir" in kw:
            kw_run["out_dir"] = Path(kw["out_dir"]) / want
        res = run_scenario(path, **kw_run)
        assert res.loop == want, (path, res.loop_note)
        out.append(res)
    return out


def assert_same(a, b) -> None:
    assert a.ok == b.ok and a.steps == b.steps, (a.error, b.error)
    assert a.columns == b.columns and a.table.shape == b.table.shape
    assert np.array_equal(a.table, b.table, equal_nan=True)
    assert str(a.error) == str(b.error)
    if a.error is not None:
        assert (a.error.component, a.error.time, a.error.variable) == (b.error.component, b.error.time, b.error.variable)


@needs_c
def test_every_shipped_scenario_gives_the_same_table_in_c_and_in_python(fmus_built, monkeypatch):
    scenarios = sorted(s for s in (PROJECT / "scenarios").rglob("*.toml") if "sweeps" not in s.parts)
    assert scenarios
    for scen in scenarios:
        from orchestration import check_scenario
        st = check_scenario(scen)
        if st.scenario.coupling.variable_step:   # its own communication points: the Python loop only (master/varstep.py)
            continue
        stop = st.scenario.start + min(st.scenario.n_steps, 300) * st.scenario.step
        assert_same(*both(monkeypatch, scen, stop=stop))


@needs_c
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_demo_loop_both_algorithms(fmus_built, monkeypatch, tmp_path, algorithm):
    text = DEMO.read_text().replace("step = 0.001", f'step = 0.001\nalgorithm = "{algorithm}"')
    assert_same(*both(monkeypatch, write(tmp_path, text, "demo.toml"), stop=1.5))


@needs_c
def test_multirate_with_a_shorter_last_step_and_a_delayed_edge(fmus_built, monkeypatch, tmp_path):
    """Step multiple 7 over 100 ticks (the last step is 2 ticks long), a delayed feedback edge
    with its initial value, and inputs held between steps (skipped sets)."""
    d = scenario({"src": {"fmu": "step", "parameters": {"t_step": 0.3, "y0": 0.0, "y1": 1.0}},
                  "plant": {"fmu": "lag", "step_multiple": 7, "parameters": {"T": 0.2, "K": 2.0}},
                  "err": {"fmu": "sum", "parameters": {"k1": 1.0, "k2": -1.0}}},
                 [("src.y", "err.u1"), ("plant.y", "err.u2", {"delay": 1, "initial": 0.5}), ("err.y", "plant.u")],
                 stop=1.0, step=0.01, output={"interval": 3})
    a, b = both(monkeypatch, write(tmp_path, d))
    assert a.ok and a.table.shape[0] == 35
    assert_same(a, b)


@needs_c
def test_a_failing_fmu_stops_both_loops_alike_with_every_row_on_disk(fmus_built, monkeypatch, tmp_path):
    d = scenario({"src": "sine", "bad": {"fmu": "fault", "parameters": {"t_fail": 1.0, "mode": 1}}},
                 [("src.y", "bad.u")], stop=2.0, step=0.01, output={"interval": 1})
    a, b = both(monkeypatch, write(tmp_path, d), out_dir=tmp_path / "out")
    assert not a.ok and a.error.component == "bad" and "injected failure" in a.error.message
    assert_same(a, b)
    rows = [read_csv(r.csv_path)[1] for r in (a, b)]
    assert len(rows[0]) == 101 and np.array_equal(rows[0], rows[1])


@needs_c
def test_a_nan_output_stops_both_loops_alike(fmus_built, monkeypatch, tmp_path):
    d = scenario({"bad": {"fmu": "fault", "parameters": {"t_fail": 0.5, "mode": 2}, "inputs": {"u": 1.0}}},
                 stop=1.0, step=0.1)
    a, b = both(monkeypatch, write(tmp_path, d))
    assert not a.ok and a.error.variable == "y" and "NaN" in a.error.message
    assert_same(a, b)


@needs_c
def test_a_profiled_run_is_timed_in_c_with_the_same_results(fmus_built, monkeypatch):
    a, b = both(monkeypatch, DEMO, stop=0.5, profile=True)
    assert_same(a, b)
    for res in (a, b):
        assert set(res.profile) == {"ref", "err", "ctrl", "sat", "plant", "(master)"}
        assert res.profile["plant"]["step"] > 0 and res.profile["sat"]["get"] > 0 and res.profile["ref"]["set"] == 0


def test_the_python_loop_runs_where_the_c_loop_cannot_and_says_why(fmus_built, monkeypatch, tmp_path):
    monkeypatch.delenv("MARINE_FMU_LOOP", raising=False)
    res = run_scenario(DEMO, stop=0.1, no_fmi=True)
    assert res.ok and res.loop == "python" and res.loop_note == cloop.NO_FMI
    assert "the no-FMI mode runs on the Python loop" in res.loop_note

    class Wrapper(Observer):
        def instrument(self, ops):
            return ops
    from orchestration.master.api import check_scenario
    from orchestration.master.execution import execute
    res = execute(check_scenario(DEMO), stop=0.1, observers=[Wrapper()])
    assert res.ok and res.loop == "python" and res.loop_note == "the observer Wrapper wraps the operations"
    monkeypatch.setenv("MARINE_FMU_LOOP", "python")
    res = run_scenario(DEMO, stop=0.1, out_dir=tmp_path)
    assert res.loop == "python" and res.loop_note == "MARINE_FMU_LOOP=python"
    import json
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["loop"] == "python" and info["loop_note"] == "MARINE_FMU_LOOP=python"
    if cloop.plan_module() is None:
        monkeypatch.delenv("MARINE_FMU_LOOP")
        res = run_scenario(DEMO, stop=0.1)
        assert res.loop == "python" and "was not compiled" in res.loop_note


@needs_c
def test_a_transformed_connection_is_a_call_of_the_c_plan(fmus_built, monkeypatch, tmp_path):
    """factor/offset is a call of its own in the plan, before the set that reads its slot (the
    values in both loops: tests/exchange/test_cloop_coverage.py)."""
    from orchestration.fmi.calls import LINEAR, SET

    monkeypatch.delenv("MARINE_FMU_LOOP", raising=False)
    kinds = []
    orig = cloop.CTicks.__init__

    def spy(self, *args, **kw):
        orig(self, *args, **kw)
        kinds.append([pc.kind for pc in self.calls])
    monkeypatch.setattr(cloop.CTicks, "__init__", spy)
    d = lag_step(stop=0.1)
    d["connections"][0].update(factor=2.0, offset=0.5)
    res = run_scenario(write(tmp_path, d))
    assert res.ok and res.loop == "c" and res.loop_note is None
    assert kinds and kinds[0].count(LINEAR) == 1 and kinds[0][kinds[0].index(LINEAR) + 1] == SET
    plain = lag_step(stop=0.1)
    plain["components"]["src"]["parameters"]["y1"] = 2.5          # 2 * 1 + 0.5, exactly
    np.testing.assert_array_equal(res.signal("plant.y"), run_scenario(write(tmp_path, plain, "b.toml")).signal("plant.y"))


def test_an_unknown_loop_is_refused_by_name(fmus_built, monkeypatch):
    monkeypatch.setenv("MARINE_FMU_LOOP", "fortran")
    with pytest.raises(UsageError, match="MARINE_FMU_LOOP: expected one of c, python, got 'fortran'"):
        run_scenario(DEMO, stop=0.01)


def test_the_c_loop_module_is_built_where_ci_requires_it():
    """``orchestration.fmi._fmiplan`` is optional like ``_fmicall``; CI (MARINE_FMU_REQUIRE_C=1)
    notices a build that silently fell back to the Python loop."""
    if os.environ.get("MARINE_FMU_REQUIRE_C") != "1":
        pytest.skip("MARINE_FMU_REQUIRE_C is not set (only CI requires the C module)")
    mod = cloop.plan_module()
    assert mod is not None, "orchestration.fmi._fmiplan was not compiled: is a C compiler installed?"
    with pytest.raises(TypeError, match="expected each operation as a tuple of 18 items"):
        mod.Plan((("not", "an", "op"),), 1, 1, 0, 1, 0.0, 0.1, 1, 0, 0, 0, 0, 0, False, False, 1, None, (), 1, 0.0)
    with pytest.raises(ValueError, match="expected a step multiple >= 1"):
        mod.Plan(((0,) * 18,), 1, 1, 0, 1, 0.0, 0.1, 1, 0, 0, 0, 0, 0, False, False, 1, None, (), 1, 0.0)
    with pytest.raises(ValueError, match="expected a function"):
        mod.Plan(((0,) * 11 + (1,) + (0,) * 6,), 1, 1, 0, 1, 0.0, 0.1, 1, 0, 0, 0, 0, 0, False, False, 1, None, (),
                 1, 0.0)


@needs_c
def test_recorders_of_different_intervals_get_the_same_rows_from_both_loops(fmus_built, monkeypatch):
    """The C loop records every gcd of the intervals and hands each recorder its own rows."""
    from orchestration.master.api import check_scenario
    from orchestration.master.execution import execute
    from orchestration.master.recorder import Recorder

    st = check_scenario(DEMO)
    tables = []
    for want in ("python", "c"):
        monkeypatch.setenv("MARINE_FMU_LOOP", want)
        extra = Recorder(st.column_names(), None, 4)
        res = execute(st, stop=0.5, observers=[extra])
        assert res.ok and res.loop == want
        tables.append((res.table, extra.table.copy()))
    assert tables[0][0].shape[0] == 51 and tables[0][1].shape[0] == 126      # every 10th and every 4th tick, + the last
    assert np.array_equal(tables[0][0], tables[1][0]) and np.array_equal(tables[0][1], tables[1][1])


def test_a_plan_call_that_does_not_say_whether_it_needs_the_gil_is_refused():
    # the default once was True, and a transformation built without saying so made every native
    # call of its plan give the GIL up and take it back (1.3-1.5 M instead of 5.8 M steps/s)
    from orchestration.fmi.calls import STEP, PlanCall
    from orchestration.master.cloop import _encode

    pc = PlanCall(STEP, 2, "Float64", 1, 1, call="fmi2DoStep")
    with pytest.raises(TypeError, match="hold_gil"):
        _encode(pc, pc, 1)


@pytest.mark.parametrize("short", ["buffer", "positions", "value references", "typed values"])
def test_a_plan_call_whose_arrays_are_shorter_than_its_values_is_refused(short):
    """The C executor is given addresses only: a set of n values gathers n positions into a
    buffer of n, from n value references. An array shorter than that would be read or written
    past its end (the Python closure's take raises instead); it is refused when the plan is built."""
    import ctypes

    from orchestration.fmi.calls import GET, SET, PlanCall
    from orchestration.master.cloop import _encode

    inst = SimpleNamespace(log=SimpleNamespace(errors_address=1))
    n = 3
    src, buf, vrs = np.arange(n, dtype=np.intp), np.zeros(n), (ctypes.c_uint * n)()
    if short == "positions":
        src = src[:2]
    elif short == "buffer":
        buf = buf[:2]
    elif short == "value references":
        vrs = (ctypes.c_uint * 2)()
    if short == "typed values":
        pc = PlanCall(GET, 2, "Int32", 1, 1, vrs=vrs, n=n, dst=src, values=(ctypes.c_int32 * 2)(), hold_gil=False,
                      inst=inst, call="fmi2GetInteger")
    else:
        pc = PlanCall(SET, 2, "Float64", 1, 1, vrs=vrs, n=n, src=src, buf=buf, hold_gil=False, inst=inst,
                      call="fmi2SetReal")
    what = {"typed values": "values"}.get(short, short)
    with pytest.raises(ValueError, match=rf"^{pc.call}: expected 3 {what} for its 3 values, got 2$"):
        _encode(pc, pc, 1)
    whole = pc._replace(src=np.arange(n, dtype=np.intp), buf=np.zeros(n), vrs=(ctypes.c_uint * n)(),
                        values=None if pc.kind == SET else (ctypes.c_int32 * n)())
    assert len(_encode(whole, whole, 1)) == 16      # the same call with every array whole is taken


@needs_c
@pytest.mark.parametrize("tick0", ["longer", "none"])
def test_an_operation_whose_tick_0_plan_differs_runs_in_python_and_the_note_says_why(fmus_built, monkeypatch,
                                                                                   tmp_path, tick0):
    """The C loop pairs tick 0's calls with the later ticks' one by one: an operation whose tick-0
    plan has other calls (here twice the later ticks', or none) runs as its two closures instead,
    which the loop's note names, with the same results. The shipped call paths never build such a
    pair (their plans follow from the batch alone); a delayed edge gives tick 0 operations of its own."""
    from orchestration.master.execution import Execution

    d = lag_step(stop=0.5)
    d["connections"][0].update(delay=1, initial=0.0)
    path = write(tmp_path, d)
    monkeypatch.delenv("MARINE_FMU_LOOP", raising=False)
    plain = run_scenario(path)
    assert plain.loop == "c" and plain.loop_callbacks is None
    build = Execution._build

    def mismatched(self, first_tick):
        ops = build(self, first_tick)
        for i, (ci, kind, setter) in enumerate(ops.a):
            if first_tick and (self.st.components[ci].name, kind) == ("plant", "set"):
                def wrapped(t, setter=setter):
                    setter(t)
                if tick0 == "longer":
                    wrapped.plan = setter.plan * 2
                ops.a[i] = (ci, kind, wrapped)
        return ops

    monkeypatch.setattr(Execution, "_build", mismatched)
    a, b = both(monkeypatch, path)
    assert_same(a, b)
    assert np.array_equal(b.table, plain.table)
    why = "its tick-0 plan has 2 calls, the later ticks' 1" if tick0 == "longer" else "only its later ticks' operation has a plan"
    assert b.loop_callbacks == f"1 of 5 operations called back in Python: plant set ({why})"
    assert b.loop_text == f"C executor, {b.loop_callbacks}"
    assert np.ptp(b.signal("plant.y")) > 0.5
