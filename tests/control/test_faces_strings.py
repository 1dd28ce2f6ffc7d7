"""String parameters through both FMU faces in-process (no build): registered as String
parameters, set by value reference, validated by the block with its own message."""
from __future__ import annotations

import math

import pytest

from components.control.linear import TransferFunction
from components.fmu.face import BlockSlave


class _Tf(BlockSlave):
    BLOCK = TransferFunction


def _vr(slave, name):
    return next(vr for vr, v in slave.vars.items() if v.name == name)


def test_fmi2_face_string_parameters():
    s = _Tf(instance_name="tf")
    root = s.to_xml()
    svs = {sv.get("name"): sv for sv in root.find("ModelVariables")}
    assert svs["num"].find("String").get("start") == "1" and svs["num"].get("causality") == "parameter"
    s.set_string([_vr(s, "num"), _vr(s, "den")], ["2", "1, 2"])
    s.set_real([_vr(s, "u")], [1.0])
    s.exit_initialization_mode()
    assert s.get_string([_vr(s, "den")]) == ["1, 2"]
    assert s.do_step(0.0, 0.1) is True
    assert s.get_real([_vr(s, "y")]) == [pytest.approx(1 - math.exp(-0.2), abs=1e-15)]


def test_fmi2_face_bad_string_is_logged_not_raised():
    s = _Tf(instance_name="tf")
    s.set_string([_vr(s, "den")], ["1, oops"])
    s.exit_initialization_mode()
    assert s.do_step(0.0, 0.1) is False
    assert any("den: expected numbers separated by commas or spaces, got 'oops'" in m.msg for m in s.log_queue)


def test_fmi3_face_string_parameters():
    pytest.importorskip("pythonfmu3", reason="the FMI 3.0 face needs pythonfmu3 (pip install .[exchange])")
    from components.fmu.face3 import BlockSlave3

    class _Tf3(BlockSlave3):
        BLOCK = TransferFunction

    s = _Tf3(instance_name="tf")
    vr = {v.name: v.value_reference for v in s.vars.values()}
    s.set_string([vr["num"], vr["den"]], ["2", "1, 2"])
    s.set_float64([vr["u"]], [1.0])
    s.exit_initialization_mode()
    assert s.do_step(0.0, 0.1) is True
    assert s.get_float64([vr["y"]]) == [pytest.approx(1 - math.exp(-0.2), abs=1e-15)]
