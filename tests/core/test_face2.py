"""The FMI 2.0 face in-process (no build): registration, units and exact dependencies in the XML,
parameters at initialisation, failures logged instead of raised, the whole state, the build hash."""
from __future__ import annotations

import math

import pytest
from pythonfmu.enums import Fmi2Causality, Fmi2Status, Fmi2Variability

from components.auv.plant import AuvPlant
from components.fmu.face import BlockSlave
from components.generic.linear import Gain, Lag
from components.generic.saturation import Saturation3, Saturation6
from components.provenance import FMI2_FACE, block_source_hash

LAG_TOL = 1e-15      # the lag's step response is exact up to round-off


class _Lag(BlockSlave):
    BLOCK = Lag


class _Sat(BlockSlave):
    BLOCK = Saturation3


class _Sat6(BlockSlave):
    BLOCK = Saturation6


class _Gain(BlockSlave):
    BLOCK = Gain


class _Plant(BlockSlave):
    BLOCK = AuvPlant


def _vr(slave, name):
    return next(vr for vr, v in slave.vars.items() if v.name == name)


def _errors(slave):
    return [m.msg for m in slave.log_queue if m.status == Fmi2Status.error]


def test_ports_and_parameters_are_registered_as_scalars_with_causality_and_variability():
    s = _Sat(instance_name="sat")
    names = [v.name for v in s.vars.values()]
    assert names == ([f"lower[{i}]" for i in (1, 2, 3)] + [f"upper[{i}]" for i in (1, 2, 3)]
                     + [f"u[{i}]" for i in (1, 2, 3)] + [f"y[{i}]" for i in (1, 2, 3)]
                     + [f"delta[{i}]" for i in (1, 2, 3)] + ["unit"])   # String parameters last
    causality = {v.name: v.causality for v in s.vars.values()}
    assert causality["lower[2]"] == Fmi2Causality.parameter and causality["u[3]"] == Fmi2Causality.input
    assert causality["delta[1]"] == Fmi2Causality.output
    assert s.vars[_vr(s, "upper[1]")].variability == Fmi2Variability.fixed
    g = _Gain(instance_name="gain")
    assert g.vars[_vr(g, "k")].variability == Fmi2Variability.tunable


def test_xml_declares_units_with_si_base_exponents_and_exact_output_dependencies():
    s = _Plant(instance_name="plant")
    root = s.to_xml()
    units = {u.get("name"): u.find("BaseUnit") for u in root.find("UnitDefinitions")}
    assert units["N.m"].attrib == {"kg": "1", "m": "2", "s": "-2"}
    assert units["rad/s"].attrib == {"rad": "1", "s": "-1"}
    reals = {sv.get("name"): sv.find("Real") for sv in root.find("ModelVariables")}
    assert reals["tau[1]"].get("unit") == "N.m" and reals["tau[4]"].get("unit") == "N"
    index = {sv.get("name"): str(i + 1) for i, sv in enumerate(root.find("ModelVariables"))}
    deps = {u.get("index"): u.get("dependencies") for u in root.find("ModelStructure/Outputs")}
    noise = " ".join(index[f"xi_noise[{i}]"] for i in range(1, 7))
    assert deps[index["xi_meas[3]"]] == noise          # feedthrough from xi_noise only
    assert deps[index["R[1]"]] == deps[index["b[2]"]] == ""   # state only: no false loop
    initial = [u.get("index") for u in root.find("ModelStructure/InitialUnknowns")]
    assert initial == [index[n] for n in index if n in s._deps]


def test_parameters_set_before_initialisation_take_effect_and_the_step_is_the_blocks():
    s = _Lag(instance_name="lag")
    s.setup_experiment(0.0)
    s.set_real([_vr(s, "T"), _vr(s, "K"), _vr(s, "u")], [0.5, 2.0, 1.0])
    s.exit_initialization_mode()
    assert s.do_step(0.0, 0.1) is True and s.do_step(0.1, 0.1) is True
    assert s.get_real([_vr(s, "y")]) == [pytest.approx(2.0 * (1.0 - math.exp(-0.4)), abs=LAG_TOL)]
    assert _errors(s) == []


