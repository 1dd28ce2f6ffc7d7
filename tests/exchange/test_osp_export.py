"""export-osp and the OSP model descriptions `make fmus` writes (issue 17).

libcosim runs what export-osp writes (an OspSystemStructure.xml, the FMUs, their OSP model
descriptions) with its fixed-step algorithm: our Jacobi mode, sample k of its observer (k = 0:
after initialisation) being our row k. The demo loop agrees to ``LIBCOSIM_VS_JACOBI`` (as from our SSP, ``test_libcosim.py``);
AUV Case 1, which starts away from rest (both masters pass the values along the connections before
the first step), to ``AUV_VS_LIBCOSIM``: libcosim's integer-nanosecond step differs from ours in
the last bit, and the loop amplifies it (measured over 1 s: 1.2e-11 N on a saturated force of
600 N, 5.6e-16 m on the position).
"""
from __future__ import annotations

import math
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from orchestration import check_scenario, run_scenario
from orchestration.cli import main
from orchestration.formats.osp_md import port_groups, read_groups
from orchestration.exchange.osp_write import OspExportError, export_osp

from tests.core.helpers import scenario, write

from .conftest import DEMO, PROJECT, heading_loop

pytestmark = pytest.mark.fmu
LIBCOSIM_VS_JACOBI = 1e-13
AUV_VS_LIBCOSIM = 1e-9
RUNNER = Path(__file__).with_name("libcosim_run.py")
AUV = PROJECT / "scenarios" / "auv" / "case1_ic1.toml"


