"""Transformations on a connection (factor/offset, map): checked at `check`, applied in the loop,
carried through SSP export and import."""
from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from orchestration import run_scenario
from orchestration.errors import ScenarioError
from orchestration.master.api import check_scenario
from orchestration.master.transforms import Transform

from tests.core.helpers import scenario, write

REFMUS = Path(__file__).resolve().parents[1] / "data" / "refmus"


def _step_lag(y0: float, y1: float, conn_extra: dict | None = None) -> dict:
    comps = {"src": {"fmu": "step", "parameters": {"t_step": 0.3, "y0": y0, "y1": y1}},
             "plant": {"fmu": "lag", "parameters": {"T": 0.5, "K": 1.0}}}
    return scenario(comps, [("src.y", "plant.u", conn_extra or {})], stop=1.0, step=0.01)


@pytest.mark.parametrize("no_fmi", [False, True])
def test_factor_and_offset_give_the_run_of_the_transformed_source(fmus_built, tmp_path, no_fmi):
    # 2 * 0.25 + 0.5 = 1 and 2 * 1 + 0.5 = 2.5, exactly: the runs must be equal to the bit
    a = run_scenario(write(tmp_path, _step_lag(0.25, 1.0, {"factor": 2.0, "offset": 0.5}), "a.toml"), no_fmi=no_fmi)
    b = run_scenario(write(tmp_path, _step_lag(1.0, 2.5), "b.toml"), no_fmi=no_fmi)
    assert a.ok and b.ok, (a.error, b.error)
    np.testing.assert_array_equal(a.signal("plant.y"), b.signal("plant.y"))
    assert a.signal("src.y")[0] == 0.25            # the source's own value is recorded untransformed
    assert a.signal("plant.y")[-1] > 1.0


def test_a_delayed_transformed_edge_reads_its_initial_value_as_given(fmus_built, tmp_path):
    a = run_scenario(write(tmp_path, _step_lag(0.25, 1.0, {"factor": 2.0, "offset": 0.5, "delay": 1,
                                                            "initial": 1.0}), "a.toml"), no_fmi=True)
    b = run_scenario(write(tmp_path, _step_lag(1.0, 2.5, {"delay": 1, "initial": 1.0}), "b.toml"), no_fmi=True)
    np.testing.assert_array_equal(a.signal("plant.y"), b.signal("plant.y"))


def test_transform_keys_are_checked(fmus_built, tmp_path):
    def problems(extra):
        with pytest.raises(ScenarioError) as ei:
            check_scenario(write(tmp_path, _step_lag(0.0, 1.0, extra)))
        return "\n".join(ei.value.problems)
    assert "factor expected a finite number, got 'x'" in problems({"factor": "x"})
    assert "expected either factor/offset (a linear transformation) or map, got both" in \
        problems({"factor": 2.0, "map": {"1": 2}})
    assert "map needs a Boolean, integer or Enumeration source, and y is Real (use factor/offset for a float)" in \
        problems({"map": {"1": 2}})
    assert "map expected a table of source = target values, got 3" in problems({"map": 3})


def _feedthrough(tmp_path: Path, version: str) -> str:
    name = f"Feedthrough{version[3]}.fmu"
    shutil.copy(REFMUS / version / "Feedthrough.fmu", tmp_path / name)
    return name


def _ft_pair(ft: str, inputs: dict, conns: list) -> dict:
    return scenario({"a": {"fmu": ft, "inputs": inputs}, "b": ft}, conns, stop=0.3, step=0.1,
                    output={"variables": [f"b.{c[1].split('.')[1].replace('input', 'output')}" for c in conns]})


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_maps_of_booleans_integers_and_enumerations(tmp_path, version):
    ft = _feedthrough(tmp_path, version)
    integer = "Int32"
    enum_in = {"Enumeration_input": "Option 1"}
    conns = [(f"a.{integer}_output", f"b.{integer}_input", {"map": {"1": 5, "7": -2}}),
             ("a.Boolean_output", "b.Boolean_input", {"map": {"true": False, "false": True}}),
             ("a.Enumeration_output", "b.Enumeration_input", {"map": {"Option 1": "Option 2"}})]
    res = run_scenario(write(tmp_path, _ft_pair(ft, {f"{integer}_input": 1, "Boolean_input": True, **enum_in}, conns)))
    assert res.ok, res.error
    assert set(res.signal(f"b.{integer}_output")) == {5.0}
    assert set(res.signal("b.Boolean_output")) == {0.0}
    assert set(res.signal("b.Enumeration_output")) == {2.0}
    # a value the map does not list passes unchanged
    res = run_scenario(write(tmp_path, _ft_pair(ft, {f"{integer}_input": 3, "Boolean_input": False}, conns[:2])))
    assert set(res.signal(f"b.{integer}_output")) == {3.0} and set(res.signal("b.Boolean_output")) == {1.0}


