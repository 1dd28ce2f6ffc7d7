"""The consistent start: in initialisation mode every connected input gets its source's value, in
dependency order, in Gauss-Seidel and Jacobi alike, FMU and no-FMI alike (master/initialisation.py)."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from orchestration import check_scenario, run_scenario
from orchestration.master.api import check_loaded
from orchestration.master.scenario import load_raw

from .helpers import scenario, write

pytestmark = pytest.mark.fmu
PROJECT = Path(__file__).resolve().parents[2]


def _chain(algorithm: str, **extra) -> dict:
    """A constant 1 through a gain of 4 and a +-2 saturation into a lag (T = 0.5 s, K = 1): not at
    rest at t0, since every input's start value is 0."""
    return scenario({"src": {"fmu": "constant", "parameters": {"value": 1.0}},
                     "amp": {"fmu": "gain", "parameters": {"k": 4.0}},
                     "sat": {"fmu": "saturation_1", "parameters": {"lower": [-2.0], "upper": [2.0]}},
                     "plant": {"fmu": "lag", "parameters": {"T": 0.5, "K": 1.0}}},
                    [("src.y", "amp.u"), ("amp.y", "sat.u"), ("sat.y", "plant.u")],
                    stop=0.1, step=0.01, algorithm=algorithm, **extra)


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_the_first_row_holds_every_output_of_a_consistent_start(fmus_built, tmp_path, algorithm):
    path = write(tmp_path, _chain(algorithm))
    runs = [run_scenario(path, no_fmi=no_fmi) for no_fmi in (False, True)]
    for res in runs:
        assert res.ok, res.error
        # not the 0 that the start inputs give: the gain read the constant in initialisation mode
        assert res.signal("amp.y")[0] == 4.0
        assert res.signal("sat.y")[0] == 2.0 and res.signal("sat.delta")[0] == -2.0
        # and the lag's first step saw its consistent input, u = 2
        assert res.signal("plant.y")[1] == pytest.approx(2.0 * (1.0 - math.exp(-0.01 / 0.5)), rel=1e-13)
    assert np.array_equal(runs[0].table, runs[1].table)


def test_jacobi_still_delays_each_edge_by_one_tick_after_the_start(fmus_built, tmp_path):
    """The consistent start changes the values at t0, not the exchange: with the source switching
    from 0 to 1 at t = 0.05 s, the gain sees it one tick later in Jacobi than in Gauss-Seidel."""
    rows = {}
    for algorithm in ("jacobi", "gauss-seidel"):
        d = _chain(algorithm)
        d["components"]["src"] = {"fmu": "step", "parameters": {"t_step": 0.05, "y0": 0.0, "y1": 1.0}}
        res = run_scenario(write(tmp_path, d, f"{algorithm}.toml"))
        assert res.ok, res.error
        rows[algorithm] = res.signal("amp.y")
    np.testing.assert_array_equal(rows["gauss-seidel"][5:7], [4.0, 4.0])
    np.testing.assert_array_equal(rows["jacobi"][5:7], [0.0, 4.0])


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_a_delayed_edge_gives_its_initial_value_in_initialisation_mode(fmus_built, tmp_path, algorithm):
    d = scenario({"src": {"fmu": "constant", "parameters": {"value": 1.0}},
                  "err": {"fmu": "sum", "parameters": {"k1": 1.0, "k2": -1.0}},
                  "plant": {"fmu": "lag", "parameters": {"T": 0.5, "K": 1.0}}},
                 [("src.y", "err.u1"), ("plant.y", "err.u2", {"delay": 1, "initial": 0.25}), ("err.y", "plant.u")],
                 stop=0.05, step=0.01, algorithm=algorithm)
    for no_fmi in (False, True):
        res = run_scenario(write(tmp_path, d), no_fmi=no_fmi)
        assert res.ok, res.error
        assert res.signal("err.y")[0] == 0.75


SHIPPED = sorted(p for p in (PROJECT / "scenarios").rglob("*.toml") if p.parent.name != "sweeps")


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_initialisation_sets_every_input_once_after_reading_its_source(algorithm):
    for path in SHIPPED:
        problems: list[str] = []
        scen = dataclasses.replace(load_raw(path, problems), algorithm=algorithm)
        st = check_loaded(scen, problems, path, no_fmi=True)
        assert _initial_order_problems(st) == [], path
        if algorithm == "gauss-seidel":   # the tick's phase A, then its late sets
            assert st.init_ops == st.phase_a + [(i, "set", names) for i, names in st.phase_b if names]


def test_the_order_check_finds_an_input_set_before_its_source_is_read(tmp_path):
    st = check_scenario(write(tmp_path, _chain("jacobi")), no_fmi=True)
    assert _initial_order_problems(st) == []
    st.init_ops = st.init_ops[::-1]
    assert "amp.u set before src.y was read" in _initial_order_problems(st)


def _initial_order_problems(st) -> list[str]:
    """Everything wrong with ``st.init_ops``: an input set twice or never, an input set before
    the output that drives it was read, an output read before an input it depends on was set."""
    problems, done_get, done_set = [], set(), set()
    for ci, kind, names in st.init_ops:
        cs = st.components[ci]
        for n in names:
            if kind == "set":
                src = cs.inputs[n]
                if (ci, n) in done_set:
                    problems.append(f"{cs.name}.{n} set twice")
                if src.kind == "output" and (src.comp, src.var) not in done_get:
                    problems.append(f"{cs.name}.{n} set before {st.components[src.comp].name}.{src.var} was read")
                done_set.add((ci, n))
            else:
                deps = cs.itf.output_deps.get(n)
                deps = [v.name for v in cs.itf.of("input")] if deps is None else deps
                problems += [f"{cs.name}.{n} read before {cs.name}.{d} was set" for d in deps
                             if d in cs.inputs and (ci, d) not in done_set]
                done_get.add((ci, n))
    problems += [f"{cs.name}.{n} never set" for ci, cs in enumerate(st.components) for n in cs.inputs
                 if (ci, n) not in done_set]
    problems += [f"{cs.name}.{n} never read" for ci, cs in enumerate(st.components) for n in cs.outputs
                 if (ci, n) not in done_get]
    return problems


@pytest.mark.parametrize("no_fmi", [False, True])
def test_a_non_finite_output_in_initialisation_mode_stops_the_run_there(fmus_built, tmp_path, no_fmi):
    d = scenario({"src": {"fmu": "constant", "parameters": {"value": 1e308}},
                  "amp": {"fmu": "gain", "parameters": {"k": 10.0}}},
                 [("src.y", "amp.u")], stop=0.1, step=0.01, algorithm="jacobi")
    res = run_scenario(write(tmp_path, d), no_fmi=no_fmi)
    assert not res.ok and res.error.component == "amp" and res.error.variable == "y"
    assert res.error.time == 0.0 and "inf (NaN/Inf) in initialisation mode" in res.error.message
    assert len(res.time) == 0


@pytest.mark.parametrize("no_fmi", [False, True])
def test_a_transformed_connection_gives_its_transformed_value_in_initialisation_mode(fmus_built, tmp_path, no_fmi):
    d = _chain("jacobi")
    d["connections"][0].update(factor=0.25, offset=0.125)    # amp.u reads 0.25 * 1 + 0.125
    res = run_scenario(write(tmp_path, d), no_fmi=no_fmi)
    assert res.ok, res.error
    assert res.signal("amp.y")[0] == 1.5 and res.signal("sat.y")[0] == 1.5
