"""The FMI 3.0 face in-process (no build): registration, exact dependencies, failures never raise."""
from __future__ import annotations

import math

import pytest

pytest.importorskip("pythonfmu3", reason="the FMI 3.0 face needs pythonfmu3 (pip install .[exchange])")

from components.fmu.face3 import BlockSlave3
from components.generic.linear import Lag
from components.generic.saturation import Saturation3


class _Lag3(BlockSlave3):
    BLOCK = Lag


class _Sat3(BlockSlave3):
    BLOCK = Saturation3


def _vr(slave, name):
    return next(v.value_reference for v in slave.vars.values() if v.name == name)


def test_vector_ports_are_scalars_and_dependencies_are_exact():
    s = _Sat3(instance_name="sat")
    names = [v.name for v in s.vars.values()]
    assert names[:6] == ["lower[1]", "lower[2]", "lower[3]", "upper[1]", "upper[2]", "upper[3]"]
    assert "u[3]" in names and "delta[3]" in names and names[-1] == "time"
    root = s.to_xml()
    outs = {o.get("valueReference"): o.get("dependencies") for o in root.find("ModelStructure").findall("Output")}
    u = " ".join(str(_vr(s, f"u[{i}]")) for i in (1, 2, 3))
    assert set(outs.values()) == {u}
    lag = _Lag3(instance_name="lag").to_xml()
    assert [o.get("dependencies") for o in lag.find("ModelStructure").findall("Output")] == [""]


def test_parameters_take_effect_at_initialisation_and_the_step_is_the_blocks():
    s = _Lag3(instance_name="lag")
    s.set_float64([_vr(s, "T"), _vr(s, "K"), _vr(s, "u")], [0.5, 2.0, 1.0])
    s.exit_initialization_mode()
    assert s.do_step(0.0, 0.1) is True
    assert s.get_float64([_vr(s, "y")]) == [pytest.approx(2.0 * (1 - math.exp(-0.2)), abs=1e-15)]


def test_a_block_error_is_logged_and_do_step_returns_false_never_raises():
    s = _Lag3(instance_name="lag")
    s.set_float64([_vr(s, "T")], [-1.0])
    s.exit_initialization_mode()
    assert s.do_step(0.0, 0.1) is False
    msgs = [m.msg for m in s.log_queue]
    assert any("T: expected a finite time constant > 0 s, got -1.0" in m for m in msgs)
    assert math.isnan(s.get_float64([_vr(s, "y")])[0])


def test_state_save_restore_is_the_whole_block():
    s = _Lag3(instance_name="lag")
    s.set_float64([_vr(s, "u")], [1.0])
    s.exit_initialization_mode()
    s.do_step(0.0, 0.1)
    snap = s._get_fmu_state()
    s.do_step(0.1, 0.1)
    y2 = s.get_float64([_vr(s, "y")])
    s._set_fmu_state(snap)
    s.do_step(0.1, 0.1)
    assert s.get_float64([_vr(s, "y")]) == y2