def _libcosim(config: Path, step: float, stop: float, out: Path, names: list[str]):
    pytest.importorskip("libcosimpy", reason="libcosimpy is an optional extra (Python >= 3.11)")
    proc = subprocess.run([sys.executable, str(RUNNER), str(config), str(step), str(stop), str(out), *names],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return np.load(out)


def test_vector_ports_become_typed_groups():
    wrench = [(f"tau[{i}]", u) for i, u in enumerate(["N"] * 3 + ["N.m"] * 3, 1)]
    assert [(g.type, g.name, len(g.variables)) for g in port_groups("tau", wrench)] == \
        [("Force", "tau_force", 3), ("Torque", "tau_torque", 3)]
    nu = [(f"nu[{i}]", u) for i, u in enumerate(["m/s"] * 3 + ["rad/s"] * 3, 1)]
    assert [g.type for g in port_groups("nu", nu)] == ["LinearVelocity", "AngularVelocity"]
    assert [g.type for g in port_groups("b", [("b[1]", "m"), ("b[2]", "m"), ("b[3]", "m")])] == ["LinearDisplacement"]
    mixed = [("x[1]", "m"), ("x[2]", "rad"), ("x[3]", "m")]
    assert [(g.type, g.name) for g in port_groups("x", mixed)] == [("Generic", "x")]


def test_make_fmus_writes_an_osp_model_description_beside_every_block(fmus_built):
    from components.registry import block_paths

    for name in block_paths():
        assert (PROJECT / "fmus" / f"{name}_OspModelDescription.xml").is_file(), name
    groups = read_groups(PROJECT / "fmus" / "auv_plant_OspModelDescription.xml")
    # ODIN's wrench is [torque; force] (docs/seeds/auv.md): a Torque then a Force
    assert (groups["tau_torque"].type, groups["tau_force"].type) == ("Torque", "Force")
    assert groups["tau_force"].variables == [("tau[4]", "N"), ("tau[5]", "N"), ("tau[6]", "N")]


def test_export_osp_of_the_demo_runs_in_libcosim_like_our_jacobi_mode(fmus_built, tmp_path):
    demo = tmp_path / "lag_loop.toml"            # every step recorded, to compare with every sample
    demo.write_text(DEMO.read_text().replace("interval = 10", "interval = 1"))
    assert main(["export-osp", str(demo), str(tmp_path / "osp")]) == 0
    config = tmp_path / "osp" / "OspSystemStructure.xml"
    root = ET.parse(config).getroot()
    assert root.tag == "{http://opensimulationplatform.com/MSMI/OSPSystemStructure}OspSystemStructure"
    names = ["ref.y", "ctrl.y", "sat.y", "sat.delta", "plant.y"]
    lc = _libcosim(config, 0.001, 5.0, tmp_path / "lc.npz", names)
    ours = run_scenario(demo, algorithm="jacobi")
    assert ours.ok, ours.error
    assert len(lc["time"]) == len(ours.time)
    for name in names:
        np.testing.assert_allclose(lc[name], ours.signal(name), rtol=0, atol=LIBCOSIM_VS_JACOBI, err_msg=name)
    assert lc["plant.y"][-1] == pytest.approx(0.8, abs=1e-3)     # the parameters came through


def test_our_import_of_the_exported_auv_case1_equals_its_jacobi_run(fmus_built, tmp_path):
    config = export_osp(AUV, tmp_path / "auv", stop=1.0)
    again = run_scenario(config)
    ours = run_scenario(AUV, stop=1.0, algorithm="jacobi")
    assert again.ok and ours.ok
    np.testing.assert_array_equal(again.table, ours.table)
    kinds = {el.tag.rsplit("}", 1)[-1] for el in ET.parse(config).getroot().iter()}
    assert "VariableGroupConnection" in kinds          # whole wrenches, velocities ... by group


def test_auv_case1_exported_runs_in_libcosim_like_our_jacobi_mode(fmus_built, tmp_path):
    config = export_osp(AUV, tmp_path / "auv", stop=1.0)
    names = ["plant.b[1]", "plant.xi_meas[4]", "ctrl.tau_c[1]", "sat.y[4]", "obs.delta_hat[2]"]
    lc = _libcosim(config, 0.01, 1.0, tmp_path / "lc.npz", names)
    ours = run_scenario(AUV, stop=1.0, algorithm="jacobi")
    rows = np.rint(lc["time"] / 0.01).astype(int)
    for name in names:
        np.testing.assert_allclose(lc[name], ours.signal(name)[rows], rtol=0, atol=AUV_VS_LIBCOSIM, err_msg=name)


def test_export_osp_refuses_a_delayed_connection_before_writing_anything(fmus_built, tmp_path):
    scen = tmp_path / "delayed.toml"
    scen.write_text(DEMO.read_text().replace('to = "plant.u"', 'to = "plant.u"\ndelay = 1', 1))
    check_scenario(scen)
    with pytest.raises(OspExportError, match=r"connection sat.y -> plant.u: delay = 1 has no counterpart in an OSP "
                                             r"configuration"):
        export_osp(scen, tmp_path / "out")
    assert not (tmp_path / "out").exists()
    assert main(["export-osp", str(scen), str(tmp_path / "out")]) == 2


def test_a_factor_connection_becomes_an_osp_linear_transformation_libcosim_runs_like_our_jacobi(fmus_built,
                                                                                                tmp_path):
    """Issue 27: export-osp refused a factor connection. It is written as OSP's function (a
    LinearTransformation between two SignalConnections), which libcosim computes in the same
    transfer: its run equals our Jacobi run, and our own import of the export reads it back."""
    scen = heading_loop(tmp_path)
    assert main(["export-osp", str(scen), str(tmp_path / "osp")]) == 0
    config = tmp_path / "osp" / "OspSystemStructure.xml"
    ns = {"o": "http://opensimulationplatform.com/MSMI/OSPSystemStructure"}
    root = ET.parse(config).getroot()
    (fn,) = root.findall("o:Functions/o:LinearTransformation", ns)
    assert (fn.get("name"), float(fn.get("factor")), float(fn.get("offset"))) == ("err.u1", math.pi / 180, 0.0)
    signals = {(c.find("o:Variable", ns).get("simulator"), c.find("o:Variable", ns).get("name"),
                c.find("o:Signal", ns).get("name")) for c in root.findall("o:Connections/o:SignalConnection", ns)}
    assert signals == {("ref", "y", "in"), ("err", "u1", "out")}
    names = ["ref.y", "ctrl.y", "sat.y", "sat.delta", "plant.y"]
    lc = _libcosim(config, 0.001, 5.0, tmp_path / "lc.npz", names)
    ours = run_scenario(scen, algorithm="jacobi")
    assert ours.ok, ours.error
    assert len(lc["time"]) == len(ours.time)
    for name in names:
        np.testing.assert_allclose(lc[name], ours.signal(name), rtol=0, atol=LIBCOSIM_VS_JACOBI, err_msg=name)
    assert lc["plant.y"][-1] == pytest.approx(0.8 * math.radians(30), abs=1e-3)   # radians: the factor applied
    again = run_scenario(config)                       # our import: the function is the connection's factor
    assert again.ok, again.error
    for name in ours.columns:                          # (it records every output: OSP lists none)
        np.testing.assert_array_equal(again.signal(name), ours.signal(name), err_msg=name)


def test_export_osp_refuses_a_mapping_transformation(tmp_path):
    ft = PROJECT / "tests" / "data" / "refmus" / "fmi2" / "Feedthrough.fmu"
    scen = write(tmp_path, scenario({"a": {"fmu": str(ft)}, "b": {"fmu": str(ft)}},
                                    [("a.Boolean_output", "b.Boolean_input", {"map": {"true": False}})]))
    with pytest.raises(OspExportError, match=r"connection a.Boolean_output -> b.Boolean_input: a mapping "
                                             r"transformation \(map = \.\.\.\) has no counterpart among OSP's functions"):
        export_osp(scen, tmp_path / "out")
    assert not (tmp_path / "out").exists()
