"""Model-exchange components exchange every number type: FMI 2 Integer, Boolean and
Enumeration, FMI 3 Int8 ... UInt64, Boolean, Enumeration and Float32, beside Float64.

The Reference FMUs' Feedthrough (outputs = inputs) runs as model exchange next to its own
co-simulation twin: each typed output of the ME instance goes through a map on the connection
into the CS instance, and back into the ME instance over a delayed edge, so every value of a
ring of values (the extremes of each type) travels ME -> CS -> ME, one step of the ring per
tick. The Reference FMUs refuse a discrete input set outside event mode, so the runs pass only
if each changed input is set as an input event. Stair's Int32 counter (time events) is compared
with ``fmpy.simulate_fmu(fmi_type="ModelExchange")``. Every run is made in both loops and must be
the same to the bit; a String connection of a model-exchange component is refused by ``check``.
"""
from __future__ import annotations

import shutil

import numpy as np
import pytest

from orchestration import run_scenario
from orchestration.errors import ScenarioError
from orchestration.fmi.model_exchange import ModelExchangeFmu
from orchestration.master import cloop
from orchestration.master.api import check_scenario
from tests.core.helpers import scenario, write
from tests.core.test_cloop import assert_same, both

from .test_model_exchange import REFMUS, VERSIONS, model_exchange_only

fmpy = pytest.importorskip("fmpy")
pytestmark = [pytest.mark.fmu,
              pytest.mark.skipif(cloop.plan_module() is None, reason="the C loop module was not compiled")]

#: Per variable stem of Feedthrough: the ring of values its map steps through (the first is the
#: delayed edge's initial value), as the loop holds them (Boolean 0/1, an enumeration's value).
RINGS_FMI2 = {"Int32": [0, -2**31, 2**31 - 1], "Boolean": [0, 1], "Enumeration": [1, 2]}
RINGS_FMI3 = {"Int8": [0, -128, 127], "UInt8": [0, 255, 1], "Int16": [0, -2**15, 2**15 - 1],
              "UInt16": [0, 2**16 - 1, 1], "Int32": [0, -2**31, 2**31 - 1], "UInt32": [0, 2**32 - 1, 1],
              # 64-bit integers within 2^53: what the loop's float array holds exactly
              "Int64": [0, -2**53, 2**53], "UInt64": [0, 2**53, 1], "Boolean": [0, 1], "Enumeration": [1, 2]}


def _key(stem: str, x: int) -> str:
    return ("true" if x else "false") if stem == "Boolean" else str(x)


def _value(stem: str, x: int):
    return bool(x) if stem == "Boolean" else x


def _ring_connections(rings: dict[str, list[int]]) -> list[tuple]:
    conns = []
    for stem, ring in rings.items():
        step = {_key(stem, a): _value(stem, b) for a, b in zip(ring, ring[1:] + ring[:1])}
        conns += [(f"me.{stem}_output", f"cs.{stem}_input", {"map": step}),
                  (f"cs.{stem}_output", f"me.{stem}_input", {"delay": 1, "initial": _value(stem, ring[0])})]
    return conns


@pytest.mark.parametrize("version", VERSIONS)
def test_every_typed_value_goes_round_a_model_exchange_and_a_co_simulation_component(version, monkeypatch,
                                                                                     tmp_path):
    rings = RINGS_FMI3 if version == "fmi3" else RINGS_FMI2
    model_exchange_only(REFMUS / version / "Feedthrough.fmu", tmp_path / "ft_me.fmu")
    shutil.copy(REFMUS / version / "Feedthrough.fmu", tmp_path / "ft_cs.fmu")
    conns = _ring_connections(rings)
    # a continuous Float64 input in the same batch: one input event sets every type
    conns.append(("src.y", "me.Float64_continuous_input"))
    extra = ["me.Float64_continuous_output", "src.y"]
    if version == "fmi3":   # Float32 alternates 0, 0.5 through factor/offset (exact in Float32)
        conns += [("me.Float32_discrete_output", "cs.Float32_discrete_input", {"factor": -1.0, "offset": 0.5}),
                  ("cs.Float32_discrete_output", "me.Float32_discrete_input", {"delay": 1, "initial": 0.0})]
        extra.append("me.Float32_discrete_output")
    outs = [f"{c}.{stem}_output" for stem in rings for c in ("me", "cs")] + extra
    d = scenario({"src": "sine", "me": {"fmu": "ft_me.fmu"}, "cs": {"fmu": "ft_cs.fmu"}}, conns,
                 stop=0.25, step=0.01, output={"variables": outs, "interval": 1})
    st = check_scenario(write(tmp_path, d))
    assert [c.interface for c in st.components] == ["co-simulation", "model-exchange", "co-simulation"]
    a, b = both(monkeypatch, write(tmp_path, d))
    assert a.ok, a.error
    assert_same(a, b)
    k = np.arange(26)
    for stem, ring in rings.items():
        ring = np.array(ring, dtype=float)
        np.testing.assert_array_equal(b.signal(f"me.{stem}_output"), ring[k % len(ring)], err_msg=stem)
        np.testing.assert_array_equal(b.signal(f"cs.{stem}_output"), ring[(k + 1) % len(ring)], err_msg=stem)
    np.testing.assert_array_equal(b.signal("me.Float64_continuous_output"), b.signal("src.y"))
    assert np.ptp(b.signal("src.y")) > 0.5
    if version == "fmi3":
        np.testing.assert_array_equal(b.signal("me.Float32_discrete_output"), 0.5 * (k % 2))


