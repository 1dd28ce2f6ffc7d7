"""`--no-fmi` for an imported SSP of this project's own blocks: the Python maths of the same loop."""
from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest

from orchestration import run_scenario
from orchestration.errors import ScenarioError
from orchestration.exchange.ssp_write import export_ssp
from orchestration.master.api import check_scenario

PROJECT = Path(__file__).resolve().parents[2]
DEMO = PROJECT / "scenarios" / "demo" / "lag_loop.toml"
#: FMU and no-FMI runs of one loop agree to this (README: equal to 1e-12)
FMU_VS_PYTHON = 1e-12


def test_an_exported_ssp_of_our_blocks_runs_without_fmi(fmus_built, tmp_path):
    ssp = export_ssp(DEMO, tmp_path / "demo.ssp")
    st = check_scenario(ssp, no_fmi=True)
    assert [c.registry_name for c in st.components] == ["step", "sum", "gain", "saturation_1", "lag"]
    py_ssp, py_toml = run_scenario(ssp, no_fmi=True), run_scenario(DEMO, no_fmi=True)
    assert py_ssp.ok and py_toml.ok, (py_ssp.error, py_toml.error)
    assert py_ssp.columns == py_toml.columns
    np.testing.assert_array_equal(py_ssp.table, py_toml.table)       # the same loop, read from the SSP
    fmu = run_scenario(ssp)
    np.testing.assert_allclose(fmu.table, py_ssp.table, rtol=0, atol=FMU_VS_PYTHON)


def test_a_transformed_connection_runs_the_same_without_fmi(fmus_built, tmp_path):
    from tests.core.helpers import scenario, write

    comps = {"src": {"fmu": "step", "parameters": {"t_step": 0.3, "y0": 0.25, "y1": 1.0}},
             "plant": {"fmu": "lag", "parameters": {"T": 0.5, "K": 1.0}}}
    p = write(tmp_path, scenario(comps, [("src.y", "plant.u", {"factor": 2.0, "offset": 0.5})], stop=1.0, step=0.01))
    ssp = export_ssp(p, tmp_path / "lin.ssp")
    a, b = run_scenario(p, no_fmi=True), run_scenario(ssp, no_fmi=True)
    np.testing.assert_array_equal(a.table, b.table)
    np.testing.assert_allclose(run_scenario(ssp).table, b.table, rtol=0, atol=FMU_VS_PYTHON)


def test_an_ssp_whose_block_fmu_was_built_from_other_code_is_refused_by_check(fmus_built, tmp_path):
    """Not a block of ours for --no-fmi, and as an FMU its face would refuse at t = 0: both said by check."""
    ssp = export_ssp(DEMO, tmp_path / "demo.ssp")
    stale = tmp_path / "stale.ssp"
    with zipfile.ZipFile(ssp) as zin, zipfile.ZipFile(stale, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "resources/lag.fmu":
                data = _edit_face(data, tmp_path)
            zout.writestr(item, data)
    with pytest.raises(ScenarioError, match=r"\[components\.plant\]: 'resources/lag\.fmu' is not one of this project's "
                                            r"blocks \(its FMU is block 'lag' built from other code than this "
                                            r"checkout's \(another BUILD_HASH\); export the SSP again after `make fmus`\)"):
        check_scenario(stale, no_fmi=True)
    with pytest.raises(ScenarioError, match=r"\[components\.plant\]: lag\.fmu was built from version 0[0-9a-f]+ of the "
                                            r"code its block .* it would fail at t = 0; rebuild it"):
        check_scenario(stale)


def _edit_face(fmu: bytes, tmp_path: Path) -> bytes:
    src, dst = tmp_path / "in.fmu", tmp_path / "out.fmu"
    src.write_bytes(fmu)
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "resources/mfmu_lag.py":
                data = data.replace(b'BUILD_HASH = "', b'BUILD_HASH = "0')
            zout.writestr(item, data)
    return dst.read_bytes()
