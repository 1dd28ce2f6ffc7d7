"""Model Exchange FMUs in a scenario slot: alone, wired to one of our blocks, chosen over
co-simulation by ``interface = "model-exchange"``, and the scenario keys ``check`` validates.

The references are ``fmpy.simulate_fmu(fmi_type="ModelExchange")`` on the same Reference FMU, as
in test_model_exchange.py (whose tolerances apply here: the slot runs the same stepping code).
"""
from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from orchestration import run_scenario
from orchestration.errors import ScenarioError
from orchestration.master.api import check_scenario

from tests.core.helpers import scenario, write

from .test_model_exchange import (GLOBAL_ERROR_PER_TOLERANCE, REFMUS, SAME_SOLVER, TOLERANCE, VERSIONS,
                                  model_exchange_only)

fmpy = pytest.importorskip("fmpy")
pytestmark = pytest.mark.fmu


def _reference(path: Path, names: list[str], stop: float, h: float, **kw) -> np.ndarray:
    r = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=stop, output_interval=h, output=names,
                          record_events=False, relative_tolerance=TOLERANCE, **kw)
    return np.column_stack([r[n] for n in names]).astype(float)


def _me_only(tmp_path: Path, version: str, model: str) -> str:
    name = f"{model}_{version}_me.fmu"
    model_exchange_only(REFMUS / version / f"{model}.fmu", tmp_path / name)
    return name


@pytest.mark.parametrize("version", VERSIONS)
def test_a_model_exchange_only_fmu_runs_alone_in_a_slot(version, tmp_path):
    fmu = _me_only(tmp_path, version, "VanDerPol")
    stop, h = 20.0, 0.01
    data = scenario({"osc": {"fmu": fmu, "tolerance": TOLERANCE}}, stop=stop, step=h)
    st = check_scenario(write(tmp_path, data))
    assert st.components[0].interface == "model-exchange"
    res = run_scenario(write(tmp_path, data))
    assert res.ok, res.error
    ours = np.column_stack([res.signal("osc.x0"), res.signal("osc.x1")])
    ref = _reference(REFMUS / version / "VanDerPol.fmu", ["x0", "x1"], stop, h)
    err = np.abs(ours - ref) / np.maximum(1.0, np.abs(ref))
    assert err.max() <= GLOBAL_ERROR_PER_TOLERANCE * TOLERANCE
    # FMPy's own step cap, (stop - start)/50: the same computation as simulate_fmu
    data["components"]["osc"]["max_step"] = stop / 50
    same = run_scenario(write(tmp_path, data))
    ours = np.column_stack([same.signal("osc.x0"), same.signal("osc.x1")])
    np.testing.assert_allclose(ours, ref, rtol=SAME_SOLVER, atol=SAME_SOLVER)


@pytest.mark.parametrize("version", VERSIONS)
def test_a_model_exchange_fmu_wired_to_our_gain_block(version, tmp_path, fmus_built):
    fmu = _me_only(tmp_path, version, "Dahlquist")
    stop, h, k = 10.0, 0.1, 3.0
    data = scenario({"plant": {"fmu": fmu, "parameters": {"k": 0.5}, "tolerance": TOLERANCE},
                     "amp": {"fmu": "gain", "parameters": {"k": k}}},
                    [("plant.x", "amp.u")], stop=stop, step=h)
    res = run_scenario(write(tmp_path, data))
    assert res.ok, res.error
    ref = _reference(REFMUS / version / "Dahlquist.fmu", ["x"], stop, h, start_values={"k": 0.5})[:, 0]
    assert np.abs(res.signal("plant.x") - ref).max() <= GLOBAL_ERROR_PER_TOLERANCE * TOLERANCE
    # the gain reads x at the same tick (Gauss-Seidel in dependency order): y = k*x exactly
    np.testing.assert_array_equal(res.signal("amp.y"), k * res.signal("plant.x"))
    np.testing.assert_allclose(res.signal("plant.x"), np.exp(-0.5 * res.time), rtol=0,
                               atol=GLOBAL_ERROR_PER_TOLERANCE * TOLERANCE)


@pytest.mark.parametrize("version", VERSIONS)
def test_an_fmu_with_both_interfaces_runs_co_simulation_unless_asked(version, tmp_path):
    shutil.copy(REFMUS / version / "BouncingBall.fmu", tmp_path / "ball.fmu")
    stop, h = 3.0, 0.01
    data = scenario({"ball": {"fmu": "ball.fmu"}}, stop=stop, step=h, output={"variables": ["ball.h", "ball.v"]})
    assert check_scenario(write(tmp_path, data)).components[0].interface == "co-simulation"
    data["components"]["ball"].update(interface="model-exchange", tolerance=TOLERANCE)
    assert check_scenario(write(tmp_path, data)).components[0].interface == "model-exchange"
    res = run_scenario(write(tmp_path, data))
    assert res.ok, res.error
    r = fmpy.simulate_fmu(str(tmp_path / "ball.fmu"), fmi_type="ModelExchange", stop_time=stop, output_interval=h,
                          output=["h", "v"], record_events=True, relative_tolerance=TOLERANCE)
    same = np.flatnonzero(np.diff(r["time"]) == 0)
    events = r["time"][same][(r["v"][same] < 0) & (r["v"][same + 1] > 0)]
    v, t = res.signal("ball.v"), res.time
    bounces = t[1:][(v[:-1] < 0) & (v[1:] > 0)]
    assert len(events) >= 5 and len(bounces) == len(events)
    lag = bounces - events
    assert np.all(lag >= -1e-12) and np.all(lag <= h * (1 + 1e-9)), lag


