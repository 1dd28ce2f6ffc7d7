"""`check` refuses what the master cannot run, naming the FMU and the reason, before any FMU code runs.

Most FMUs here are a modelDescription.xml and a placeholder library: `check` reads only the XML and
the archive listing, so a placeholder is enough and proves nothing is loaded. The variable-step case
uses the real C lag so that the accepted variant can also run.
"""
from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

from orchestration import run_scenario
from orchestration.master.api import check_scenario
from orchestration.cli import main
from orchestration.errors import ScenarioError

from tests.core.helpers import scenario, write

from .cfmu import build_c_fmu, lag_xml

pytestmark = pytest.mark.fmu

FMI2_CS = '<CoSimulation modelIdentifier="m" canHandleVariableCommunicationStepSize="true"/>'
FMI2_VARS = """<ModelVariables>
  <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
  <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
</ModelVariables>
<ModelStructure><Outputs><Unknown index="2" dependencies=""/></Outputs></ModelStructure>"""


def fmi2_xml(interface: str = FMI2_CS, variables: str = FMI2_VARS) -> str:
    return (f'<?xml version="1.0"?>\n<fmiModelDescription fmiVersion="2.0" modelName="m" guid="{{1}}">'
            f"{interface}{variables}</fmiModelDescription>")


def fmi3_xml(variables: str) -> str:
    return (f'<?xml version="1.0"?>\n<fmiModelDescription fmiVersion="3.0" modelName="m" instantiationToken="{{1}}">'
            f'<CoSimulation modelIdentifier="m" canHandleVariableCommunicationStepSize="true"/>'
            f'<ModelVariables><Float64 name="time" valueReference="99" causality="independent" variability="continuous"/>'
            f"{variables}</ModelVariables><ModelStructure/></fmiModelDescription>")


def fake_fmu(path: Path, xml: str, libs: tuple[str, ...] = ("binaries/linux64/m.so",), extra=()) -> Path:
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", xml)
        for lib in libs:
            z.writestr(lib, b"not loaded by check")
        for info, data in extra:
            z.writestr(info, data)
    return path


def one_fmu(tmp_path: Path, fmu_name: str, u: float = 0.0, stop: float = 1.0, step: float = 0.1,
            **component: object) -> Path:
    """A scenario of one component ``x`` running ``fmu_name`` with its input ``u`` fixed."""
    return write(tmp_path, scenario({"x": {"fmu": fmu_name, **component, "inputs": {"u": u}}}, stop=stop, step=step),
                 "s.toml")


def refused(path: Path, match: str) -> ScenarioError:
    with pytest.raises(ScenarioError, match=match) as ei:
        check_scenario(path)
    # run refuses it the same way, before instantiating anything: never a crash mid-run
    with pytest.raises(ScenarioError, match=match):
        run_scenario(path)
    return ei.value


def test_fmu_without_either_interface_is_refused(tmp_path):
    fake_fmu(tmp_path / "none.fmu", fmi2_xml(""))
    refused(one_fmu(tmp_path, "none.fmu"), r"\[components\.x\]: none\.fmu cannot be run: neither co-simulation nor "
                                           r"model exchange")


def test_model_exchange_only_fmu_is_checked_for_its_own_library(tmp_path):
    # a Model Exchange FMU runs (tests/exchange/test_model_exchange_slot.py); its binary is checked
    # under the <ModelExchange> element's modelIdentifier
    fake_fmu(tmp_path / "me.fmu", fmi2_xml('<ModelExchange modelIdentifier="mm"/>'))
    refused(one_fmu(tmp_path, "me.fmu"), r"me\.fmu cannot be run: no binaries/linux64/mm\.so for modelIdentifier "
                                         r"'mm' \(found: binaries/linux64/m\.so\)")


def test_fmi1_model_exchange_fmu_is_refused(tmp_path):
    # FMI 1.0 co-simulation runs (tests/exchange/test_osp.py); an FMI 1.0 model (no <Implementation>) does not
    fake_fmu(tmp_path / "old.fmu", '<?xml version="1.0"?><fmiModelDescription fmiVersion="1.0" modelName="m"/>')
    refused(one_fmu(tmp_path, "old.fmu"),
            r"old\.fmu cannot be run: an FMI 1\.0 model-exchange FMU: this master runs FMI 1\.0 co-simulation FMUs only")


