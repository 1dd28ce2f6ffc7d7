"""Third-party FMUs in our slots: a native C FMU (FMI 2.0) and FMI 3.0 FMUs mixed with FMI 2.0 ones.

The C stand-ins implement the same equations as our blocks with the same operation order and the
same libm ``exp``; both sides are IEEE double arithmetic without fused multiply-add
(``-ffp-contract=off``), so the closed loops agree to the last bit: ``C_VS_PYTHON = 0.0``. A real
Modelica or Simulink export would not: it discretises the lag its own way (a solver with a local
error tolerance), which is what a tolerance would be for; here the only freedom left is rounding.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from orchestration import run_scenario

from tests.core.helpers import scenario, write

from .conftest import DEMO, swap_line

pytestmark = pytest.mark.fmu

C_VS_PYTHON = 0.0      # same formula, same order, same libm: bit-identical (see the docstring)
FMI3_VS_FMI2 = 0.0     # the same Python block behind both faces


def _demo_with(tmp_path, fmu_dir, **swaps) -> Path:
    """The shipped demo scenario with only its `fmu = ...` lines edited, beside the FMUs."""
    import shutil

    text = DEMO.read_text()
    for comp_fmu, new in swaps.items():
        text = swap_line(text, f'fmu = "{comp_fmu}"', f'fmu = "{new}"')
    for new in swaps.values():
        shutil.copy(fmu_dir / new, tmp_path / new)
    p = tmp_path / "lag_loop.toml"
    p.write_text(text)
    return p


@pytest.fixture(scope="module")
def reference(fmus_built):
    return run_scenario(DEMO), run_scenario(DEMO, no_fmi=True)


def test_c_lag_in_the_plant_slot_equals_the_python_block(reference, c_fmu_dir, tmp_path):
    scen = _demo_with(tmp_path, c_fmu_dir, lag="lag_c.fmu")
    assert sum(a != b for a, b in zip(DEMO.read_text().splitlines(), scen.read_text().splitlines())) == 1
    res = run_scenario(scen)
    assert res.ok, res.error
    fmu, py = reference
    assert res.columns == py.columns
    np.testing.assert_allclose(res.table, py.table, rtol=0, atol=C_VS_PYTHON)
    np.testing.assert_allclose(res.table, fmu.table, rtol=0, atol=C_VS_PYTHON)
    # and the loop did something: the saturated P loop settles at 4/5 of the set-point
    assert res.signal("plant.y")[-1] == pytest.approx(0.8, abs=1e-3)
    assert res.signal("sat.delta").min() < -1.0          # the saturation was active


def test_c_saturation_and_c_lag_together(reference, c_fmu_dir, tmp_path, loop):
    scen = _demo_with(tmp_path, c_fmu_dir, lag="lag_c.fmu", saturation_1="saturation_1_c.fmu")
    res = run_scenario(scen)
    assert res.ok, res.error
    np.testing.assert_allclose(res.table, reference[1].table, rtol=0, atol=C_VS_PYTHON)


def test_c_fmu_failure_is_reported_with_its_own_message(c_fmu_dir, tmp_path):
    scen = _demo_with(tmp_path, c_fmu_dir, lag="lag_c.fmu")
    res = run_scenario(scen, overrides={"plant.T": -1.0})
    assert not res.ok
    assert res.error.component == "plant"
    assert "T: expected a finite time constant > 0 s, got -1" in res.error.message


def test_fmi3_blocks_run_mixed_with_fmi2_ones(reference, fmi3_dir, tmp_path, loop):
    scen = _demo_with(tmp_path, fmi3_dir, lag="lag_fmi3.fmu", saturation_1="saturation_1_fmi3.fmu")
    from orchestration.master.api import check_scenario

    st = check_scenario(scen)
    versions = {c.name: c.itf.fmi_version for c in st.components}
    assert versions["plant"] == versions["sat"] == "3.0" and versions["ref"] == "2.0"
    # the FMI 3 face declares the lag's output state-only: no false loop, same order as FMI 2
    assert st.components[st.index("plant")].itf.output_deps["y"] == ()
    res = run_scenario(scen)
    assert res.ok, res.error
    np.testing.assert_allclose(res.table, reference[0].table, rtol=0, atol=FMI3_VS_FMI2)


def test_fmi3_jacobi_and_two_instances_of_one_fmi3_fmu(fmi3_dir, tmp_path, fmus_built, loop):
    import shutil

    shutil.copy(fmi3_dir / "lag_fmi3.fmu", tmp_path)
    def chain(fmu: str) -> dict:
        return scenario({"src": {"fmu": "step", "parameters": {"t_step": 0.0, "y1": 1.0}},
                         "a": {"fmu": fmu, "parameters": {"T": 0.2, "K": 2.0}},
                         "b": {"fmu": fmu, "parameters": {"T": 0.5}}},
                        [("src.y", "a.u"), ("a.y", "b.u")], stop=1.0, step=0.01, algorithm="jacobi")

    res = run_scenario(write(tmp_path, chain("lag_fmi3.fmu"), "chain.toml"))
    assert res.ok, res.error
    py = write(tmp_path, chain("lag"), "chain_py.toml")
    ref = run_scenario(py, no_fmi=True)
    # a: exact ZOH step response (its input is a source, so Jacobi gives it the same-tick value)
    np.testing.assert_allclose(res.signal("a.y"), 2.0 * (1 - np.exp(-res.time / 0.2)), rtol=0, atol=1e-12)
    # two instances of one FMI 3 FMU keep their own parameters and state
    assert not np.allclose(res.signal("a.y"), res.signal("b.y"))
    np.testing.assert_allclose(res.table, ref.table, rtol=0, atol=FMI3_VS_FMI2)


def test_fmi3_failure_names_component_and_reason(fmi3_dir, tmp_path, fmus_built, loop):
    scen = _demo_with(tmp_path, fmi3_dir, lag="lag_fmi3.fmu")
    res = run_scenario(scen, overrides={"plant.T": -1.0})
    assert not res.ok
    assert res.error.component == "plant"
    assert "T: expected a finite time constant > 0 s" in res.error.message


def test_fmi3_build_writes_exact_dependencies_and_passes_fmpy_validate(fmi3_dir):
    from fmpy.validation import validate_fmu

    from orchestration.fmi.describe import read_fmu

    for name in ("lag_fmi3", "saturation_1_fmi3"):
        assert validate_fmu(str(fmi3_dir / f"{name}.fmu")) == [], name
    sat = read_fmu(fmi3_dir / "saturation_1_fmi3.fmu")
    assert sat.output_deps == {"y": ("u",), "delta": ("u",)}
    assert sat.can_handle_variable_step and sat.can_get_set_state
    lag = read_fmu(fmi3_dir / "lag_fmi3.fmu")
    assert lag.variables["T"].unit == "s" and lag.output_deps == {"y": ()}