def test_euler_blowing_up_is_reported_with_the_component_and_the_time(tmp_path):
    # x' = -k x with k = 1000 and one Euler step of 0.01 s per tick: x grows by -9 per step
    fmu = _me_only(tmp_path, "fmi2", "Dahlquist")
    data = scenario({"plant": {"fmu": fmu, "solver": "euler", "parameters": {"k": 1000.0}}}, stop=10.0, step=0.01)
    res = run_scenario(write(tmp_path, data))
    assert not res.ok
    # the derivative -k x overflows one step before x does (issue 24: named with its state)
    assert res.error.component == "plant" and res.error.variable == "der(x)"
    assert 0 < res.error.time < 10.0
    assert "the derivative der(x) (of the state x) is -inf (NaN/Inf)" in res.error.message


# -- check ------------------------------------------------------------------------------------
def _problems(tmp_path: Path, comp: dict, fmus_built=None) -> list[str]:
    with pytest.raises(ScenarioError) as ei:
        check_scenario(write(tmp_path, scenario({"x": comp}, stop=1.0, step=0.1)))
    return ei.value.problems


def test_check_refuses_an_unknown_interface_listing_the_choices(tmp_path):
    shutil.copy(REFMUS / "fmi2" / "Dahlquist.fmu", tmp_path / "d.fmu")
    p = _problems(tmp_path, {"fmu": "d.fmu", "interface": "me"})
    assert p == ["[components.x].interface: expected one of 'co-simulation', 'model-exchange', got 'me'"]


def test_check_refuses_model_exchange_for_an_fmu_that_only_co_simulates(tmp_path, fmus_built):
    p = _problems(tmp_path, {"fmu": "gain", "interface": "model-exchange", "inputs": {"u": 1.0}})
    assert p == ["[components.x].interface: gain.fmu does not offer model-exchange (it offers co-simulation)"]


def test_check_refuses_an_unknown_solver_listing_the_choices(tmp_path):
    fmu = _me_only(tmp_path, "fmi2", "Dahlquist")
    p = _problems(tmp_path, {"fmu": fmu, "solver": "rk45"})
    assert p == ["[components.x].solver: expected one of 'cvode', 'euler', got 'rk45'"]


@pytest.mark.parametrize("key,value,match", [
    ("tolerance", 0.0, "[components.x].tolerance: expected a relative tolerance in (0, 1), got 0.0"),
    ("tolerance", "1e-6", "[components.x].tolerance: expected a relative tolerance in (0, 1), got '1e-6'"),
    ("max_step", -0.1, "[components.x].max_step: expected a finite step > 0 s, got -0.1"),
])
def test_check_refuses_a_bad_tolerance_or_max_step(tmp_path, key, value, match):
    fmu = _me_only(tmp_path, "fmi3", "VanDerPol")
    assert _problems(tmp_path, {"fmu": fmu, key: value}) == [match]


def test_check_refuses_solver_keys_on_a_co_simulation_component(tmp_path):
    shutil.copy(REFMUS / "fmi2" / "Dahlquist.fmu", tmp_path / "d.fmu")
    p = _problems(tmp_path, {"fmu": "d.fmu", "solver": "euler", "max_step": 0.01})
    assert p == ['[components.x]: solver, max_step apply to a model-exchange component, and d.fmu runs as '
                 'co-simulation here (set interface = "model-exchange" to integrate it with the master\'s solver)']


def test_check_refuses_state_save_restore_of_a_model_exchange_component(tmp_path):
    fmu = _me_only(tmp_path, "fmi2", "Dahlquist")
    p = _problems(tmp_path, {"fmu": fmu, "needs_state": True})
    assert p == ["x: [components.x].needs_state = true needs FMU state save/restore, which this master does not "
                 "offer for a model-exchange component (its solver's state is not saved)"]


def test_an_ssp_export_keeps_the_model_exchange_interface(tmp_path):
    from orchestration.exchange.ssp_write import export_ssp

    shutil.copy(REFMUS / "fmi2" / "BouncingBall.fmu", tmp_path / "ball.fmu")
    data = scenario({"ball": {"fmu": "ball.fmu", "interface": "model-exchange"}}, stop=1.0, step=0.01)
    ssp = export_ssp(write(tmp_path, data), tmp_path / "ball.ssp")
    with zipfile.ZipFile(ssp) as z:
        assert 'implementation="ModelExchange"' in z.read("SystemStructure.ssd").decode()
    assert check_scenario(ssp).components[0].interface == "model-exchange"


def test_set_memory_gives_tick_0_the_values_of_initialisation_and_later_operations_their_own():
    """Until the slot's first step an operation starts from what initialisation mode set (in any
    batches); one first called after it starts empty, so its first values are set (the later
    ticks' own operations keep their tick-1 input event, which CVode's results depend on)."""
    from orchestration.fmi.me_slot import _SetMemory

    memory = _SetMemory(["a", "b", "c"])
    memory.tracker(["a"])(np.array([1.0]))               # initialisation mode, in two batches
    memory.tracker(["b", "c"])(np.array([2.0, -0.0]))
    tick0 = memory.tracker(["a", "b"])
    later = memory.tracker(["a", "b"])
    assert not tick0(np.array([1.0, 2.0]))
    assert memory.tracker(["c"])(np.array([0.0]))        # -0.0 and 0.0 differ, byte for byte
    memory.initial = False                               # the first step
    assert later(np.array([1.0, 2.0]))
    assert not later(np.array([1.0, 2.0]))
    assert tick0(np.array([1.0, 3.0])) and not tick0(np.array([1.0, 3.0]))
    nan = np.array([np.nan, 2.0])
    assert later(nan) and not later(nan.copy())
