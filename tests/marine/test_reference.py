"""The two reference scenarios reproduce PythonVehicleSimulator (commit c717e073, May 2025; main.py
cases 7 and 3 through its ``simulate`` loop): eta and nu every second over 200 s to 1 % of each
signal's range, the final state to 1e-3 (tests/marine/data/README.md says where the data came
from). The no-FMI runs are the full 200 s; the FMU runs a shorter horizon and must agree with the
no-FMI run bit for bit."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from components.vessels.metrics import FINAL_TOL, agreement, read_reference
from orchestration import run_scenario

ROOT = Path(__file__).resolve().parents[2]
DATA = Path(__file__).resolve().parent / "data"
CASES = {"supply_dp": 6, "otter_heading": 2}     # scenario stem -> number of propellers
FMU_HORIZON = 40.0                                # s
TOL_FMU = 0.0                                     # FMU and no-FMI runs are the same arithmetic
TOL_TIGHT = 1e-6                                  # what the Euler runs actually reach (margin of 1e4+)


def _scenario(stem: str) -> Path:
    return ROOT / "scenarios" / "marine" / f"{stem}.toml"


def _ours(res, k):
    return np.hstack([res.signal("vessel.eta"), res.signal("vessel.nu"), res.signal("vessel.n")])


def _reference(stem, k):
    names, rows = read_reference(DATA / f"pvs_{stem}.csv")
    cols = [names.index(n) for n in [f"eta{i}" for i in range(1, 7)] + [f"nu{i}" for i in range(1, 7)]
            + [f"n{i}" for i in range(1, k + 1)]]
    return [names[c] for c in cols], rows[:, 0], rows[:, cols]


@pytest.fixture(scope="module", params=sorted(CASES))
def euler_run(request):
    stem = request.param
    res = run_scenario(_scenario(stem), no_fmi=True)
    assert res.ok, res.error
    return stem, res


def test_reproduces_python_vehicle_simulator(euler_run):
    stem, res = euler_run
    k = CASES[stem]
    names, t_ref, ref = _reference(stem, k)
    assert t_ref[-1] == 200.0 and len(t_ref) == 201
    rows = agreement(names, res.time, _ours(res, k), t_ref, ref)
    bad = [r for r in rows if not r.ok]
    assert not bad, bad
    # the margin is wide: the update order is the simulator's, only the rounding differs
    assert max(r.max_error for r in rows) <= TOL_TIGHT, rows


def test_final_state_to_1e_3(euler_run):
    stem, res = euler_run
    names, t_ref, ref = _reference(stem, CASES[stem])
    final = _ours(res, CASES[stem])[-1, :12]
    assert res.time[-1] == pytest.approx(200.0)
    assert np.max(np.abs(final - ref[-1, :12])) <= FINAL_TOL


def test_the_check_fails_on_a_changed_scenario():
    """The oracle is not vacuous: RK4 instead of the simulator's Euler is off by more than 1 %
    of a signal's range on the Otter (its fast propeller lag and yaw), and the DP vessel with a
    slower filter misses the supply vessel's reference."""
    for stem, override in (("otter_heading", {"vessel.integrator": "rk4"}), ("supply_dp", {"dp.filter_factor": 6.0})):
        res = run_scenario(_scenario(stem), no_fmi=True, overrides=override, stop=30.0)
        assert res.ok, res.error
        names, t_ref, ref = _reference(stem, CASES[stem])
        rows = agreement(names, res.time, _ours(res, CASES[stem]), t_ref, ref)
        assert any(not r.ok for r in rows), (stem, override)


@pytest.mark.fmu
@pytest.mark.parametrize("stem", sorted(CASES))
def test_fmus_agree_with_no_fmi_and_the_reference(fmus_built, stem):
    fmu = run_scenario(_scenario(stem), no_fmi=False, stop=FMU_HORIZON)
    assert fmu.ok, fmu.error
    py = run_scenario(_scenario(stem), no_fmi=True, stop=FMU_HORIZON)
    assert fmu.columns == py.columns
    assert np.max(np.abs(fmu.table - py.table)) <= TOL_FMU
    names, t_ref, ref = _reference(stem, CASES[stem])
    rows = agreement(names, fmu.time, _ours(fmu, CASES[stem]), t_ref, ref)
    assert all(r.ok for r in rows), rows


def test_check_refuses_a_bad_integrator_with_the_blocks_message(capsys):
    from orchestration.cli import main

    assert main(["check", str(_scenario("supply_dp")), "--no-fmi", "--set", "vessel.integrator=\"heun\""]) == 2
    assert "integrator: expected 'rk4' or 'euler', got 'heun'" in capsys.readouterr().err
