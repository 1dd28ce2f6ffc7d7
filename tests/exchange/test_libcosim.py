"""Our FMUs in the Open Simulation Platform's C++ master (libcosim, through libcosimpy).

libcosim reads our exported SSP directly (components, connections, parameter bindings) and runs
its fixed-step algorithm: every slave steps, then outputs are transferred to inputs. That is our
Jacobi mode. Both start the same way: in initialisation mode every connected input gets the value
of the output that drives it (libcosim by N rounds of get-and-transfer for N slaves, we by one
pass in dependency order: the same values when there is no algebraic loop, which ``check``
refuses). Its observer samples after initialisation and after each step, so its sample k is our
Jacobi row k.

What is left is libcosim's clock: it keeps time in integer nanoseconds and hands each FMU a time
converted from them, which differs from our t0 + k*h in the last bit unless k*h is exact in both.
So every shipped scenario is run at a binary step of whole nanoseconds (2^-7 s for the AUV's
0.01 s, 2^-9 s for the helideck's 0.001 s, the MPC's 1 s unchanged), where the two runs must be
equal bit for bit; the demo loop and the AUV are also compared at their own step, to round-off.
"""
from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from orchestration import run_scenario
from orchestration.exchange.ssp_write import export_ssp
from orchestration.master.api import check_loaded, run_structure
from orchestration.master.scenario import load_raw

from .conftest import DEMO, PROJECT

if sys.version_info < (3, 11):
    pytest.skip(f"libcosimpy >= 0.0.6 needs Python >= 3.11, this is {sys.version.split()[0]} (the exchange "
                "extra installs without it here)", allow_module_level=True)
pytest.importorskip("libcosimpy", reason="libcosimpy is an optional extra: pip install .[exchange]")
pytestmark = pytest.mark.fmu

# The demo loop at h = 0.001 s: the lag's exp(-h/T) differs by an ulp per step when libcosim's step,
# converted from nanoseconds, differs from ours in the last bit (measured: 7.5e-15 after 5000 steps).
LIBCOSIM_VS_JACOBI = 1e-13
# The AUV at its own step h = 0.01 s over 1 s, relative to each signal's largest magnitude (at least
# 1): its controller amplifies the last-bit differences of t (measured: 2.4e-14).
AUV_OWN_STEP_REL = 1e-12
RUNNER = Path(__file__).with_name("libcosim_run.py")
SIGNALS = ("ref.y", "ctrl.y", "sat.y", "sat.delta", "plant.y")
SCENARIOS = PROJECT / "scenarios"
SHIPPED = sorted(str(p.relative_to(SCENARIOS)) for p in SCENARIOS.rglob("*.toml") if p.parent.name != "sweeps")
# Runs cut short (simulated seconds) to keep the suite's time reasonable; the others run to their stop.
STOP = {"auv": 5.0, "helideck": 1.0}
# Shipped scenarios libcosim cannot run as the same model, and why (the test checks the reason holds).
NOT_COMPARABLE = {
    "mpc/case_a.toml": "delayed",
    "mpc/case_b.toml": "delayed",
}
REASONS = {
    "delayed": "it has a `delay = 1` connection: SSP 1.0 has no delay element, our export keeps it in an "
               "annotation of our own, and libcosim runs it as a plain connection, i.e. another model "
               "(measured: mpc.u 0.25 apart at t = 119 s in Case A)",
}


