"""Model Exchange FMUs stepped by orchestration.fmi.model_exchange, against FMPy's own ME loop.

The Modelica Reference FMUs (tests/data/refmus, FMI 2.0 and 3.0) are integrated by our
``ModelExchangeFmu.do_step`` one communication step at a time and by
``fmpy.simulate_fmu(fmi_type="ModelExchange")`` in one go, on the same output grid:

* with FMPy's own CVode settings (its ``maxStep = (stop - start)/50``) the two are the same
  computation, so they agree to round-off (``SAME_SOLVER``);
* with our defaults (no step cap) they are two runs of a solver with relative tolerance ``tol``,
  so they agree within the global error that tolerance allows (``GLOBAL_ERROR_PER_TOLERANCE``),
  as does Dahlquist's exact solution exp(-k t);
* BouncingBall's bounces (state events) fall in the output step of FMPy's event times, and
  Stair's counter (time events) is equal at every point, with either solver;
* explicit Euler equals FMPy's Euler step for step.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from orchestration.errors import SimulationError
from orchestration.fmi.archive import safe_extract
from orchestration.fmi.model_exchange import (ModelExchangeFmu, ModelTerminated, SolverSettings,
                                              SolverSettingsError)

fmpy = pytest.importorskip("fmpy")

REFMUS = Path(__file__).resolve().parents[1] / "data" / "refmus"
VERSIONS = ("fmi2", "fmi3")

SAME_SOLVER = 1e-12                 # same CVode, same settings: only rounding differs (relative)
TOLERANCE = 1e-6                    # CVode relative tolerance of the tolerance tests
# A variable-step solver controls the local error per step; the global error over a run is
# commonly up to an order of magnitude above the tolerance.
GLOBAL_ERROR_PER_TOLERANCE = 10.0
EULER_SAME = 1e-13                  # the same explicit Euler steps as FMPy's (absolute)


def _md(path: Path):
    return fmpy.read_model_description(str(path))


def _run(path: Path, names: list[str], stop: float, h: float, tmp_path: Path, **settings) -> np.ndarray:
    """(rows, len(names)) values at t = k*h, k = 0..stop/h, stepped through do_step."""
    m = ModelExchangeFmu(_md(path), str(safe_extract(path, tmp_path / f"x_{path.parent.name}_{path.stem}")),
                         path.stem, SolverSettings(**settings))
    try:
        m.initialize(0.0, stop)
        n = int(round(stop / h))
        rows = []
        for k in range(n + 1):
            rows.append(m.get_values(names, k * h))
            if k < n:
                m.do_step(k * h, h)
        return np.array(rows, dtype=float)
    finally:
        m.close()


def _reference(path: Path, names: list[str], stop: float, h: float, **kw) -> np.ndarray:
    r = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=stop, output_interval=h, output=names,
                          record_events=False, **kw)
    np.testing.assert_allclose(r["time"], np.arange(len(r)) * h, rtol=0, atol=1e-12)
    return np.column_stack([r[n] for n in names]).astype(float)


def model_exchange_only(src: Path, dst: Path) -> Path:
    """A copy of an FMU without its <CoSimulation> element: it then offers Model Exchange only."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                root = ET.fromstring(data)
                cs = root.findall("CoSimulation")
                assert len(cs) == 1, f"{src.name}: expected one <CoSimulation> element, found {len(cs)}"
                root.remove(cs[0])
                data = ET.tostring(root, encoding="utf-8", xml_declaration=True)
            zout.writestr(item, data)
    return dst


CONTINUOUS = [("Dahlquist", ["x"], 10.0, 0.1), ("VanDerPol", ["x0", "x1"], 20.0, 0.01)]


# -- continuous models ------------------------------------------------------------------------
@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("model,names,stop,h", CONTINUOUS)
def test_same_cvode_settings_as_fmpy_give_fmpys_result(version, model, names, stop, h, tmp_path):
    path = REFMUS / version / f"{model}.fmu"
    ours = _run(path, names, stop, h, tmp_path, tolerance=TOLERANCE, max_step=stop / 50)
    ref = _reference(path, names, stop, h, relative_tolerance=TOLERANCE)
    np.testing.assert_allclose(ours, ref, rtol=SAME_SOLVER, atol=SAME_SOLVER)


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("model,names,stop,h", CONTINUOUS)
def test_default_cvode_agrees_with_fmpy_within_the_tolerance(version, model, names, stop, h, tmp_path):
    path = REFMUS / version / f"{model}.fmu"
    ours = _run(path, names, stop, h, tmp_path, tolerance=TOLERANCE)
    ref = _reference(path, names, stop, h, relative_tolerance=TOLERANCE)
    err = np.abs(ours - ref) / np.maximum(1.0, np.abs(ref))
    assert err.max() <= GLOBAL_ERROR_PER_TOLERANCE * TOLERANCE
    if model == "Dahlquist":   # x' = -k x, k = 1, x(0) = 1
        exact = np.exp(-np.arange(len(ours)) * h)
        assert np.abs(ours[:, 0] - exact).max() <= GLOBAL_ERROR_PER_TOLERANCE * TOLERANCE
    else:                      # and it oscillates: a limit cycle of amplitude about 2
        assert ours[:, 0].min() < -1.9 and ours[:, 0].max() > 1.9