def test_an_fmu_of_an_unknown_fmi_version_is_refused(tmp_path):
    fake_fmu(tmp_path / "new.fmu", '<?xml version="1.0"?><fmiModelDescription fmiVersion="4.0" modelName="m"/>')
    refused(one_fmu(tmp_path, "new.fmu"), r"new\.fmu cannot be run: FMI 4\.0 is not supported: this master runs "
                                          r"FMI 1\.0 \(co-simulation\), 2\.0 and 3\.0 FMUs")


def test_fmu_without_a_binary_for_this_platform_is_refused(tmp_path):
    build_c_fmu("lag", tmp_path, "winlag", lag_xml("winlag"), platform="win64")
    refused(one_fmu(tmp_path, "winlag.fmu"),
            r"winlag\.fmu cannot be run: no binary for this platform \(linux64\); binaries in the FMU: win64")


def test_fmu_whose_library_is_not_named_after_its_model_identifier_is_refused(tmp_path):
    fake_fmu(tmp_path / "wrong.fmu", fmi2_xml(), libs=("binaries/linux64/other.so",))
    refused(one_fmu(tmp_path, "wrong.fmu"),
            r"wrong\.fmu cannot be run: no binaries/linux64/m\.so for modelIdentifier 'm' "
            r"\(found: binaries/linux64/other\.so\)")


def test_binary_output_is_refused_where_the_scenario_records_it(tmp_path):
    v = ('<Float64 name="u" valueReference="0" causality="input" start="0"/>'
         '<Binary name="y" valueReference="1" causality="output"/>')
    fake_fmu(tmp_path / "bin.fmu", fmi3_xml(v), libs=("binaries/x86_64-linux/m.so",))
    p = write(tmp_path, scenario({"x": {"fmu": "bin.fmu", "inputs": {"u": 0.0}}}, output={"variables": ["x.y"]}),
              "s.toml")
    refused(p, r"\[output\]\.variables: x\.y is Binary: Binary values \(byte strings\) are not exchanged")


def test_fmi3_clock_is_refused_by_name(tmp_path):
    v = ('<Float64 name="u" valueReference="0" causality="input" start="0"/>'
         '<Clock name="tick" valueReference="1" causality="input" intervalVariability="constant"/>')
    fake_fmu(tmp_path / "clk.fmu", fmi3_xml(v), libs=("binaries/x86_64-linux/m.so",))
    refused(one_fmu(tmp_path, "clk.fmu"), r"clk\.fmu cannot be run: variable 'tick' is a Clock: FMI 3 Clocks need")


def test_fmi3_array_variable_is_exchanged_as_its_elements(tmp_path):
    # no longer refused (issue 12): a fixed value is taken by every element; tests/exchange/test_arrays.py
    v = ('<Float64 name="u" valueReference="0" causality="input" start="0 0 0"><Dimension start="3"/></Float64>'
         '<Float64 name="y" valueReference="1" causality="output"/>')
    fake_fmu(tmp_path / "arr.fmu", fmi3_xml(v), libs=("binaries/x86_64-linux/m.so",))
    st = check_scenario(one_fmu(tmp_path, "arr.fmu", u=2.0))
    assert {n: s.value for n, s in st.components[0].inputs.items()} == {"u[1]": 2.0, "u[2]": 2.0, "u[3]": 2.0}


def test_every_reason_is_listed_at_once(tmp_path):
    fake_fmu(tmp_path / "none.fmu", fmi2_xml(""))
    fake_fmu(tmp_path / "old.fmu", '<?xml version="1.0"?><fmiModelDescription fmiVersion="1.0" modelName="m"/>')
    p = write(tmp_path, scenario({"a": "none.fmu", "b": "old.fmu"}, stop=1.0, step=0.1), "two.toml")
    err = refused(p, "none.fmu")
    assert any("old.fmu" in q for q in err.problems) and any("none.fmu" in q for q in err.problems)