def _libcosim(ssp: Path, step: float, stop: float, names: list[str], tmp_path: Path):
    out = tmp_path / "libcosim.npz"
    proc = subprocess.run([sys.executable, str(RUNNER), str(ssp), repr(step), repr(stop), str(out), *names],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return np.load(out)


def _binary_step(h: float) -> float:
    """The power of two nearest to ``h`` that is a whole number of nanoseconds (at least 2^-9 s)."""
    return 2.0 ** max(-9, round(math.log2(h)))


def _jacobi(path: Path, step: float, stop: float):
    """Our run of the scenario file at ``path`` in Jacobi mode, every tick recorded."""
    problems: list[str] = []
    scen = load_raw(path, problems)
    # libcosim steps at the fixed base step: compare with ours (a variable step is not in the SSD)
    coupling = dataclasses.replace(scen.coupling, variable_step=False)
    scen = dataclasses.replace(scen, algorithm="jacobi", step=step, stop=min(stop, scen.stop), output_interval=1,
                               coupling=coupling)
    return check_loaded(scen, problems, path)


@pytest.mark.parametrize("rel", SHIPPED)
def test_libcosim_runs_every_shipped_scenario_like_our_jacobi_mode_bit_for_bit(fmus_built, tmp_path, rel):
    path = SCENARIOS / rel
    problems: list[str] = []
    scen = load_raw(path, problems)
    h = _binary_step(scen.step)
    st = _jacobi(path, h, STOP.get(path.parent.name, scen.stop))
    if rel in NOT_COMPARABLE:
        why = NOT_COMPARABLE[rel]
        assert why == "delayed" and any(s.kind == "delayed" for c in st.components for s in c.inputs.values()), \
            f"{rel}: listed as not comparable ({why}), which no longer holds: compare it"
        pytest.skip(f"{rel}: {REASONS[why]}")
    ours = run_structure(st)
    # A scenario that fails on purpose (a singular PPC transformation) is compared up to the failure.
    assert ours.ok or len(ours.time) > 10, ours.error
    names = ours.columns[1:]
    lc = _libcosim(export_ssp(path, tmp_path / "scenario.ssp"), h, float(ours.time[-1]), names, tmp_path)
    assert len(lc["time"]) == len(ours.time)
    np.testing.assert_allclose(lc["time"], ours.time, rtol=0, atol=1e-12)
    for name in names:
        np.testing.assert_array_equal(lc[name], ours.signal(name), err_msg=f"{rel}: {name}")


def test_libcosim_runs_the_auv_like_our_jacobi_mode_at_its_own_step(fmus_built, tmp_path):
    # Before the consistent start, sat.delta here differed by 4.6 kN at t = 0 and ctrl.tau_c by
    # hundreds of N at 0.6 s: our Jacobi run started from the FMUs' own start inputs.
    path = SCENARIOS / "auv" / "case1_ic1.toml"
    ours = run_structure(_jacobi(path, 0.01, 1.0))
    assert ours.ok, ours.error
    names = ours.columns[1:]
    lc = _libcosim(export_ssp(path, tmp_path / "auv.ssp"), 0.01, 1.0, names, tmp_path)
    assert len(lc["time"]) == len(ours.time) == 101
    for name in names:
        mine = ours.signal(name)
        scale = max(1.0, float(np.max(np.abs(mine))))
        np.testing.assert_allclose(lc[name], mine, rtol=0, atol=AUV_OWN_STEP_REL * scale, err_msg=name)


def test_libcosim_runs_our_closed_loop_from_our_ssp_like_our_jacobi_mode(fmus_built, tmp_path):
    ssp = export_ssp(DEMO, tmp_path / "lag_loop.ssp")
    jac = tmp_path / "jacobi.toml"
    jac.write_text(DEMO.read_text().replace("step = 0.001", 'step = 0.001\nalgorithm = "jacobi"', 1)
                   .replace("interval = 10", "interval = 1"))
    ours = run_scenario(jac)
    assert ours.ok, ours.error
    lc = _libcosim(ssp, 0.001, 5.0, list(SIGNALS), tmp_path)
    assert len(lc["time"]) == len(ours.time) == 5001
    np.testing.assert_allclose(lc["time"], ours.time, rtol=0, atol=1e-12)
    for name in SIGNALS:
        np.testing.assert_allclose(lc[name], ours.signal(name), rtol=0, atol=LIBCOSIM_VS_JACOBI, err_msg=name)
    # the parameters came through the SSP's bindings (T = 0.5, limits +-2, gain 4): 4/5 steady state
    assert lc["plant.y"][-1] == pytest.approx(0.8, abs=1e-3)
    assert lc["sat.y"].max() == 2.0