def test_map_values_are_checked_against_both_types(tmp_path):
    ft = _feedthrough(tmp_path, "fmi3")

    def problems(src, dst, m):
        with pytest.raises(ScenarioError) as ei:
            check_scenario(write(tmp_path, _ft_pair(ft, {}, [(f"a.{src}", f"b.{dst}", {"map": m})])))
        return "\n".join(ei.value.problems)
    assert "map: Int8_output is Int8, got 300; expected an integer in [-128, 127] (Int8)" in \
        problems("Int8_output", "Int8_input", {"300": 1})
    assert "map: target of '1': Int8_input is Int8, got 200" in problems("Int8_output", "Int8_input", {"1": 200})
    assert "Boolean_output is Boolean: expected the keys true and false, got 'yes'" in \
        problems("Boolean_output", "Boolean_input", {"yes": True})
    assert "Enumeration_output is Enumeration: expected an item name or value as key, got 'Option 9'" in \
        problems("Enumeration_output", "Enumeration_input", {"Option 9": "Option 1"})
    assert "factor/offset (a linear transformation) needs a float destination, and Int32_input is Int32" in \
        "\n".join(_problems_of(tmp_path, ft, "Int32_output", "Int32_input", {"factor": 2.0}))
    # the values the map leaves out must still fit: Int16 -> Int8 is refused even with a map
    assert "for the values the map does not list (they pass unchanged): the destination's range is narrower" in \
        problems("Int16_output", "Int8_input", {"1": 2})


def _problems_of(tmp_path, ft, src, dst, extra) -> list[str]:
    with pytest.raises(ScenarioError) as ei:
        check_scenario(write(tmp_path, _ft_pair(ft, {}, [(f"a.{src}", f"b.{dst}", extra)])))
    return ei.value.problems


def _deg_rad(tmp_path: Path, extra: dict) -> Path:
    """Two FMUs (XML only: check reads nothing else), a.y in deg into b.u in rad."""
    from .test_check_refuses import fake_fmu, fmi3_xml

    def fmu(name, unit):
        v = (f'<Float64 name="u" valueReference="1" causality="input" start="0" unit="{unit}"/>'
             f'<Float64 name="y" valueReference="2" causality="output" unit="{unit}"/>')
        fake_fmu(tmp_path / name, fmi3_xml(v), libs=("binaries/x86_64-linux/m.so",))
        return name
    data = scenario({"a": {"fmu": fmu("deg.fmu", "deg"), "inputs": {"u": 0.0}}, "b": fmu("rad.fmu", "rad")},
                    [("a.y", "b.u", extra)])
    return write(tmp_path, data, "dr.toml")


def test_a_linear_transformation_allows_different_units(tmp_path):
    with pytest.raises(ScenarioError, match=r"unit mismatch a\.y \[deg\] -> b\.u \[rad\]"):
        check_scenario(_deg_rad(tmp_path, {}))
    st = check_scenario(_deg_rad(tmp_path, {"factor": 0.017453292519943295}))
    assert st.components[1].inputs["u"].transform == Transform("linear", 0.017453292519943295, 0.0)


# -- SSP: export, import, run both -----------------------------------------------------------------
def _ssd(ssp: Path) -> str:
    import zipfile
    with zipfile.ZipFile(ssp) as z:
        return z.read("SystemStructure.ssd").decode()


def test_a_linear_transformation_round_trips_through_ssp(fmus_built, tmp_path):
    from orchestration.exchange.ssp_write import export_ssp

    p = write(tmp_path, _step_lag(0.25, 1.0, {"factor": 2.0, "offset": 0.5}), "lin.toml")
    ssp = export_ssp(p, tmp_path / "lin.ssp")
    assert '<ssc:LinearTransformation factor="2.0" offset="0.5"' in _ssd(ssp)
    back = check_scenario(ssp)
    assert back.components[1].inputs["u"].transform == Transform("linear", 2.0, 0.5)
    a, b = run_scenario(p), run_scenario(ssp)
    assert a.ok and b.ok, (a.error, b.error)
    np.testing.assert_array_equal(a.table, b.table)
    # exported again from the SSP, the same transformation
    assert '<ssc:LinearTransformation factor="2.0" offset="0.5"' in _ssd(export_ssp(ssp, tmp_path / "again.ssp"))