@pytest.mark.parametrize("version", VERSIONS)
def test_stairs_counter_leaves_model_exchange_as_fmpy_counts_it_and_comes_back(version, monkeypatch, tmp_path):
    """Stair (ME) counts 1, 2, ... at each second's time event and ends the run at 9 s; its Int32
    counter feeds a CS Feedthrough, whose Int32 output feeds an ME Feedthrough, as an Int32 and
    widened to a Float64 discrete input. Each change is one input event, set once."""
    model_exchange_only(REFMUS / version / "Stair.fmu", tmp_path / "stair_me.fmu")
    model_exchange_only(REFMUS / version / "Feedthrough.fmu", tmp_path / "ft_me.fmu")
    shutil.copy(REFMUS / version / "Feedthrough.fmu", tmp_path / "ft_cs.fmu")
    d = scenario({"stair": {"fmu": "stair_me.fmu"}, "cs": {"fmu": "ft_cs.fmu"}, "me": {"fmu": "ft_me.fmu"}},
                 [("stair.counter", "cs.Int32_input"), ("cs.Int32_output", "me.Int32_input"),
                  ("cs.Int32_output", "me.Float64_discrete_input")],
                 stop=10.0, step=0.2,
                 output={"variables": ["stair.counter", "cs.Int32_output", "me.Int32_output",
                                       "me.Float64_discrete_output"], "interval": 1})
    events: list[tuple[str, float, bool]] = []
    original = ModelExchangeFmu.set_inputs

    def spy(self, apply, discrete):
        events.append((self.name, self.time, discrete))
        return original(self, apply, discrete)

    monkeypatch.setattr(ModelExchangeFmu, "set_inputs", spy)
    a, b = both(monkeypatch, write(tmp_path, d))
    assert a.ok and a.terminated is not None and a.terminated.component == "stair"
    assert_same(a, b)
    assert b.time[-1] == pytest.approx(9.0)
    counter = b.signal("stair.counter")
    ref = fmpy.simulate_fmu(str(REFMUS / version / "Stair.fmu"), fmi_type="ModelExchange", stop_time=10.0,
                            output_interval=0.2, record_events=False)
    # FMPy's loop stops at the event that ends the simulation; its last row is the point before
    np.testing.assert_array_equal(counter[:len(ref)], ref["counter"])
    assert len(ref) == len(counter) - 1 and counter[0] == 1 and counter[-2] == 9
    for name in ("cs.Int32_output", "me.Int32_output", "me.Float64_discrete_output"):
        np.testing.assert_array_equal(b.signal(name), counter, err_msg=name)
    # per loop: the value set in initialisation mode (tick 0 finds it unchanged), then one input
    # event per change of the counter (at 1, 2, ... 9 s), none at the other ticks
    per_loop = [(round(t, 9), discrete) for name, t, discrete in events if name == "me"]
    assert len(per_loop) == 2 * 10
    assert per_loop[:10] == per_loop[10:]
    assert per_loop[:10] == [(0.0, True)] + [(float(s), True) for s in range(1, 10)]
    assert counter[-1] == 10


def _spy_input_events(monkeypatch) -> list[tuple[str, float, bool]]:
    """(instance, time, initialisation over) of every ModelExchangeFmu.set_inputs call from now on."""
    calls: list[tuple[str, float, bool]] = []
    original = ModelExchangeFmu.set_inputs

    def spy(self, apply, discrete):
        calls.append((self.name, self.time, self.initialized))
        return original(self, apply, discrete)

    monkeypatch.setattr(ModelExchangeFmu, "set_inputs", spy)
    return calls


