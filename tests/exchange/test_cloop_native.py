"""The C tick loop on native FMUs (C stand-ins compiled with gcc): bit for bit the Python loop's
results, the GIL released where every FMU is native, a stuck native doStep still ended by the
time budget with every row before it on disk."""
from __future__ import annotations

import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from orchestration import toml_read
from orchestration.errors import EXIT_FAIL
from orchestration.master import cloop
from orchestration.master.recorder import read_csv
from tests.core.helpers import budget_to_reach, scenario, write
from tests.core.test_cloop import assert_same, both

from .cfmu import build_hanging_lag, build_pctrl

pytestmark = [pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc to build the C test FMUs"),
              pytest.mark.skipif(cloop.plan_module() is None, reason="the C loop module was not compiled")]
PROJECT = Path(__file__).resolve().parents[2]
WAIT_S = 120.0


def native_loop(d: Path, c_fmu_dir: Path, **sim) -> Path:
    """The 3-FMU loop of `make bench` (case native; a larger reference here, so that the saturation
    acts): C lag, C P controller + sine, C saturation."""
    build_pctrl(d)
    for f in ("lag_c.fmu", "saturation_1_c.fmu"):
        shutil.copy(c_fmu_dir / f, d)
    data = scenario({"plant": {"fmu": "lag_c.fmu", "parameters": {"T": 0.5, "K": 1.0}},
                     "ctrl": {"fmu": "pctrl_c.fmu", "parameters": {"kp": 4.0, "a": 2.0, "w": 3.0}},
                     "sat": {"fmu": "saturation_1_c.fmu", "parameters": {"lower[1]": -2.0, "upper[1]": 2.0}}},
                    [("plant.y", "ctrl.y"), ("ctrl.u", "sat.u"), ("sat.y", "plant.u")],
                    output={"variables": ["plant.y", "ctrl.u", "sat.y", "sat.delta"], "interval": 10}, **sim)
    return write(d, data)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_native_loop_is_bit_identical_in_c_and_in_python(c_fmu_dir, tmp_path, monkeypatch, algorithm):
    a, b = both(monkeypatch, native_loop(tmp_path, c_fmu_dir, stop=3.0, step=0.001, algorithm=algorithm))
    assert a.ok and a.table.shape == (301, 5)
    assert np.abs(a.signal("sat.y")).max() == 2.0        # the saturation is reached: every branch runs
    assert_same(a, b)


@pytest.mark.parametrize("transformed", [False, True])
def test_a_native_only_plan_releases_the_gil_for_its_chunks(c_fmu_dir, tmp_path, monkeypatch, transformed):
    """Every FMU native: the plan releases the GIL once per chunk (PythonFMU FMUs would need it),
    also with a factor/offset, which C computes without the GIL."""
    from orchestration.master.api import check_scenario
    from orchestration.master.execution import Execution, horizon

    monkeypatch.setenv("MARINE_FMU_LOOP", "c")
    seen = []
    orig = cloop.CTicks.__init__

    def spy(self, *args, **kw):
        orig(self, *args, **kw)
        seen.append([pc.hold_gil for pc in self.calls])
    monkeypatch.setattr(cloop.CTicks, "__init__", spy)
    path = native_loop(tmp_path, c_fmu_dir, stop=0.1, step=0.001)
    if transformed:
        data = toml_read.loads(path.read_text())
        data["connections"][2].update(factor=1.1, offset=-0.02)
        path = write(tmp_path, data, "transformed.toml")
    st = check_scenario(path)
    t_stop, n = horizon(st)
    assert Execution(st, n, t_stop).run().error is None
    assert seen and seen[0] and not any(seen[0])
    assert len(seen[0]) == 9 + transformed          # 3 gets, 3 sets, 3 steps (+ the factor/offset)


def test_a_stuck_native_do_step_in_a_native_only_plan_is_ended_with_every_row(tmp_path):
    """The C loop holds no GIL while the doStep hangs: the watchdog runs, delivers the rows the
    loop recorded in its current chunk, and ends the process."""
    build_hanging_lag(tmp_path)
    data = scenario({"plant": {"fmu": "lag_hang.fmu", "parameters": {"T": 0.5, "t_hang": 0.5005},
                               "inputs": {"u": 1.0}}}, stop=10.0, step=0.001, output={"interval": 1})
    scen, out = write(tmp_path, data), tmp_path / "out"
    budget = budget_to_reach(scen, 0.5, tmp_path / "probe", 6)   # room to reach the hang on a loaded machine
    proc = subprocess.Popen([sys.executable, "-m", "orchestration", "run", str(scen), "--out", str(out), "--no-plot",
                             "-q", "--timeout", str(budget)], cwd=PROJECT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    _stdout, err = proc.communicate(timeout=WAIT_S)
    assert proc.returncode == EXIT_FAIL, err
    assert "plant in fmi2DoStep did not return" in err and "results up to t = 0.501 s are on disk" in err, err
    _cols, data = read_csv(out / "scen.csv.partial")
    assert data.shape[0] == 502 and data[-1, 0] == pytest.approx(0.501)


def test_native_fmus_beside_a_python_operation_hold_the_gil_only_where_it_is_needed(c_fmu_dir, tmp_path,
                                                                                    monkeypatch):
    """The native loop plus a model-exchange component (called back from C as its Python
    closures): the plan keeps the GIL for the chunk, gives it up around each native call and holds
    it around each Python one; the results are the Python loop's to the bit."""
    from orchestration.fmi.calls import PYTHON, PYTHON_STEP

    from .test_cloop_coverage import _me_only

    path = native_loop(tmp_path, c_fmu_dir, stop=1.0, step=0.001)
    data = toml_read.loads(path.read_text())
    data["components"]["decay"] = {"fmu": _me_only(tmp_path, "fmi2", "Dahlquist"), "parameters": {"k": 2.0}}
    data["output"]["variables"].append("decay.x")
    seen = []
    orig = cloop.CTicks.__init__

    def spy(self, *args, **kw):
        orig(self, *args, **kw)
        seen.append([(pc.kind in (PYTHON, PYTHON_STEP), pc.hold_gil) for pc in self.calls])
    monkeypatch.setattr(cloop.CTicks, "__init__", spy)
    a, b = both(monkeypatch, write(tmp_path, data, "mixed.toml"))
    assert a.ok and a.table.shape == (101, 6)
    assert_same(a, b)
    calls = seen[0]
    assert {g for py, g in calls if py} == {True} and {g for py, g in calls if not py} == {False}
    np.testing.assert_allclose(b.signal("decay.x"), np.exp(-2.0 * b.time), rtol=0, atol=1e-4)
