"""SSP 2.0 and parameter mappings (issue 25): import of 1.0 and 2.0 files, each checked against its
own schema (1.0: the normative XSD; 2.0: orchestration/formats/ssp2_schema.py), ``.ssm`` mappings
and ``.ssv`` sets applied, and ``export-ssp --ssp-version 2.0``. The oracle of every run is the
TOML scenario the SSP describes: the same FMUs and values give the same rows, to the bit."""
from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest

from orchestration import run_scenario
from orchestration.cli import main
from orchestration.errors import ScenarioError
from orchestration.exchange.ssp_write import export_ssp
from orchestration.formats.ssp_schema import NS, validate, validate_ssd
from orchestration.master.api import check_scenario

from .conftest import DEMO
from .test_ssp import OMS_SSD, ROOT_SSV, write_ssp

pytestmark = pytest.mark.fmu

SSM_NS = 'xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping"'
SSV_NS = ('xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
          'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"')
CTRL_BINDING = """        <ssd:ParameterBindings>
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
"""


def _tuning(version: str) -> dict[str, str]:
    """A parameter set in percent and its mapping onto the controller's gain: ``gain_pct`` is
    renamed ``ctrl.k`` and scaled by 0.01 (400 % -> k = 4, the demo's gain); ``unused`` is in
    no mapping entry, so it is not applied (it names no variable: applied, check would refuse it)."""
    ssv = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet {SSV_NS} version="{version}" name="tuning">
  <ssv:Parameters>
    <ssv:Parameter name="gain_pct"><ssv:{'Float64' if version == '2.0' else 'Real'} value="400"/></ssv:Parameter>
    <ssv:Parameter name="unused"><ssv:Real value="7"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>
"""
    ssm = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssm:ParameterMapping {SSM_NS} xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="{version}">
  <ssm:MappingEntry source="gain_pct" target="ctrl.k"><ssc:LinearTransformation factor="0.01" offset="0"/></ssm:MappingEntry>
</ssm:ParameterMapping>
"""
    return {"resources/tuning.ssv": ssv, "resources/tuning.ssm": ssm}


def _oms_ssd(version: str) -> str:
    """The demo system in OMSimulator's layout (tests/exchange/test_ssp.py), as OMSimulator 2.x
    writes an SSP 2.0 (the SSP1 namespaces, version="2.0" on the SSD and its parameter sets), the
    controller's gain given through the mapped tuning set instead of inline."""
    ssd = OMS_SSD.replace('name="demo" version="1.0"', f'name="demo" version="{version}"')
    ssd = ssd.replace(CTRL_BINDING, "")
    ssd = ssd.replace('      <ssd:ParameterBinding source="resources/root.ssv"/>\n',
                      '      <ssd:ParameterBinding source="resources/root.ssv"/>\n'
                      '      <ssd:ParameterBinding source="resources/tuning.ssv">\n'
                      '        <ssd:ParameterMapping source="resources/tuning.ssm"/>\n'
                      '      </ssd:ParameterBinding>\n')
    assert ssd.count("tuning") == 2 and "ctrl.k" not in ssd
    return ssd


def _root_ssv(version: str) -> str:
    return ROOT_SSV.replace('version="1.0" name="parameters"', f'version="{version}" name="parameters"')


@pytest.mark.parametrize("version", ["1.0", "2.0"])
def test_an_ssm_mapping_renames_and_scales_a_parameter(fmus_built, tmp_path, version):
    ssd = _oms_ssd(version)
    ssp = write_ssp(tmp_path / "demo.ssp", ssd, fmus_built, {"resources/root.ssv": _root_ssv(version)} | _tuning(version))
    assert validate(ssd.encode())[1] == []
    st = check_scenario(ssp)
    assert {v.name: x for v, x in st.components[st.index("ctrl")].params} == {"k": 4.0}
    res, ref = run_scenario(ssp), run_scenario(DEMO)
    assert res.ok, res.error
    np.testing.assert_array_equal(res.signal("plant.y")[::10], ref.signal("plant.y"))


