"""Every environment, actuator, guidance and sensor block in one scenario, through its FMU and
without FMI: the two runs agree bit for bit (the faces add nothing), with vector, integer and
Boolean parameters set from the scenario (issue 26)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from orchestration.master.api import run_scenario
from tests.core.helpers import scenario, write

pytestmark = pytest.mark.fmu


def _chain() -> dict:
    comps = {
        "current": {"fmu": "current", "parameters": {"V_mean": 0.5, "beta_mean": math.radians(20.0), "sigma_V": 0.05,
                                                     "mu_V": 0.02, "seed": 3}},
        "waves": {"fmu": "waves", "parameters": {"hs": 2.5, "omega_p": 0.6, "gamma": 3.3, "n_freq": 60, "n_dir": 3,
                                                 "drift": True, "seed": 4}},
        "wind": {"fmu": "wind", "parameters": {"U10": 12.0, "beta_w": math.radians(30.0), "gust": True, "seed": 5},
                 "inputs": {"nu": [0.1, 0.0, 0.0]}},
        "alloc": {"fmu": "allocation_qp", "parameters": {"f_max": [1e5, 1e5, 3e5, 3e5, 0.0, 0.0], "n_poly": 12}},
        "tunnel": {"fmu": "thruster", "parameters": {"K": 1e3, "alpha": math.pi / 2, "l_x": 30.0, "T_n": 1.0}},
        "azi": {"fmu": "azimuth_thruster", "parameters": {"K": 1e3, "l_x": -30.0, "l_y": -5.0, "n_max": 30.0}},
        "gnss": {"fmu": "gnss", "parameters": {"sigma": [0.3, 0.3], "p_loss": 0.05, "T_s": 0.5, "seed": 6}},
        "compass": {"fmu": "compass", "parameters": {"resolution": 0.001, "seed": 7}},
        "gyro": {"fmu": "gyro", "inputs": {"r": 0.01}},
        "ref": {"fmu": "setpoint_reference", "parameters": {"omega": [0.2, 0.2, 0.1]},
                "inputs": {"r": [4.0, 4.0, math.radians(50.0)]}},
        "delay": {"fmu": "transport_delay_3", "parameters": {"T": 0.3}},
        "obs": {"fmu": "passive_observer", "parameters": {"n_sub": 2}},
        "los": {"fmu": "los_guidance", "parameters": {"n_waypoints": 2, "Delta": 5.0}},
        "lag": {"fmu": "transport_delay", "parameters": {"T": 0.2, "y0": [1.0]}},
        "bank": {"fmu": "thruster_bank", "parameters": {"T_n": [1.0, 1.0, 2.0, 2.0, 1.0, 1.0]}},
    }
    conns = [
        ("compass.y", "waves.psi"), ("compass.y", "wind.psi"),
        ("wind.tau_wind", "alloc.tau_c", {"factor": -1.0}),
        ("alloc.n_c[1]", "tunnel.n_c"), ("alloc.n_c[3]", "azi.n_c"), ("alloc.alpha_c[3]", "azi.alpha_c"),
        ("waves.eta_wf[1]", "gnss.pos[1]"), ("waves.eta_wf[2]", "gnss.pos[2]"),
        ("ref.eta_d[3]", "compass.psi"),
        ("ref.eta_d", "delay.u"), ("delay.y", "obs.y"), ("alloc.tau", "obs.tau"), ("gnss.valid", "obs.valid"),
        ("ref.eta_d", "los.eta"), ("current.V_c", "lag.u"),
        ("alloc.n_c", "bank.n_c"), ("alloc.alpha_c", "bank.alpha_c"),
    ]
    return scenario(comps, conns, stop=20.0, step=0.1, output={"interval": 1})


def test_every_new_block_runs_through_its_fmu_as_without_fmi(fmus_built, tmp_path):
    path = write(tmp_path, _chain())
    a = run_scenario(path, no_fmi=False, fmu_dir=fmus_built, out_dir=tmp_path / "fmu")
    b = run_scenario(path, no_fmi=True, out_dir=tmp_path / "nofmi")
    assert a.ok, a.error
    assert b.ok, b.error
    assert a.columns == b.columns and len(a.columns) > 60
    np.testing.assert_array_equal(a.table, b.table)
    assert np.any(a.signal("gnss.valid") == 0.0) and np.all(a.signal("alloc.feasible") == 1.0)
    assert a.signal("ref.eta_d[1]")[-1] > 1.0 and a.signal("wind.V_w").std() > 0.0


def test_the_supply_vessel_takes_the_wind_load_through_tau_ext_in_its_fmu_as_without_fmi(fmus_built, tmp_path):
    """supply_vessel's tau_ext (its external load) from wind.tau_wind; the FMU and its twin agree,
    and the load makes the vessel drift where, without it (tau_ext unconnected), it stays put."""
    comps = {"wind": {"fmu": "wind", "parameters": {"U10": 15.0, "beta_w": math.radians(30.0), "gust": False},
                      "inputs": {"psi": 0.0, "nu": [0.0, 0.0, 0.0]}},
             "ship": {"fmu": "supply_vessel", "inputs": {"n_c": [0.0] * 6, "V_c": 0.0, "beta_c": 0.0}},
             "still": {"fmu": "supply_vessel", "inputs": {"n_c": [0.0] * 6, "V_c": 0.0, "beta_c": 0.0}}}
    path = write(tmp_path, scenario(comps, [("wind.tau_wind", "ship.tau_ext")], stop=10.0, step=0.1,
                                    output={"interval": 1}))
    a = run_scenario(path, no_fmi=False, fmu_dir=fmus_built, out_dir=tmp_path / "fmu")
    b = run_scenario(path, no_fmi=True, out_dir=tmp_path / "nofmi")
    assert a.ok, a.error
    assert b.ok, b.error
    np.testing.assert_array_equal(a.table, b.table)
    tau = a.signal("wind.tau_wind[1]")[0]
    assert tau != 0.0
    # from rest the wind's surge load accelerates the vessel: u grows, sign of the load
    assert np.sign(a.signal("ship.nu[1]")[-1]) == np.sign(tau) and abs(a.signal("ship.nu[1]")[-1]) > 1e-4
    assert np.all(a.signal("still.nu[1]") == 0.0) and np.all(a.signal("still.eta[1]") == 0.0)
