"""The consistent start with FMUs other than our FMI 2.0 faces: the Reference FMUs (C, FMI 2.0 and
3.0, co-simulation and model exchange), our blocks as FMI 3.0 FMUs (pythonfmu3) and a C FMU of
ours all read an input set in initialisation mode and give the output it implies there.

Jacobi reads every output at t0 before any input of the tick is set, so its first row shows what
each FMU computed in initialisation mode (master/initialisation.py)."""
from __future__ import annotations

import shutil

import pytest

from orchestration import run_scenario

from tests.core.helpers import scenario, write

from .test_model_exchange import REFMUS, VERSIONS, model_exchange_only

pytestmark = pytest.mark.fmu


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("interface", ["co-simulation", "model-exchange"])
def test_a_reference_fmu_gives_the_output_of_the_input_set_in_initialisation_mode(fmus_built, tmp_path, version,
                                                                                     interface):
    if interface == "model-exchange":
        model_exchange_only(REFMUS / version / "Feedthrough.fmu", tmp_path / "ft.fmu")
    else:
        shutil.copy(REFMUS / version / "Feedthrough.fmu", tmp_path / "ft.fmu")
    d = scenario({"src": {"fmu": "constant", "parameters": {"value": 2.5}}, "ft": {"fmu": "ft.fmu"},
                  "amp": {"fmu": "gain", "parameters": {"k": 2.0}}},
                 [("src.y", "ft.Float64_continuous_input"), ("ft.Float64_continuous_output", "amp.u")],
                 stop=0.05, step=0.01, algorithm="jacobi",
                 output={"variables": ["ft.Float64_continuous_output", "amp.y"]})
    res = run_scenario(write(tmp_path, d))
    assert res.ok, res.error
    assert res.signal("ft.Float64_continuous_output")[0] == 2.5
    assert res.signal("amp.y")[0] == 5.0


def test_our_fmi3_and_c_fmus_give_the_output_of_the_input_set_in_initialisation_mode(fmi3_dir, c_fmu_dir, tmp_path):
    shutil.copy(fmi3_dir / "saturation_1_fmi3.fmu", tmp_path)
    shutil.copy(c_fmu_dir / "saturation_1_c.fmu", tmp_path)
    limits = {"lower": [-2.0], "upper": [2.0]}
    d = scenario({"src": {"fmu": "constant", "parameters": {"value": 3.0}},
                  "sat3": {"fmu": "saturation_1_fmi3.fmu", "parameters": limits},
                  "satc": {"fmu": "saturation_1_c.fmu", "parameters": limits}},
                 [("src.y", "sat3.u"), ("src.y", "satc.u")], stop=0.05, step=0.01, algorithm="jacobi")
    res = run_scenario(write(tmp_path, d))
    assert res.ok, res.error
    for name in ("sat3", "satc"):
        assert res.signal(f"{name}.y")[0] == 2.0 and res.signal(f"{name}.delta")[0] == -1.0, name