def test_maps_and_typed_connectors_round_trip_through_ssp(tmp_path):
    from orchestration.exchange.ssp_write import export_ssp

    ft = _feedthrough(tmp_path, "fmi3")
    conns = [("a.Int8_output", "b.Int16_input", {"map": {"1": 5}}),
             ("a.Boolean_output", "b.Boolean_input", {"map": {"true": False, "false": True}}),
             ("a.Enumeration_output", "b.Enumeration_input", {"map": {"Option 1": "Option 2"}}),
             ("a.Float32_continuous_output", "b.Float64_continuous_input", {"factor": -1.5}),
             ("a.UInt8_output", "b.Float64_discrete_input")]
    p = write(tmp_path, _ft_pair(ft, {"Int8_input": 1, "Boolean_input": True, "Enumeration_input": "Option 1",
                                      "Float32_continuous_input": 2.0, "UInt8_input": 7}, conns), "ft.toml")
    ssp = export_ssp(p, tmp_path / "ft.ssp")
    ssd = re.sub(r">\s+<", "><", _ssd(ssp))
    for text in ('<ssd:Connector name="Int8_output" kind="output"><ssc:Integer />',
                 '<ssd:Connector name="Boolean_output" kind="output"><ssc:Boolean />',
                 '<ssd:Connector name="Float32_continuous_output" kind="output"><ssc:Real />',
                 '<ssd:Connector name="String_output" kind="output"><ssc:String />',
                 '<ssc:Enumeration name="Option" />', '<ssc:Item name="Option 2" value="2" />',
                 '<ssc:IntegerMappingTransformation><ssc:MapEntry source="1" target="5" />',
                 '<ssc:BooleanMappingTransformation><ssc:MapEntry source="true" target="false" />',
                 '<ssc:EnumerationMappingTransformation><ssc:MapEntry source="Option 1" target="Option 2" />',
                 '<ssv:Parameter name="Enumeration_input"><ssv:Enumeration value="Option 1" />',
                 '<ssv:Parameter name="Int8_input"><ssv:Integer value="1" />'):
        assert text in ssd, text
    a, b = run_scenario(p), run_scenario(ssp)
    assert a.ok and b.ok, (a.error, b.error)
    assert a.columns == b.columns
    np.testing.assert_array_equal(a.table, b.table)
    assert set(b.signal("b.Int16_output")) == {5.0} and set(b.signal("b.Boolean_output")) == {0.0}
    assert set(b.signal("b.Enumeration_output")) == {2.0} and set(b.signal("b.Float64_continuous_output")) == {-3.0}
    assert set(b.signal("b.Float64_discrete_output")) == {7.0}


def _rewrite_ssd(ssp: Path, out: Path, edit) -> Path:
    import zipfile
    with zipfile.ZipFile(ssp) as zin, zipfile.ZipFile(out, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            zout.writestr(item, edit(data) if item.filename == "SystemStructure.ssd" else data)
    return out


def test_ssp_converts_units_before_the_linear_transformation_unless_suppressed(fmus_built, tmp_path):
    from orchestration.exchange.ssp_write import export_ssp

    ssp = export_ssp(_deg_rad(tmp_path, {"factor": 0.017453292519943295}), tmp_path / "dr.ssp")
    assert 'suppressUnitConversion="true"' in _ssd(ssp)
    assert check_scenario(ssp).components[1].inputs["u"].transform == Transform("linear", 0.017453292519943295, 0.0)
    # without it SSP converts deg -> rad first (ssc:Unit deg: rad^1, factor pi/180) and applies the factor after
    conv = _rewrite_ssd(ssp, tmp_path / "conv.ssp", lambda d: d.replace(b' suppressUnitConversion="true"', b""))
    tr = check_scenario(conv).components[1].inputs["u"].transform
    assert tr.kind == "linear" and tr.factor == pytest.approx(0.017453292519943295 ** 2, rel=1e-15)
    # and a connection between two units without any transformation gets the conversion alone
    plain = _rewrite_ssd(conv, tmp_path / "plain.ssp",
                         lambda d: re.sub(rb"<ssc:LinearTransformation[^>]*/>", b"", d))
    tr = check_scenario(plain).components[1].inputs["u"].transform
    assert tr == Transform("linear", 0.017453292519943295, 0.0)


def test_ssp_units_of_different_dimensions_are_not_converted(fmus_built, tmp_path):
    from orchestration.exchange.ssp_write import export_ssp

    ssp = export_ssp(_deg_rad(tmp_path, {"factor": 2.0}), tmp_path / "dr.ssp")
    bad = _rewrite_ssd(ssp, tmp_path / "bad.ssp", lambda d: d.replace(b' suppressUnitConversion="true"', b"")
                       .replace(b'<ssc:Unit name="deg">\n      <ssc:BaseUnit rad="1"', b'<ssc:Unit name="deg">\n      <ssc:BaseUnit m="1"'))
    with pytest.raises(ScenarioError, match=r"connection a\.y -> b\.u: SSP converts between the units of the two ends, "
                                            r"and here it cannot: 'deg' \(m\^1\) and 'rad' \(rad\^1\) have different "
                                            r"dimensions"):
        check_scenario(bad)
