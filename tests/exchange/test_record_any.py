"""Recording any variable (issue 25): locals, inputs, parameters and FMI 3 array elements beside
the outputs, on the C loop, the Python loop and without FMI, each against an independent value:
a local against its defining equation, an input against the output that drives it, a parameter
against the value the scenario sets."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from orchestration import run_scenario
from orchestration.cli import main
from orchestration.errors import ScenarioError
from orchestration.master.api import check_scenario

from tests.core.helpers import scenario, write

REFMUS = Path(__file__).resolve().parents[1] / "data" / "refmus"
LOOPS = ["c", "python"]


def _copy(tmp_path: Path, version: str, model: str) -> str:
    shutil.copy(REFMUS / version / f"{model}.fmu", tmp_path / f"{model}.fmu")
    return f"{model}.fmu"


def _problems(path: Path, **kw) -> str:
    with pytest.raises(ScenarioError) as ei:
        check_scenario(path, **kw)
    return "\n".join(ei.value.problems)


@pytest.mark.parametrize("loop", LOOPS + ["isolated", "model-exchange"])
def test_a_local_and_a_parameter_as_set_are_recorded(tmp_path, monkeypatch, loop):
    monkeypatch.setenv("MARINE_FMU_LOOP", "c" if loop in ("isolated", "model-exchange") else loop)
    dq = _copy(tmp_path, "fmi2", "Dahlquist")
    comp = {"fmu": dq, "parameters": {"k": 2.5}} | ({"interface": "model-exchange"} if loop == "model-exchange" else {})
    p = write(tmp_path, scenario({"dq": comp}, stop=1.0, step=0.1,
                                 output={"variables": ["dq.x", "dq.der(x)", "dq.k"]}))
    res = run_scenario(p, isolate=loop == "isolated")
    assert res.ok, res.error
    x = res.signal("dq.x")
    np.testing.assert_array_equal(res.signal("dq.k"), np.full(len(x), 2.5))
    np.testing.assert_array_equal(res.signal("dq.der(x)"), -2.5 * x)     # der(x) = -k x, as the FMU computes it
    assert x[0] == 1.0 and 0 < x[-1] < 1


def _step_lag(conn: dict) -> dict:
    comps = {"src": {"fmu": "step", "parameters": {"t_step": 0.3, "y0": 0.25, "y1": 1.0}},
             "plant": {"fmu": "lag", "parameters": {"T": 0.5, "K": 1.0}}}
    return scenario(comps, [("src.y", "plant.u", conn)], stop=1.0, step=0.01,
                    output={"variables": ["src.y", "plant.u", "plant.y", "plant.T"]})


@pytest.mark.parametrize("loop", LOOPS + ["no-fmi"])
@pytest.mark.parametrize("conn", [{}, {"factor": 2.0, "offset": 0.5}, {"delay": 1, "initial": 3.0},
                                  {"delay": 1, "initial": 3.0, "factor": -1.0, "offset": 0.0}],
                         ids=["direct", "transformed", "delayed", "delayed-transformed"])
def test_a_connected_input_is_recorded_as_the_value_the_master_sets(fmus_built, tmp_path, monkeypatch, loop, conn):
    monkeypatch.setenv("MARINE_FMU_LOOP", "python" if loop == "no-fmi" else loop)
    res = run_scenario(write(tmp_path, _step_lag(conn)), no_fmi=loop == "no-fmi")
    assert res.ok, res.error
    y = res.signal("src.y")
    want = y * conn.get("factor", 1.0) + conn.get("offset", 0.0)
    if conn.get("delay"):
        want = np.concatenate([[conn["initial"]], want[:-1]])   # the initial value is read as given
    np.testing.assert_array_equal(res.signal("plant.u"), want)
    np.testing.assert_array_equal(res.signal("plant.T"), np.full(len(y), 0.5))
    assert res.structure.column_names()[1] == "plant.u"
    if loop == "c":
        assert res.loop == "c" and res.loop_callbacks is None   # the copies and gets are the plan's own calls


@pytest.mark.parametrize("loop", LOOPS)
def test_an_array_element_of_a_local_and_an_unconnected_input(tmp_path, monkeypatch, loop):
    monkeypatch.setenv("MARINE_FMU_LOOP", loop)
    ss = _copy(tmp_path, "fmi3", "StateSpace")
    p = write(tmp_path, scenario({"ss": ss}, stop=1.0, step=0.125,
                                 output={"variables": ["ss.y[2]", "ss.x[2]", "ss.u[2]", "ss.x0"]}))
    st = check_scenario(p)
    assert st.column_names() == ["ss.y[2]", "ss.x[2]", "ss.u[2]", "ss.x0[1]", "ss.x0[2]", "ss.x0[3]"]
    res = run_scenario(p)
    assert res.ok, res.error
    u2 = res.signal("ss.u[2]")
    np.testing.assert_array_equal(u2, np.full(len(u2), 2.0))           # its start value: nothing sets it
    # y = C x + D u with C = D = I: the local state is the output less the input
    np.testing.assert_allclose(res.signal("ss.x[2]"), res.signal("ss.y[2]") - 2.0, rtol=0, atol=1e-12)
    assert res.signal("ss.x[2]")[-1] > 1.0      # x' = x + u from 0: it grows
    np.testing.assert_array_equal(res.signal("ss.x0[3]"), np.zeros(len(u2)))


def test_no_fmi_records_a_parameter_and_an_input_left_at_its_default(fmus_built, tmp_path):
    d = scenario({"plant": {"fmu": "lag", "parameters": {"T": 0.5, "K": 3.0}}}, stop=0.1, step=0.01,
                 output={"variables": ["plant.y", "plant.K", "plant.u"]})
    d["components"]["plant"]["inputs"] = {"u": 1.5}
    a, b = (run_scenario(write(tmp_path, d), no_fmi=nf) for nf in (True, False))
    for res in (a, b):
        assert res.ok, res.error
        np.testing.assert_array_equal(res.signal("plant.K"), 3.0)
        np.testing.assert_array_equal(res.signal("plant.u"), 1.5)
    np.testing.assert_array_equal(a.table, b.table)


def test_record_adds_to_the_default_outputs(fmus_built, tmp_path):
    p = write(tmp_path, _step_lag({}) | {"output": {}})
    st = check_scenario(p, record=["plant.u", "plant.K"])
    assert st.column_names() == ["src.y", "plant.y", "plant.u", "plant.K [1]"]   # with its unit
    out = tmp_path / "out"
    assert main(["run", str(p), "--out", str(out), "--no-plot", "-q", "--record", "plant.u"]) == 0
    header = (out / "scen.csv").read_text().splitlines()[0]
    assert header.split(",")[-1].startswith("plant.u")


def test_unknown_and_unrecordable_names_are_refused_with_hints(fmus_built, tmp_path):
    dq = _copy(tmp_path, "fmi2", "Dahlquist")
    p = write(tmp_path, scenario({"dq": dq}, stop=1.0, step=0.1, output={"variables": ["dq.der(y)", "dq.time",
                                                                                        "dqq.x"]}))
    msg = _problems(p)
    assert "[output].variables: dq has no variable 'der(y)' (did you mean 'der(x)'?); its outputs: x" in msg
    assert "[output].variables: dq.time is the independent variable: time is the first column" in msg
    assert "[output].variables: unknown component 'dqq' (did you mean 'dq'?)" in msg
    with pytest.raises(ScenarioError, match=r"--record: 'x' is not of the form 'component.variable'"):
        check_scenario(p, record=["x"])
    ok = write(tmp_path, scenario({"dq": dq}, stop=1.0, step=0.1), "ok.toml")
    with pytest.raises(ScenarioError, match=r"--record: dq has no variable 'kk' \(did you mean 'k'\?\); its outputs: x"):
        check_scenario(ok, record=["dq.kk"])
