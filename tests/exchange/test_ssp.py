"""SSP 1.0 both ways: export (schema-valid, simulated by fmpy.ssp), import (ours and another tool's shape).

fmpy.ssp's loop is Jacobi-like and labels each row with the *start* of the step whose end it
holds (outputs are read after ``doStep``): its row k is our Jacobi row k + 1. With that shift the
two agree exactly (``FMPY_VS_JACOBI = 0.0``): same FMUs, same exchange order, same arithmetic.
fmpy.ssp reads the SSD's parameter bindings but does not apply them; the test hands them to
``simulate_ssp(parameter_set=...)`` as a user of FMPy has to. It runs in a subprocess: FMPy frees
and unloads each FMU's library at the end, and unloading PythonFMU's library and loading it again
in one process crashes (the master here keeps libraries loaded for that reason).
"""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest

from orchestration import run_scenario
from orchestration.master.api import check_scenario
from orchestration.cli import main
from orchestration.errors import ScenarioError
from orchestration.formats.ssp_schema import NS, validate_ssd
from orchestration.exchange.ssp_write import export_ssp

from tests.core.helpers import scenario, write

from .cfmu import build_c_fmu, lag_xml
from .conftest import DEMO

pytestmark = pytest.mark.fmu

FMPY_VS_JACOBI = 0.0
ROUND_TRIP = 0.0        # the same FMUs and structure: identical
SSD_HEAD = ('<?xml version="1.0" encoding="UTF-8"?>\n<ssd:SystemStructureDescription '
            'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
            'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
            'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
            'xmlns:oms="https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd" ')


@pytest.fixture(scope="module")
def demo_ssp(fmus_built, tmp_path_factory) -> Path:
    return export_ssp(DEMO, tmp_path_factory.mktemp("ssp") / "lag_loop.ssp")


@pytest.mark.parametrize("stop", [2.0, 7.0])
def test_export_stop_is_the_stop_time_written(fmus_built, tmp_path, capsys, stop):
    """`export-ssp --stop T` writes T as DefaultExperiment stopTime (earlier or later than the
    scenario's, as export-osp writes it as EndTime); a T off the step grid is refused."""
    out = tmp_path / "demo.ssp"
    assert main(["export-ssp", str(DEMO), str(out), "--stop", str(stop)]) == 0
    with zipfile.ZipFile(out) as z:
        ssd = z.read("SystemStructure.ssd").decode()
    assert f'stopTime="{stop!r}"' in ssd
    assert check_scenario(out).scenario.n_steps == round(stop / 0.001)
    assert main(["export-ssp", str(DEMO), str(tmp_path / "off.ssp"), "--stop", "1.0005"]) == 2
    assert "--stop: stop - start = 1.0005 s is not a whole number of steps of 0.001 s" in capsys.readouterr().err
    assert not (tmp_path / "off.ssp").exists()


