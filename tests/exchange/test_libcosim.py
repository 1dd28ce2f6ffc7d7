"""Our FMUs in the Open Simulation Platform's C++ master (libcosim, through libcosimpy).

libcosim reads our exported SSP directly (components, connections, parameter bindings) and runs
its fixed-step algorithm: every slave steps, then outputs are transferred to inputs. That is our
Jacobi mode; its observer samples after each step, so its sample k is our Jacobi row k + 1.
Tolerance ``LIBCOSIM_VS_JACOBI = 1e-13``: libcosim keeps time in integer nanoseconds and hands
each FMU a step converted from them, which can differ from our h = 0.001 s in the last bit; the
lag's exp(-h/T) then differs by an ulp per step (measured: 1.9e-15 after 5000 steps).
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from orchestration import run_scenario
from orchestration.exchange.ssp_write import export_ssp

from .conftest import DEMO

if sys.version_info < (3, 11):
    pytest.skip(f"libcosimpy >= 0.0.6 needs Python >= 3.11, this is {sys.version.split()[0]} (the exchange "
                "extra installs without it here)", allow_module_level=True)
pytest.importorskip("libcosimpy", reason="libcosimpy is an optional extra: pip install .[exchange]")
pytestmark = pytest.mark.fmu

LIBCOSIM_VS_JACOBI = 1e-13
RUNNER = Path(__file__).with_name("libcosim_run.py")
SIGNALS = ("ref.y", "ctrl.y", "sat.y", "sat.delta", "plant.y")


def test_libcosim_runs_our_closed_loop_from_our_ssp_like_our_jacobi_mode(fmus_built, tmp_path):
    ssp = export_ssp(DEMO, tmp_path / "lag_loop.ssp")
    out = tmp_path / "libcosim.npz"
    proc = subprocess.run([sys.executable, str(RUNNER), str(ssp), "0.001", "5.0", str(out), *SIGNALS],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lc = np.load(out)
    jac = tmp_path / "jacobi.toml"
    jac.write_text(DEMO.read_text().replace("step = 0.001", 'step = 0.001\nalgorithm = "jacobi"', 1)
                   .replace("interval = 10", "interval = 1"))
    ours = run_scenario(jac)
    assert ours.ok, ours.error
    assert len(lc["time"]) == len(ours.time) - 1
    np.testing.assert_allclose(lc["time"], ours.time[1:], rtol=0, atol=1e-12)
    for name in SIGNALS:
        np.testing.assert_allclose(lc[name], ours.signal(name)[1:], rtol=0, atol=LIBCOSIM_VS_JACOBI, err_msg=name)
    # the parameters came through the SSP's bindings (T = 0.5, limits +-2, gain 4): 4/5 steady state
    assert lc["plant.y"][-1] == pytest.approx(0.8, abs=1e-3)
    assert lc["sat.y"].max() == 2.0