@pytest.mark.parametrize("system", ["gauss-seidel", "delayed-edge", "jacobi"])
@pytest.mark.parametrize("version", VERSIONS)
def test_inputs_set_in_initialisation_mode_are_not_set_again_at_t0(version, system, monkeypatch, tmp_path):
    """A batch of Float64 inputs (``real``: set_real) and one of mixed types (``typed``: one call
    per type) are set once in initialisation mode; tick 0 finds the same values and makes no input
    event. Each later tick's new sine value is one input event, in both loops. A delayed edge
    elsewhere in the system gives tick 0 operations of their own, beside the later ticks'; Jacobi
    sets inputs in phase B (not at the last tick), after initialising in Gauss-Seidel order."""
    model_exchange_only(REFMUS / version / "Feedthrough.fmu", tmp_path / "ft_me.fmu")
    comps = {"src": "sine",
             "real": {"fmu": "ft_me.fmu", "inputs": {"Float64_discrete_input": 2.5}},
             "typed": {"fmu": "ft_me.fmu", "inputs": {"Int32_input": -7, "Boolean_input": True}}}
    conns = [("src.y", "real.Float64_continuous_input"), ("src.y", "typed.Float64_continuous_input")]
    if system == "delayed-edge":
        comps["g"] = "gain"
        conns.append(("src.y", "g.u", {"delay": 1, "initial": 0.0}))
    d = scenario(comps, conns, stop=0.5, step=0.05, output={"interval": 1},
                 algorithm="jacobi" if system == "jacobi" else "gauss-seidel")
    # every output recorded, so each component's inputs are one batch (a Float64 one, a mixed one)
    st = check_scenario(write(tmp_path, d))
    assert [(st.components[ci].name, names) for ci, kind, names in st.init_ops
            if kind == "set" and ci in (1, 2)] == [
        ("real", ["Float64_continuous_input", "Float64_discrete_input"]),
        ("typed", ["Float64_continuous_input", "Int32_input", "Boolean_input"])]
    calls = _spy_input_events(monkeypatch)
    a, b = both(monkeypatch, write(tmp_path, d))
    assert a.ok, a.error
    assert_same(a, b)
    y = b.signal("src.y")
    # Jacobi reads each output before the tick's inputs are set
    seen = np.r_[y[0], y[:-1]] if system == "jacobi" else y
    np.testing.assert_array_equal(b.signal("real.Float64_continuous_output"), seen)
    assert list(b.signal("typed.Int32_output")) == [-7.0] * len(y)
    changed = [round(float(t), 9) for t, y1, y0 in zip(b.time[1:], y[1:], y[:-1]) if y1 != y0]
    assert len(changed) == len(y) - 1
    if system == "jacobi":
        changed = changed[:-1]
    for name in ("real", "typed"):
        mine = [(round(t, 9), done) for n, t, done in calls if n == name]
        per_loop = [(0.0, False)] + [(t, True) for t in changed]
        assert mine == 2 * per_loop, name


@pytest.mark.parametrize("version", VERSIONS)
def test_a_model_exchange_component_records_its_typed_outputs_by_default(version, tmp_path):
    model_exchange_only(REFMUS / version / "Feedthrough.fmu", tmp_path / "ft_me.fmu")
    d = scenario({"me": {"fmu": "ft_me.fmu", "inputs": {"Int32_input": -7, "Boolean_input": True,
                                                        "Enumeration_input": 2}}}, stop=0.1, step=0.05)
    res = run_scenario(write(tmp_path, d))
    assert res.ok, res.error
    assert list(res.signal("me.Int32_output")) == [-7.0] * 3
    assert list(res.signal("me.Boolean_output")) == [1.0] * 3
    assert list(res.signal("me.Enumeration_output")) == [2.0] * 3


@pytest.mark.parametrize("version", VERSIONS)
def test_resources_integer_output_from_model_exchange_is_fmpys(version, monkeypatch, tmp_path):
    """Resource reads its Integer y from a file in its resources folder ('a', 97)."""
    model_exchange_only(REFMUS / version / "Resource.fmu", tmp_path / "res_me.fmu")
    d = scenario({"res": {"fmu": "res_me.fmu"}}, stop=1.0, step=0.5)
    a, b = both(monkeypatch, write(tmp_path, d))
    assert a.ok, a.error
    assert_same(a, b)
    ref = fmpy.simulate_fmu(str(REFMUS / version / "Resource.fmu"), fmi_type="ModelExchange", stop_time=1.0,
                            output_interval=0.5, record_events=False)
    np.testing.assert_array_equal(b.signal("res.y"), ref["y"])
    assert list(ref["y"]) == [97] * 3


def test_check_refuses_every_string_connection_of_a_model_exchange_component_before_loading(monkeypatch,
                                                                                          tmp_path):
    model_exchange_only(REFMUS / "fmi3" / "Feedthrough.fmu", tmp_path / "ft_me.fmu")
    shutil.copy(REFMUS / "fmi3" / "Feedthrough.fmu", tmp_path / "ft_cs.fmu")
    d = scenario({"me": {"fmu": "ft_me.fmu"}, "cs": {"fmu": "ft_cs.fmu"}},
                 [("me.String_output", "cs.String_input"), ("cs.String_output", "me.String_input")],
                 stop=0.1, step=0.05, output={"variables": ["me.String_output", "cs.Int32_output"]})

    def no_loading(*args, **kw):
        raise RuntimeError("an FMU was loaded")

    monkeypatch.setattr("orchestration.master.execution.open_fmu", no_loading)
    for call in (check_scenario, run_scenario):
        with pytest.raises(ScenarioError) as ei:
            call(write(tmp_path, d))
        assert ei.value.problems == [
            "connection me.String_output -> cs.String_input: me runs as model exchange, whose String values "
            "this master does not exchange",
            "connection cs.String_output -> me.String_input: me runs as model exchange, whose String values "
            "this master does not exchange",
            "[output].variables: me.String_output is String: me runs as model exchange, whose String values "
            "this master does not exchange"]