def test_export_is_schema_valid_and_holds_components_connections_parameters(demo_ssp):
    with zipfile.ZipFile(demo_ssp) as z:
        names = set(z.namelist())
        ssd = z.read("SystemStructure.ssd")
    assert names == {"SystemStructure.ssd", "resources/marine-fmu-notes.txt"} | {
        f"resources/{n}.fmu" for n in ("step", "sum", "gain", "saturation_1", "lag")}
    assert validate_ssd(ssd) == []
    import xml.etree.ElementTree as ET

    root = ET.fromstring(ssd)
    comps = {c.get("name"): c for c in root.iterfind("ssd:System/ssd:Elements/ssd:Component", NS)}
    assert comps["plant"].get("source") == "resources/lag.fmu"
    vals = {p.get("name"): float(p.find("ssv:Real", NS).get("value"))
            for p in comps["sat"].iterfind(".//ssv:Parameter", NS)}
    assert vals == {"lower[1]": -2.0, "upper[1]": 2.0}
    conns = {(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
             for c in root.iterfind("ssd:System/ssd:Connections/ssd:Connection", NS)}
    assert ("sat", "y", "plant", "u") in conns and len(conns) == 5
    de = root.find("ssd:DefaultExperiment", NS)
    assert (float(de.get("startTime")), float(de.get("stopTime"))) == (0.0, 5.0)


def test_schema_validation_catches_a_broken_ssd():
    bad = SSD_HEAD.encode() + b'version="1.0"><ssd:System/></ssd:SystemStructureDescription>'
    problems = validate_ssd(bad)
    assert problems and any("name" in p for p in problems)     # name is required on both


def test_run_of_the_exported_ssp_equals_the_toml_run(demo_ssp):
    a, b = run_scenario(DEMO), run_scenario(demo_ssp)
    assert a.ok and b.ok, (a.error, b.error)
    assert a.columns == b.columns
    np.testing.assert_allclose(b.table, a.table, rtol=0, atol=ROUND_TRIP)


def test_units_delays_and_step_multiples_survive_the_round_trip(fmus_built, tmp_path):
    xml = lag_xml("mlag").replace('<Real start="0"/></ScalarVariable>\n    <ScalarVariable name="y"',
                                  '<Real start="0" unit="m"/></ScalarVariable>\n    <ScalarVariable name="y"')
    xml = xml.replace('initial="calculated"><Real/>', 'initial="calculated"><Real unit="m"/>')
    xml = xml.replace('<Unit name="s">', '<Unit name="m"><BaseUnit m="1"/></Unit><Unit name="s">')
    build_c_fmu("lag", tmp_path, "mlag", xml)
    units = scenario(
        {"a": {"fmu": "mlag.fmu", "parameters": {"T": 0.3}},
         "b": {"fmu": "mlag.fmu", "step_multiple": 2, "parameters": {"T": 0.1, "K": -0.5}},
         "src": {"fmu": "step", "parameters": {"t_step": 0.5}},
         "s": "sum"},
        [("src.y", "s.u1"), ("b.y", "s.u2", {"delay": 1, "initial": 0.25}), ("s.y", "a.u"), ("a.y", "b.u")],
        stop=2.0, step=0.01, output={"variables": ["a.y", "b.y"], "interval": 5})
    units["title"] = "two lags in a delayed loop, one at half rate"
    scen = write(tmp_path, units, "units.toml")

    with pytest.warns(UserWarning, match=r"^warning: connection b\.y -> s\.u2 has delay = 1, which SSP 1\.0 cannot "
                                         r"express: units\.ssp keeps it only in a marine-fmu annotation"):
        out = export_ssp(scen, tmp_path / "units.ssp")
    ssd = zipfile.ZipFile(out).read("SystemStructure.ssd").decode()
    assert validate_ssd(ssd.encode()) == []
    assert '<ssc:Unit name="m">' in ssd and '<ssc:BaseUnit m="1" />' in ssd
    assert 'stepMultiple="2"' in ssd and 'delay="1" initial="0.25"' in ssd
    a, b = run_scenario(scen), run_scenario(out)
    assert a.ok and b.ok, (a.error, b.error)
    assert a.columns == b.columns == ["time", "a.y", "b.y"]
    np.testing.assert_allclose(b.table, a.table, rtol=0, atol=ROUND_TRIP)
    st = check_scenario(out)
    assert st.components[st.index("b")].step_multiple == 2 and st.scenario.title.startswith("two lags")


FMPY_SCRIPT = textwrap.dedent("""
    import json, sys
    import numpy as np
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet, find_components, read_ssd
    path, out = sys.argv[1], sys.argv[2]
    ssd = read_ssd(path)                      # validates against the SSP 1.0 schema too
    ps = ParameterSet(name="bindings")
    for c in find_components(ssd.system):
        for b in c.parameterBindings:
            for s in b.parameterValues:
                for p in s.parameters:
                    ps.parameters.append(Parameter(name=c.name + "." + p.name, type=p.type, value=p.value))
    r = simulate_ssp(path, stop_time=5.0, step_size=0.001, parameter_set=ps)
    np.save(out, r)
""")


def test_fmpy_ssp_simulates_our_export_like_our_jacobi_mode(demo_ssp, tmp_path):
    script = tmp_path / "fmpy_run.py"
    script.write_text(FMPY_SCRIPT)
    proc = subprocess.run([sys.executable, str(script), str(demo_ssp), str(tmp_path / "r.npy")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    r = np.load(tmp_path / "r.npy")
    jac = tmp_path / "jacobi.toml"
    jac.write_text(DEMO.read_text().replace('step = 0.001', 'step = 0.001\nalgorithm = "jacobi"', 1)
                   .replace("interval = 10", "interval = 1"))
    ours = run_scenario(jac)
    assert ours.ok, ours.error
    assert len(r) == len(ours.time) - 1
    for name in ("ref.y", "ctrl.y", "sat.y", "sat.delta", "plant.y"):
        np.testing.assert_allclose(r[name], ours.signal(name)[1:], rtol=0, atol=FMPY_VS_JACOBI, err_msg=name)
    assert abs(ours.signal("plant.y")[-1] - 0.8) < 1e-3


# -- import of an SSP in the shape another tool writes (OMSimulator's layout, by hand) ---------------
OMS_SSD = SSD_HEAD + """name="demo" version="1.0">
  <ssd:System name="root">
    <ssd:ParameterBindings>
      <ssd:ParameterBinding source="resources/root.ssv"/>
    </ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="ref" type="application/x-fmu-sharedlibrary" source="resources/0001_ref.fmu">
        <ssd:Connectors>
          <ssd:Connector name="y" kind="output"><ssc:Real/><ssd:ConnectorGeometry x="1.0" y="0.5"/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ElementGeometry x1="10" y1="10" x2="30" y2="30"/>
      </ssd:Component>
      <ssd:Component name="err" type="application/x-fmu-sharedlibrary" source="resources/0002_err.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u1" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="u2" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="ctrl" type="application/x-fmu-sharedlibrary" source="resources/0003_ctrl.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding prefix="ctrl.">
            <ssd:ParameterValues>
              <ssv:ParameterSet version="1.0" name="gains">
                <ssv:Parameters>
                  <ssv:Parameter name="ctrl.k"><ssv:Real value="4"/></ssv:Parameter>
                </ssv:Parameters>
              </ssv:ParameterSet>
            </ssd:ParameterValues>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="sat" type="application/x-fmu-sharedlibrary" source="resources/0004_sat.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="delta" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="plant" type="application/x-fmu-sharedlibrary" source="resources/0005_plant.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="ref" startConnector="y" endElement="err" endConnector="u1"/>
      <ssd:Connection startElement="plant" startConnector="y" endElement="err" endConnector="u2">
        <ssc:LinearTransformation factor="1" offset="0"/>
      </ssd:Connection>
      <ssd:Connection startElement="err" startConnector="y" endElement="ctrl" endConnector="u"/>
      <ssd:Connection startElement="ctrl" startConnector="y" endElement="sat" endConnector="u"/>
      <ssd:Connection startElement="sat" startConnector="y" endElement="plant" endConnector="u"/>
    </ssd:Connections>
    <ssd:Annotations>
      <ssc:Annotation type="org.openmodelica">
        <oms:Annotations>
          <oms:SimulationInformation>
            <oms:FixedStepMaster description="oms-ma" stepSize="0.001000" absoluteTolerance="0.000100" relativeTolerance="0.000100"/>
          </oms:SimulationInformation>
        </oms:Annotations>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0.000000" stopTime="5.000000">
    <ssd:Annotations>
      <ssc:Annotation type="org.openmodelica">
        <oms:Annotations><oms:SimulationInformation resultFile="demo_res.mat" loggingInterval="0.000000" bufferSize="10" signalFilter="resultFile"/></oms:Annotations>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""
ROOT_SSV = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="parameters">
  <ssv:Parameters>
    <ssv:Parameter name="ref.t_step"><ssv:Real value="1" unit="s"/></ssv:Parameter>
    <ssv:Parameter name="ref.y0"><ssv:Real value="0"/></ssv:Parameter>
    <ssv:Parameter name="ref.y1"><ssv:Real value="1"/></ssv:Parameter>
    <ssv:Parameter name="err.k1"><ssv:Real value="1"/></ssv:Parameter>
    <ssv:Parameter name="err.k2"><ssv:Real value="-1"/></ssv:Parameter>
    <ssv:Parameter name="sat.lower[1]"><ssv:Real value="-2"/></ssv:Parameter>
    <ssv:Parameter name="sat.upper[1]"><ssv:Real value="2"/></ssv:Parameter>
    <ssv:Parameter name="plant.T"><ssv:Real value="0.5" unit="s"/></ssv:Parameter>
    <ssv:Parameter name="plant.K"><ssv:Real value="1"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>
"""
OMS_FMUS = {"0001_ref": "step", "0002_err": "sum", "0003_ctrl": "gain", "0004_sat": "saturation_1", "0005_plant": "lag"}


def write_ssp(path: Path, ssd: str, fmu_dir: Path, extra: dict[str, str] | None = None, fmus=OMS_FMUS) -> Path:
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("SystemStructure.ssd", ssd)
        for arc, name in fmus.items():
            z.write(fmu_dir / f"{name}.fmu", f"resources/{arc}.fmu")
        for arc, text in (extra or {}).items():
            z.writestr(arc, text)
    return path


def test_hand_written_ssp_in_another_tools_shape_runs_like_the_toml(fmus_built, tmp_path):
    ssp = write_ssp(tmp_path / "demo.ssp", OMS_SSD, fmus_built, {"resources/root.ssv": ROOT_SSV})
    assert validate_ssd(OMS_SSD.encode()) == []
    st = check_scenario(ssp)
    assert st.scenario.step == 0.001 and st.scenario.stop == 5.0      # OMSimulator's FixedStepMaster
    assert dict((v.name, val) for v, val in st.components[st.index("ctrl")].params) == {"k": 4.0}
    res = run_scenario(ssp)
    ref = run_scenario(DEMO)
    assert res.ok, res.error
    # every output is recorded (no annotation): compare on the demo's recording grid
    np.testing.assert_allclose(res.signal("plant.y")[::10], ref.signal("plant.y"), rtol=0, atol=ROUND_TRIP)
    np.testing.assert_allclose(res.signal("sat.delta")[::10], ref.signal("sat.delta"), rtol=0, atol=ROUND_TRIP)


def test_unconnected_input_of_an_ssp_keeps_its_fmu_start_value(fmus_built, tmp_path):
    ssd = SSD_HEAD + """name="one" version="1.0"><ssd:System name="root"><ssd:Elements>
      <ssd:Component name="plant" source="resources/lag.fmu"/></ssd:Elements></ssd:System>
      <ssd:DefaultExperiment stopTime="1"/></ssd:SystemStructureDescription>"""
    ssp = write_ssp(tmp_path / "one.ssp", ssd, fmus_built, fmus={"lag": "lag"})
    with pytest.raises(ScenarioError) as info:
        check_scenario(ssp)
    # Each once, in the SSD's terms: not also as a [simulation] key the archive has no place for.
    assert len(info.value.problems) == 1, info.value.problems
    assert info.value.problems[0].startswith("one.ssp: no step size: expected the annotation")
    no_stop = ssd.replace('<ssd:DefaultExperiment stopTime="1"/>', '<ssd:DefaultExperiment/>')
    with pytest.raises(ScenarioError) as info:
        check_scenario(write_ssp(tmp_path / "nostop.ssp", no_stop, fmus_built, fmus={"lag": "lag"}))
    assert len(info.value.problems) == 2, info.value.problems
    assert info.value.problems[0] == "nostop.ssp: no stop time: expected <ssd:DefaultExperiment stopTime=...>"
    ssd2 = ssd.replace("</ssd:Elements></ssd:System>", """</ssd:Elements><ssd:Annotations>
      <ssc:Annotation type="org.marine-fmu.scenario"><mf:Simulation xmlns:mf="urn:marine-fmu:scenario" step="0.1"/>
      </ssc:Annotation></ssd:Annotations></ssd:System>""")
    st = check_scenario(write_ssp(tmp_path / "two.ssp", ssd2, fmus_built, fmus={"lag": "lag"}))
    src = st.components[0].inputs["u"]
    assert (src.kind, src.value) == ("fixed", 0.0)


@pytest.mark.parametrize("edit, match", [
    (("</ssd:ParameterValues>\n          </ssd:ParameterBinding>",
      "</ssd:ParameterValues><ssd:ParameterMapping/>\n          </ssd:ParameterBinding>"),
     r"ssd:ParameterMapping: expected an inline ssm:ParameterMapping or a source naming an \.ssm file, got neither"),
    (('<ssc:LinearTransformation factor="1" offset="0"/>',
      '<ssc:IntegerMappingTransformation><ssc:MapEntry source="1" target="2"/></ssc:IntegerMappingTransformation>'),
     r"connection plant\.y -> err\.u2: map needs a Boolean, integer or Enumeration source, and y is Real"),
    (('source="resources/0005_plant.fmu">', 'source="resources/0005_plant.fmu" implementation="ModelExchange">'),
     r"\[components\.plant\]\.interface: 0005_plant\.fmu does not offer model-exchange \(it offers co-simulation\)"),
    (('source="resources/0005_plant.fmu">', 'source="../plant.fmu">'),
     r"component 'plant': source '\.\./plant\.fmu': expected a path inside the archive"),
    (('<ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>\n          <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>\n        </ssd:Connectors>\n      </ssd:Component>\n    </ssd:Elements>',
      '<ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>\n          <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>\n        </ssd:Connectors>\n      </ssd:Component>\n      <ssd:System name="sub"/>\n    </ssd:Elements>'),
     r"system 'root' contains nested systems"),
    (('stopTime="5.000000"', 'stopTime="five"'), r"does not validate against the SSP 1\.0 schema: line \d+: .*stopTime"),
    (('<ssd:Connection startElement="ref" startConnector="y" endElement="err" endConnector="u1"/>',
      '<ssd:Connection startConnector="y" endElement="err" endConnector="u1"/>'),
     r"connections to the system's own connectors are not supported"),
])
def test_ssp_features_the_master_does_not_have_are_refused_by_name(fmus_built, tmp_path, edit, match):
    old, new = edit
    assert old in OMS_SSD
    ssd = OMS_SSD.replace(old, new)
    ssp = write_ssp(tmp_path / "bad.ssp", ssd, fmus_built, {"resources/root.ssv": ROOT_SSV})
    with pytest.raises(ScenarioError, match=match):
        check_scenario(ssp)


def test_connector_unit_that_differs_from_the_fmus_is_refused(fmus_built, tmp_path):
    ssd = OMS_SSD.replace('<ssd:Connector name="y" kind="output"><ssc:Real/><ssd:ConnectorGeometry',
                          '<ssd:Connector name="y" kind="output"><ssc:Real unit="m"/><ssd:ConnectorGeometry')
    # the step source's y has no unit: "" is unspecified and matches anything, so this is accepted
    ok = write_ssp(tmp_path / "ok.ssp", ssd, fmus_built, {"resources/root.ssv": ROOT_SSV})
    check_scenario(ok)
    ssd = OMS_SSD.replace('<ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>\n          <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>\n        </ssd:Connectors>\n      </ssd:Component>\n    </ssd:Elements>',
                          '<ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>\n          <ssd:Connector name="T" kind="parameter"><ssc:Real unit="min"/></ssd:Connector>\n        </ssd:Connectors>\n      </ssd:Component>\n    </ssd:Elements>')
    bad = write_ssp(tmp_path / "bad.ssp", ssd, fmus_built, {"resources/root.ssv": ROOT_SSV})
    with pytest.raises(ScenarioError, match=r"connector 'T' declares unit 'min', the FMU's variable has 's': "
                                            r"unit conversion is not supported"):
        check_scenario(bad)


def test_zip_slip_ssp_is_refused_and_nothing_is_written(fmus_built, tmp_path):
    inner = tmp_path / "in"
    inner.mkdir()
    ssp = write_ssp(inner / "slip.ssp", OMS_SSD, fmus_built, {"resources/root.ssv": ROOT_SSV,
                                                               "../../slipped.txt": "x"})
    with pytest.raises(ScenarioError, match=r"slip\.ssp: refused: entry '\.\./\.\./slipped\.txt' escapes"):
        check_scenario(ssp)
    assert not list(tmp_path.rglob("slipped.txt")) and not (tmp_path.parent / "slipped.txt").exists()


def test_cli_export_then_run_the_ssp(fmus_built, tmp_path, capsys):
    out = tmp_path / "demo.ssp"
    assert main(["export-ssp", str(DEMO), str(out)]) == 0
    printed = capsys.readouterr()
    assert "wrote" in printed.out and printed.err == ""      # no delayed connection, nothing to warn about
    assert main(["run", str(out), "--out", str(tmp_path / "res"), "--no-plot", "-q"]) == 0
    info = json.loads((tmp_path / "res" / "run.json").read_text())
    assert info["ok"] and info["scenario"] == str(out)
    assert main(["export-ssp", str(DEMO), str(tmp_path / "demo.zip")]) == 2
    assert "expected an output file name ending in .ssp" in capsys.readouterr().err


def test_cli_export_warns_of_each_delayed_connection_that_other_tools_will_run_without_it(fmus_built, tmp_path,
                                                                                        capsys):
    text = DEMO.read_text(encoding="utf-8").replace('from = "plant.y"\nto = "err.u2"',
                                                    'from = "plant.y"\nto = "err.u2"\ndelay = 1')
    scen = tmp_path / "delayed.toml"
    scen.write_text(text, encoding="utf-8")
    assert main(["export-ssp", str(scen), str(tmp_path / "d.ssp")]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err == ["warning: connection plant.y -> err.u2 has delay = 1, which SSP 1.0 cannot express: d.ssp keeps "
                   "it only in a marine-fmu annotation, which other tools ignore, so they will run this connection "
                   "without the delay, i.e. another model (libcosim does, measured on the MPC cases); only this "
                   "project's master reads it back as written"]
    assert main(["export-ssp", str(tmp_path / "d.ssp"), str(tmp_path / "again.ssp")]) == 0   # an SSP's too
    assert "plant.y -> err.u2 has delay = 1" in capsys.readouterr().err