def test_batched_and_single_gets_and_sets_agree():
    s = _Sat(instance_name="sat")
    s.set_real([_vr(s, f"upper[{i}]") for i in (1, 2, 3)], [1.0, 1.0, 1.0])
    s.exit_initialization_mode()
    u = [_vr(s, f"u[{i}]") for i in (1, 2, 3)]
    s.set_real(u, [0.5, 2.0, -3.0])                      # consecutive: one slice
    y = [_vr(s, f"y[{i}]") for i in (1, 2, 3)] + [_vr(s, f"delta[{i}]") for i in (1, 2, 3)]
    batched = s.get_real(y)
    assert batched == [0.5, 1.0, -3.0, 0.0, -1.0, 0.0]
    assert [s.get_real([vr])[0] for vr in reversed(y)] == batched[::-1]
    s.set_real([u[2], u[0]], [0.25, 4.0])                # out of order: one by one
    assert s.get_real(y[:3]) == [1.0, 1.0, 0.25]


def test_reference_lists_in_any_order_or_with_repeats_reach_the_right_variables():
    # A list whose first and last references span exactly n - 1 but which is not consecutive
    # (u[1], u[3], u[2], u[4]) once took the one-slice fast path and stored u[3]'s value in u[2].
    s = _Sat6(instance_name="sat6")
    s.set_real([_vr(s, f"upper[{i}]") for i in range(1, 7)], [100.0] * 6)
    s.set_real([_vr(s, f"lower[{i}]") for i in range(1, 7)], [-100.0] * 6)
    s.exit_initialization_mode()
    order = (1, 3, 2, 4)
    for values in ([1.0, 3.0, 2.0, 4.0], [10.0, 30.0, 20.0, 40.0]):     # twice: classified, then cached
        s.set_real([_vr(s, f"u[{i}]") for i in order], values)
        assert list(s._u[:4]) == sorted(values)
        assert s.get_real([_vr(s, f"y[{i}]") for i in order]) == values
        assert s.get_real([_vr(s, f"y[{i}]") for i in (4, 1, 1, 4)]) == [values[3], values[0], values[0], values[3]]
    s.set_real([_vr(s, f"u[{i}]") for i in range(1, 7)], [1.0, 2.0, 3.0, 4.0, 5.0, 6.0])   # a true run
    assert s.get_real([_vr(s, f"y[{i}]") for i in (2, 3, 4)]) == [2.0, 3.0, 4.0]
    assert s.get_real([_vr(s, f"y[{i}]") for i in (2, 4, 3)]) == [2.0, 4.0, 3.0]
    assert _errors(s) == []


def test_a_block_error_is_logged_and_do_step_returns_false_never_raises():
    s = _Lag(instance_name="lag")
    s.set_real([_vr(s, "T")], [-1.0])
    s.exit_initialization_mode()
    assert s.do_step(0.0, 0.1) is False
    assert any("T: expected a finite time constant > 0 s, got -1.0" in m for m in _errors(s))
    assert math.isnan(s.get_real([_vr(s, "y")])[0])


def test_setting_an_output_is_logged_not_raised():
    s = _Lag(instance_name="lag")
    s.exit_initialization_mode()
    s.set_real([_vr(s, "y"), _vr(s, "T")], [1.0, 2.0])
    assert any("setReal failed" in m and "'y' (output) cannot be set" in m for m in _errors(s))


def test_state_save_restore_is_the_whole_block_inputs_and_parameters():
    s = _Lag(instance_name="lag")
    s.set_real([_vr(s, "u")], [1.0])
    s.exit_initialization_mode()
    s.do_step(0.0, 0.1)
    snap = s._get_fmu_state()
    s.set_real([_vr(s, "u")], [-5.0])
    s.do_step(0.1, 0.1)
    s._set_fmu_state(snap)
    s.do_step(0.1, 0.1)
    again = s.get_real([_vr(s, "y")])
    assert again == [pytest.approx(1.0 - math.exp(-0.2), abs=LAG_TOL)]