def test_check_command_exits_2_and_prints_the_reason(tmp_path, capsys):
    fake_fmu(tmp_path / "none.fmu", fmi2_xml(""))
    assert main(["check", str(one_fmu(tmp_path, "none.fmu"))]) == 2
    assert "none.fmu cannot be run: neither co-simulation nor model exchange" in capsys.readouterr().err


# -- variable communication step sizes ----------------------------------------------------------
@pytest.fixture
def fixed_step_lag(tmp_path) -> Path:
    xml = lag_xml("fixlag").replace('canHandleVariableCommunicationStepSize="true"',
                                    'canHandleVariableCommunicationStepSize="false"')
    return build_c_fmu("lag", tmp_path, "fixlag", xml)


def test_fixed_step_fmu_refused_when_its_last_step_would_be_shorter(tmp_path, fixed_step_lag):
    # 10 base steps, step_multiple 3: the last macro step would be 1 base step long
    p = one_fmu(tmp_path, "fixlag.fmu", step_multiple=3)
    refused(p, r"x: fixlag\.fmu declares canHandleVariableCommunicationStepSize=\"false\", but with "
               r"step_multiple = 3 its last step would be 0\.1 s instead of 0\.3 s")


def test_fixed_step_fmu_accepted_when_the_horizon_fits_and_refused_for_a_stop_that_does_not(tmp_path, fixed_step_lag):
    p = one_fmu(tmp_path, "fixlag.fmu", step_multiple=3, stop=1.2)
    res = run_scenario(p)
    assert res.ok, res.error
    with pytest.raises(ScenarioError, match=r"--stop - start = 10 base steps, not a multiple of 3"):
        run_scenario(p, stop=1.0)


# -- archives that would write outside their folder (zip slip) ---------------------------------------
def _symlink_entry(name: str, target: str) -> tuple[zipfile.ZipInfo, bytes]:
    info = zipfile.ZipInfo(name)
    info.external_attr = (0o120777 << 16)
    return info, target.encode()


@pytest.mark.parametrize("entry, match", [
    (("../escaped.txt", b"x"), r"entry '\.\./escaped\.txt' escapes the extraction folder"),
    (("resources/../../escaped.txt", b"x"), r"entry .resources/\.\./\.\./escaped\.txt. escapes the extraction folder"),
    (("/tmp/escaped_abs.txt", b"x"), r"entry '/tmp/escaped_abs\.txt' has an absolute path"),
    (_symlink_entry("resources/link", "/etc/passwd"), r"entry 'resources/link' is a symbolic link"),
])
def test_unsafe_fmu_archive_is_refused_by_check_and_nothing_is_written(tmp_path, entry, match):
    from .cfmu import build_lag

    inner = tmp_path / "inner"
    inner.mkdir()
    good = build_lag(inner)
    bad = inner / "bad.fmu"
    with zipfile.ZipFile(good) as src, zipfile.ZipFile(bad, "w") as dst:
        for info in src.infolist():
            dst.writestr(info, src.read(info))
        dst.writestr(*entry)
    p = one_fmu(inner, "bad.fmu", u=1.0)
    before = set(tmp_path.rglob("*"))
    refused(p, r"\[components\.x\]: bad\.fmu: refused: " + match)
    assert set(tmp_path.rglob("*")) == before
    assert not Path("/tmp/escaped_abs.txt").exists()


def test_safe_extract_refuses_before_writing_anything(tmp_path):
    from orchestration.fmi.archive import ArchiveError, safe_extract

    bad = tmp_path / "bad.zip"
    with zipfile.ZipFile(bad, "w") as z:
        z.writestr("ok.txt", b"fine")
        z.writestr("../../escaped.txt", b"x")
    with pytest.raises(ArchiveError, match=r"bad\.zip: refused: entry '\.\./\.\./escaped\.txt' escapes"):
        safe_extract(bad, tmp_path / "out")
    assert not (tmp_path / "out").exists()
    assert not (tmp_path.parent / "escaped.txt").exists()
