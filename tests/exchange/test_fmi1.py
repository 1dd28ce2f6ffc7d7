"""FMI 1.0 co-simulation FMUs in our slots, mixed with FMI 2.0 and 3.0 ones (issue 17).

The C lag (``c/lag.c``) built as an FMI 1.0 FMU takes the demo loop's plant slot beside an FMI
3.0 saturation and FMI 2.0 blocks: the same formula in the same order as the Python block, so the
loop equals the shipped FMU run to the last bit (``FMI1_VS_FMI2 = 0.0``, as for the FMI 2.0 C lag).
FMI 1.0 declares no output dependencies, so the lag's state-only output makes a false algebraic
loop until the scenario declares it with ``feedthrough = {y = []}``.
"""
from __future__ import annotations

import shutil

import numpy as np
import pytest

from orchestration import check_scenario, run_scenario
from orchestration.errors import ScenarioError

from .conftest import DEMO, swap_line
from .osp_system import build_lag_fmi1

pytestmark = pytest.mark.fmu
FMI1_VS_FMI2 = 0.0


def _demo(tmp_path, fmi3_dir, feedthrough: bool):
    build_lag_fmi1(tmp_path)
    shutil.copy(fmi3_dir / "saturation_1_fmi3.fmu", tmp_path)
    text = swap_line(DEMO.read_text(), 'fmu = "lag"', 'fmu = "lag_fmi1.fmu"')
    text = swap_line(text, 'fmu = "saturation_1"', 'fmu = "saturation_1_fmi3.fmu"')
    if feedthrough:
        text = swap_line(text, 'fmu = "lag_fmi1.fmu"', 'fmu = "lag_fmi1.fmu"\nfeedthrough = {y = []}')
    p = tmp_path / "lag_loop.toml"
    p.write_text(text)
    return p


def test_an_fmi1_lag_beside_fmi3_and_fmi2_blocks_equals_the_shipped_run(fmi3_dir, tmp_path, fmus_built):
    scen = _demo(tmp_path, fmi3_dir, feedthrough=True)
    st = check_scenario(scen)
    versions = {c.name: c.itf.fmi_version for c in st.components}
    assert (versions["plant"], versions["sat"], versions["ref"]) == ("1.0", "3.0", "2.0")
    res = run_scenario(scen)
    assert res.ok, res.error
    ref = run_scenario(DEMO)
    assert res.columns == ref.columns
    np.testing.assert_allclose(res.table, ref.table, rtol=0, atol=FMI1_VS_FMI2)
    assert res.signal("plant.y")[-1] == pytest.approx(0.8, abs=1e-3)


def test_without_its_feedthrough_the_fmi1_lag_makes_a_false_loop_and_check_says_why(fmi3_dir, tmp_path, fmus_built):
    scen = _demo(tmp_path, fmi3_dir, feedthrough=False)
    refuse = scen.with_name("refuse.toml")
    refuse.write_text(scen.read_text().replace("step = 0.001", 'step = 0.001\nalgebraic_loops = "refuse"', 1))
    with pytest.raises(ScenarioError, match=r"algebraic loop through .*plant.*plant\.u -> plant\.y"):
        check_scenario(refuse)
    # solved (the default, issue 25): the false loop converges at once to the run that declares it state-only
    tight = scen.with_name("tight.toml")   # |G(x) - x| <= tol (1 + |x|) on the tear variable, values ~4 here
    tight.write_text(scen.read_text().replace("step = 0.001", 'step = 0.001\nloop_tolerance = 1e-14', 1))
    solved = run_scenario(tight)
    assert solved.ok, solved.error
    np.testing.assert_allclose(solved.table, run_scenario(DEMO).table, rtol=0, atol=1e-12)
    jac = scen.with_name("jacobi.toml")
    jac.write_text(scen.read_text().replace("step = 0.001", 'step = 0.001\nalgorithm = "jacobi"', 1))
    st = check_scenario(jac)             # Jacobi: no loop can close; the note stays
    assert ("plant: FMI 1.0 declares no output dependencies, so y is taken to depend on every input; declare the "
            "true ones with feedthrough = {y = [...]} in [components.plant]") in st.notes
