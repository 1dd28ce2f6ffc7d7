"""Non-conforming model descriptions (issue 17): a usable FMU whose model description breaks the
standard loads with a warning naming it and its problems; ``--strict`` refuses it."""
from __future__ import annotations

import pytest

from orchestration import check_scenario, run_scenario
from orchestration.cli import main
from orchestration.errors import ScenarioError

from .cfmu import build_c_fmu, lag_xml

pytestmark = pytest.mark.fmu


def _scenario(tmp_path, xml: str, name: str):
    build_c_fmu("lag", tmp_path, name, xml)
    p = tmp_path / f"{name}.toml"
    p.write_text(f'[simulation]\nstop = 1.0\nstep = 0.01\n[components.lag]\nfmu = "{name}.fmu"\n'
                 f'[components.lag.inputs]\nu = 1.0\n')
    return p


def test_duplicate_variable_names_load_with_a_warning_and_strict_refuses(tmp_path, capsys):
    # a second variable named K (the x0 parameter renamed), as in published FMI 1.0 demo FMUs
    scen = _scenario(tmp_path, lag_xml("duplag").replace('<ScalarVariable name="x0"', '<ScalarVariable name="K"'),
                     "duplag")
    st = check_scenario(scen)
    warning = [n for n in st.notes if n.startswith("warning: lag: duplag.fmu's model description")]
    assert warning == ["warning: lag: duplag.fmu's model description does not conform to the standard: The "
                       "variable name \"K\" (line 11) is not unique.; loaded anyway (--strict refuses it)"]
    assert run_scenario(scen).ok
    with pytest.raises(ScenarioError, match=r"lag: duplag.fmu's model description does not conform to the standard: "
                                            r"The variable name \"K\" \(line 11\) is not unique.; refused by --strict"):
        check_scenario(scen, strict=True)
    assert main(["check", str(scen), "--strict"]) == 2
    assert main(["run", str(scen), "--strict", "--out", str(tmp_path / "out"), "--no-plot", "-q"]) == 2
    assert "refused by --strict" in capsys.readouterr().err


def test_a_missing_start_value_is_named_too(tmp_path):
    xml = lag_xml("nostart").replace('variability="fixed"><Real start="1" unit="s"/>', 'variability="fixed"><Real unit="s"/>')
    st = check_scenario(_scenario(tmp_path, xml, "nostart"))
    assert any('nostart.fmu\'s model description does not conform to the standard: Variable "T" (line 9) has no '
               'start value' in n for n in st.notes)


def test_a_conforming_fmu_gets_no_warning(tmp_path):
    st = check_scenario(_scenario(tmp_path, lag_xml("goodlag"), "goodlag"), strict=True)
    assert not [n for n in st.notes if "does not conform" in n]