@pytest.mark.parametrize("version", VERSIONS)
def test_euler_takes_fmpys_euler_steps(version, tmp_path):
    path = REFMUS / version / "VanDerPol.fmu"
    h, sub = 0.01, 0.001
    ours = _run(path, ["x0", "x1"], 5.0, h, tmp_path, solver="euler", max_step=sub)
    # FMPy's Euler steps from one output point to the next: sample it every Euler step
    ref = _reference(path, ["x0", "x1"], 5.0, sub, solver="Euler", step_size=sub)[::round(h / sub)]
    np.testing.assert_allclose(ours, ref, rtol=0, atol=EULER_SAME)


def test_euler_without_max_step_takes_one_step_per_communication_step(tmp_path):
    h = 0.1
    ours = _run(REFMUS / "fmi2" / "Dahlquist.fmu", ["x"], 1.0, h, tmp_path, solver="euler")
    np.testing.assert_allclose(ours[:, 0], (1 - h) ** np.arange(11), rtol=1e-14)


# -- events -----------------------------------------------------------------------------------
def _bounces(t: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Times where the velocity jumps from falling to rising (the first sample after a bounce)."""
    return t[1:][(v[:-1] < 0) & (v[1:] > 0)]


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("solver", ["cvode", "euler"])
def test_bouncing_ball_bounces_within_one_output_step_of_fmpys_events(version, solver, tmp_path):
    """CVode's roots against FMPy's CVode; Euler's sign changes (every 1 ms) against FMPy's Euler
    at the same 1 ms steps (Euler's own error moves the later bounces by more than 10 ms)."""
    path = REFMUS / version / "BouncingBall.fmu"
    h, stop, sub = 0.01, 3.0, 0.001
    if solver == "cvode":
        ours = _run(path, ["h", "v"], stop, h, tmp_path, tolerance=TOLERANCE)
        kw = dict(output_interval=h, relative_tolerance=TOLERANCE)
    else:
        ours = _run(path, ["h", "v"], stop, h, tmp_path, solver="euler", max_step=sub)
        kw = dict(output_interval=sub, solver="Euler", step_size=sub)
    r = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=stop, output=["h", "v"],
                          record_events=True, **kw)
    # an event appears as two rows at the same time, before and after the reinit of v
    same = np.flatnonzero(np.diff(r["time"]) == 0)
    events = r["time"][same][(r["v"][same] < 0) & (r["v"][same + 1] > 0)]
    t = np.arange(len(ours)) * h
    mine = _bounces(t, ours[:, 1])
    assert len(events) >= 5
    assert len(mine) == len(events)
    # each of our bounces shows up at the first output point at or after FMPy's event time
    lag = mine - events
    assert np.all(lag >= -1e-12) and np.all(lag <= h * (1 + 1e-9)), lag
    assert ours[:, 0].min() > -1e-3           # the ball never sinks through the floor


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("solver", ["cvode", "euler"])
def test_stair_counts_its_time_events_exactly_and_terminates_at_9_s(version, solver, tmp_path):
    path = REFMUS / version / "Stair.fmu"
    h = 0.2
    ref = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=10.0, output_interval=h,
                            record_events=False)
    m = ModelExchangeFmu(_md(path), str(safe_extract(path, tmp_path / "stair")), "stair", SolverSettings(solver=solver))
    try:
        m.initialize(0.0, 10.0)
        counts = []
        with pytest.raises(ModelTerminated, match=r"stair failed at t = 9 s: the model asked to end"):
            for k in range(51):
                counts.append(m.get_values(["counter"], k * h)[0])
                m.do_step(k * h, h)
    finally:
        m.close()
    # FMPy's loop stops at the same event; its last row is the point before it
    assert len(counts) == len(ref)
    assert counts == list(ref["counter"])
    assert counts[0] == 1 and counts[-1] == 9 and counts[5] == 2     # one step per second


def test_a_time_event_inside_a_communication_step_is_not_skipped(tmp_path):
    # steps of 0.7 s: the events at 1, 2, 3 s fall inside steps, not on communication points
    path = REFMUS / "fmi2" / "Stair.fmu"
    ours = _run(path, ["counter"], 2.8, 0.7, tmp_path)
    assert list(ours[:, 0]) == [1, 1, 2, 3, 3]     # t = 0, 0.7, 1.4, 2.1, 2.8: events at 1 and 2 s