def test_an_inline_mapping_with_an_integer_map_and_a_2_0_parameter_set(fmus_built, tmp_path):
    ssd = _oms_ssd("2.0").replace('        <ssd:ParameterMapping source="resources/tuning.ssm"/>\n', f"""        <ssd:ParameterMapping>
          <ssm:ParameterMapping {SSM_NS} version="2.0">
            <ssm:MappingEntry source="gain_pct" target="ctrl.k"><ssc:LinearTransformation factor="0.02"/></ssm:MappingEntry>
          </ssm:ParameterMapping>
        </ssd:ParameterMapping>\n""")
    tuning = _tuning("2.0")
    tuning["resources/tuning.ssv"] = tuning["resources/tuning.ssv"].replace('value="400"', 'value="200"')
    ssp = write_ssp(tmp_path / "inline.ssp", ssd, fmus_built, {"resources/root.ssv": _root_ssv("2.0")} | tuning)
    st = check_scenario(ssp)
    assert {v.name: x for v, x in st.components[st.index("ctrl")].params} == {"k": 4.0}
    # the root set's values, applied by their names (no mapping on that binding)
    assert {v.name: x for v, x in st.components[st.index("plant")].params} == {"T": 0.5, "K": 1.0}


def test_a_2_0_file_is_checked_against_the_2_0_structure(fmus_built, tmp_path):
    files = {"resources/root.ssv": _root_ssv("2.0")} | _tuning("2.0")
    bad_kind = _oms_ssd("2.0").replace('<ssd:Connector name="u1" kind="input">', '<ssd:Connector name="u1" kind="sideways">')
    with pytest.raises(ScenarioError, match=r"does not validate against the SSP 2\.0 schema: .*Connector\[u1\]: "
                                            r"kind='sideways': expected one of input, output, parameter"):
        check_scenario(write_ssp(tmp_path / "kind.ssp", bad_kind, fmus_built, files))
    v3 = _oms_ssd("2.0").replace('version="2.0"', 'version="3.0"', 1)
    with pytest.raises(ScenarioError, match=r"version '3\.0': expected one of 1\.0, 2\.0"):
        check_scenario(write_ssp(tmp_path / "v3.ssp", v3, fmus_built, files))
    twice = dict(files)
    twice["resources/tuning.ssm"] = files["resources/tuning.ssm"].replace(
        "</ssm:ParameterMapping>", '<ssm:MappingEntry source="unused" target="ctrl.k"/></ssm:ParameterMapping>')
    with pytest.raises(ScenarioError, match=r"tuning\.ssm does not validate against the SSP 2\.0 schema: .*several "
                                            r"parameters are mapped to 'ctrl\.k'"):
        check_scenario(write_ssp(tmp_path / "twice.ssp", _oms_ssd("2.0"), fmus_built, twice))
    # a 2.0 type in a 1.0 file is refused by the 1.0 XSD
    assert validate(_oms_ssd("1.0").replace("<ssc:Real/>", "<ssc:Float64/>", 1).encode())[1]


@pytest.mark.parametrize("version", ["1.0", "2.0"])
def test_export_round_trip_in_both_versions(fmus_built, tmp_path, capsys, version):
    out = tmp_path / f"demo{version[0]}.ssp"
    args = ["export-ssp", str(DEMO), str(out)] + (["--ssp-version", version] if version == "2.0" else [])
    assert main(args) == 0
    assert f"(SSP {version}:" in capsys.readouterr().out
    with zipfile.ZipFile(out) as z:
        ssd = z.read("SystemStructure.ssd")
    root = ET.fromstring(ssd)
    assert root.get("version") == version
    types = {t.tag.rpartition("}")[2] for t in root.iterfind(".//ssd:Connector/*", NS)}
    assert types == ({"Real"} if version == "1.0" else {"Float64"})     # 2.0 names the machine type
    assert validate(ssd) == (version, [])
    assert (validate_ssd(ssd) == []) == (version == "1.0")              # the 1.0 XSD refuses a 2.0 file
    a, b = run_scenario(DEMO), run_scenario(out)
    assert b.ok, b.error
    np.testing.assert_array_equal(b.table, a.table)


def test_export_refuses_an_unknown_version(fmus_built, tmp_path):
    from orchestration.formats.ssp_schema import SspError
    with pytest.raises(SspError, match=r"SSP version '3\.0': expected 1\.0 or 2\.0"):
        export_ssp(DEMO, tmp_path / "x.ssp", version="3.0")
