"""A block parameter whose default is a text is an FMI String parameter: its spec, the no-FMI
interface, both faces in-process (registered, set before initialisation, in effect after it),
and a value the block refuses (the vessels' ``integrator``: "rk4" or "euler")."""
from __future__ import annotations

import pytest
from pythonfmu.enums import Fmi2Causality, Fmi2Status, Fmi2Variability

from components.core.block import ParamValues, ParameterError, param_specs
from components.fmu.face import BlockSlave
from components.vessels.manoeuvring import Manoeuvring3
from orchestration.fmi.describe import from_block


class _Vessel(BlockSlave):
    BLOCK = Manoeuvring3


def _vr(slave, name):
    return next(vr for vr, v in slave.vars.items() if v.name == name)


def test_a_text_default_is_a_string_parameter():
    spec = {s.name: s for s in param_specs(Manoeuvring3.Params)}["integrator"]
    assert (spec.kind, spec.size, spec.default) == ("string", 0, "rk4")
    pv = ParamValues(Manoeuvring3.Params)
    pv.set("integrator", "euler")
    assert pv.params().integrator == "euler"
    pv.set("integrator", "heun")
    with pytest.raises(ParameterError, match="integrator: expected 'rk4' or 'euler', got 'heun'"):
        pv.params()


def test_the_no_fmi_interface_declares_a_string_parameter_with_its_start():
    v = from_block(Manoeuvring3).variables["integrator"]
    assert (v.causality, v.variability, v.type, v.start, v.unit) == ("parameter", "fixed", "String", "rk4", "")


def test_the_fmi2_face_registers_sets_and_applies_a_string_parameter():
    s = _Vessel(instance_name="vessel")
    var = s.vars[_vr(s, "integrator")]
    assert var.causality == Fmi2Causality.parameter and var.variability == Fmi2Variability.fixed
    assert s.to_xml().find(".//ScalarVariable[@name='integrator']/String").get("start") == "rk4"
    assert s.get_string([_vr(s, "integrator")]) == ["rk4"]
    s.set_string([_vr(s, "integrator")], ["euler"])
    s.exit_initialization_mode()
    assert s.do_step(0.0, 0.1) is True
    assert s._model.p.integrator == "euler"


def test_the_fmi2_face_reports_a_refused_string_as_an_error_not_an_exception():
    s = _Vessel(instance_name="vessel")
    s.set_string([_vr(s, "integrator")], ["heun"])
    s.exit_initialization_mode()
    assert s.do_step(0.0, 0.1) is False
    assert any("integrator: expected 'rk4' or 'euler'" in m.msg for m in s.log_queue if m.status == Fmi2Status.error)


def test_the_fmi3_face_registers_and_applies_a_string_parameter():
    pytest.importorskip("pythonfmu3", reason="the FMI 3.0 face needs pythonfmu3 (pip install .[exchange])")
    from components.fmu.face3 import BlockSlave3

    class _Vessel3(BlockSlave3):
        BLOCK = Manoeuvring3

    s = _Vessel3(instance_name="vessel")
    vr = next(v.value_reference for v in s.vars.values() if v.name == "integrator")
    s.set_string([vr], ["euler"])
    s.exit_initialization_mode()
    assert s.do_step(0.0, 0.1) is True
    assert s._model.p.integrator == "euler"
    assert s.get_string([vr]) == ["euler"]