# -- inputs -----------------------------------------------------------------------------------
@pytest.mark.parametrize("version", VERSIONS)
def test_inputs_are_set_at_once_and_held_over_the_step(version, tmp_path):
    path = REFMUS / version / "Feedthrough.fmu"
    md = _md(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    m = ModelExchangeFmu(md, str(safe_extract(path, tmp_path / "ft")), "ft")
    try:
        m.initialize(0.0, 1.0)
        # a continuous input (set in continuous-time mode) and a discrete one (set in event mode)
        m.set_real([vr["Float64_continuous_input"], vr["Float64_discrete_input"]], [2.5, -4.0])
        out = [vr["Float64_continuous_output"], vr["Float64_discrete_output"]]
        np.testing.assert_array_equal(m.get_real(out), [2.5, -4.0])
        for k in range(3):
            m.do_step(k * 0.1, 0.1)
            np.testing.assert_array_equal(m.get_real(out), [2.5, -4.0])
        m.set_real([vr["Float64_discrete_input"]], [7.0])
        np.testing.assert_array_equal(m.get_real(out), [2.5, 7.0])
    finally:
        m.close()


# -- an FMU that offers Model Exchange only ---------------------------------------------------
@pytest.mark.parametrize("version", VERSIONS)
def test_a_model_exchange_only_fmu_runs(version, tmp_path):
    path = model_exchange_only(REFMUS / version / "VanDerPol.fmu", tmp_path / "VanDerPol_me.fmu")
    md = _md(path)
    assert md.coSimulation is None and md.modelExchange is not None
    ours = _run(path, ["x0", "x1"], 20.0, 0.01, tmp_path, tolerance=TOLERANCE, max_step=20.0 / 50)
    ref = _reference(REFMUS / version / "VanDerPol.fmu", ["x0", "x1"], 20.0, 0.01, relative_tolerance=TOLERANCE)
    np.testing.assert_allclose(ours, ref, rtol=SAME_SOLVER, atol=SAME_SOLVER)


def test_a_co_simulation_only_fmu_is_refused_by_name(tmp_path):
    src = REFMUS / "fmi2" / "Dahlquist.fmu"
    md = _md(src)
    md.modelExchange = None
    with pytest.raises(SimulationError, match=r"plant failed at t = 0 s: this FMU does not offer Model Exchange"):
        ModelExchangeFmu(md, str(tmp_path), "plant")


# -- failures ---------------------------------------------------------------------------------
def test_a_failing_fmi_call_names_the_instance_and_the_time(tmp_path):
    path = REFMUS / "fmi2" / "BouncingBall.fmu"
    m = ModelExchangeFmu(_md(path), str(safe_extract(path, tmp_path / "bb")), "ball")
    try:
        m.initialize(0.0, 3.0)
        m.do_step(0.0, 0.25)
        # g is a fixed parameter: setting it after initialisation is an FMI error
        with pytest.raises(SimulationError, match=r"ball failed at t = 0\.25 s: setting g: "):
            m.set_values({"g": -1.0}, 0.25)
    finally:
        m.close()


def test_do_step_from_another_time_than_the_fmus_is_refused(tmp_path):
    path = REFMUS / "fmi2" / "Dahlquist.fmu"
    m = ModelExchangeFmu(_md(path), str(safe_extract(path, tmp_path / "d")), "d")
    try:
        m.initialize(0.0, 1.0)
        m.do_step(0.0, 0.1)
        with pytest.raises(SimulationError, match=r"d failed at t = 0\.3 s: do_step: expected the FMU's current "
                                                  r"time 0\.1 s, got 0\.3 s"):
            m.do_step(0.3, 0.1)
    finally:
        m.close()
    m.close()   # a second close does nothing


# -- settings ---------------------------------------------------------------------------------
def test_settings_default_to_cvode():
    s = SolverSettings()
    assert (s.solver, s.tolerance, s.max_step) == ("cvode", 1e-6, None)


def test_settings_refuse_an_unknown_solver_listing_the_choices():
    with pytest.raises(SolverSettingsError, match=r"solver: expected one of 'cvode', 'euler', got 'rk45'"):
        SolverSettings(solver="rk45")


@pytest.mark.parametrize("tol", [0.0, -1e-6, 1.0, math.nan, math.inf, True, "1e-6"])
def test_settings_refuse_a_tolerance_outside_0_1(tol):
    with pytest.raises(SolverSettingsError, match=r"tolerance: expected a relative tolerance in \(0, 1\), got "):
        SolverSettings(tolerance=tol)


@pytest.mark.parametrize("ms", [0.0, -0.1, math.inf, math.nan, False, "0.1"])
def test_settings_refuse_a_max_step_that_is_not_positive(ms):
    with pytest.raises(SolverSettingsError, match=r"max_step: expected a finite step > 0 s, got "):
        SolverSettings(max_step=ms)