def test_the_build_hash_is_the_blocks_and_another_one_is_refused_at_instantiation():
    class Built(BlockSlave):
        BLOCK = Lag
        BUILD_HASH = block_source_hash(Lag.__module__, FMI2_FACE)

    class Other(BlockSlave):
        BLOCK = Lag
        BUILD_HASH = "0000" + block_source_hash(Lag.__module__, FMI2_FACE)[4:]

    assert _errors(Built(instance_name="a")) == []
    other = Other(instance_name="b")
    assert any("was built from components version 0000" in m and "rebuild them" in m for m in _errors(other))
    other.exit_initialization_mode()
    assert other.do_step(0.0, 0.1) is False


def test_instances_of_one_face_class_share_the_registration_but_not_the_variables():
    # the registration is worked out once per class; every instance gets its own variables,
    # bound to itself, with pythonfmu's attribute dicts of its own
    a, b = _Sat(instance_name="a"), _Sat(instance_name="b")
    assert [(v.name, v.value_reference, v.causality, v.variability, v.description, v.initial)
            for v in a.vars.values()] == [(v.name, v.value_reference, v.causality, v.variability, v.description,
                                          v.initial) for v in b.vars.values()]
    u1, y1, lower1 = _vr(a, "u[1]"), _vr(a, "y[1]"), _vr(a, "lower[1]")
    assert a.vars[u1] is not b.vars[u1]
    assert a.vars[u1]._ScalarVariable__attrs is not b.vars[u1]._ScalarVariable__attrs
    a.vars[u1].setter(0.25)
    b.vars[u1].setter(-0.5)
    assert (a.vars[u1].getter(), b.vars[u1].getter()) == (0.25, -0.5)
    a.vars[lower1].setter(-2.0)
    assert a.vars[lower1].getter() == -2.0 and b.vars[lower1].getter() != -2.0
    a.exit_initialization_mode()
    b.exit_initialization_mode()
    assert a.vars[y1].getter() == 0.25 and b.vars[y1].getter() == -0.5
    assert a.vars[y1].setter is None and b.vars[y1].setter is None


def test_each_face_class_runs_its_per_step_methods_from_code_of_its_own():
    # shared code would be specialised for one class and generic for the others (FaceCore)
    for name in BlockSlave._PER_CLASS_CODE:
        a, b = getattr(_Lag, name), getattr(_Sat, name)
        assert a.__code__ is not b.__code__ and a.__code__ == b.__code__, name
        assert a.__qualname__ == getattr(BlockSlave, name).__qualname__
    lag = _Lag(instance_name="lag")
    lag.exit_initialization_mode()
    u, y = _vr(lag, "u"), _vr(lag, "y")
    lag.set_real([u], [1.0])
    assert lag.do_step(0.0, 0.1) is True
    assert lag.get_real([y]) == [lag._model.outputs(lag._t, lag._u)[0]]


def test_an_inlined_defaults_file_in_resources_sets_parameters_and_inputs_before_the_host(tmp_path):
    """export-ssp --inline-parameters (issue 27): resources/marine_fmu_defaults.json replaces the
    block's defaults at instantiation; what the host sets afterwards still wins."""
    import json

    from components.fmu.core import INLINE_DEFAULTS

    (tmp_path / INLINE_DEFAULTS).write_text(json.dumps({"parameters": {"k": 3.0}, "inputs": {"u": 0.5}}))
    g = _Gain(instance_name="gain", resources=str(tmp_path))
    assert g.get_real([_vr(g, "k")]) == [3.0] and g.get_real([_vr(g, "u")]) == [0.5]
    g.exit_initialization_mode()
    assert g.get_real([_vr(g, "y")]) == [1.5] and _errors(g) == []
    g.set_real([_vr(g, "k")], [2.0])
    assert g.get_real([_vr(g, "y")]) == [1.0]
    assert _Gain(instance_name="plain", resources=str(tmp_path / "none")).get_real([_vr(g, "k")]) == [1.0]


def test_a_bad_inlined_defaults_file_is_a_logged_failure_not_an_exception(tmp_path):
    import json

    from components.fmu.core import INLINE_DEFAULTS

    (tmp_path / INLINE_DEFAULTS).write_text(json.dumps({"parameters": {"gain": 3.0}}))
    g = _Gain(instance_name="gain", resources=str(tmp_path))
    assert _errors(g) == ["marine_fmu_defaults.json: the inlined defaults cannot be applied: KeyError: "
                          "\"no parameter 'gain'; available: k, unit\""]
    assert g.do_step(0.0, 0.1) is False
