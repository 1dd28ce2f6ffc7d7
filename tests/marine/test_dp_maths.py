"""Layer 1: the DP PID, the heading autopilot and the pseudo-inverse allocation against their equations."""
from __future__ import annotations

import math

import numpy as np
import pytest

from components.core.block import ParameterError
from components.dp.allocation import PinvAllocation2x2, PinvAllocation3x6
from components.dp.dp_pid import DpPid
from components.dp.heading import HeadingPpAutopilot
from components.vessels.supply import SupplyVessel


def test_dp_gains_are_the_pole_placement_rules():
    b = DpPid(M_diag=(2.0, 3.0, 4.0), D_diag=(0.1, 0.2, 0.3), w_n=(0.1, 0.2, 0.3), zeta=(1.0, 0.8, 0.7))
    assert np.allclose(np.diag(b.Kp), [0.02, 0.12, 0.36])
    assert np.allclose(np.diag(b.Kd), [2 * 0.1 * 2.0 - 0.1, 2 * 0.8 * 0.2 * 3.0 - 0.2, 2 * 0.7 * 0.3 * 4.0 - 0.3])
    assert np.allclose(np.diag(b.Ki), 0.1 * np.array([0.1, 0.2, 0.3]) * np.diag(b.Kp))


def test_dp_law_rotates_the_ned_error_into_body_axes():
    b = DpPid(M_diag=(1.0, 1.0, 1.0), D_diag=(0.0, 0.0, 0.0), w_n=(1.0, 1.0, 1.0))
    # heading east (90 deg), 1 m north of the set-point (0, 0, 90 deg): the correction is a force
    # towards the south, which for a bow pointing east is starboard, the body's +y
    b.eta_d = np.array([0.0, 0.0, math.pi / 2])
    tau = b.outputs(0.0, np.r_[1.0, 0.0, math.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])[0:3]
    assert np.allclose(tau, [0.0, 1.0, 0.0], atol=1e-15)


def test_dp_heading_error_is_wrapped():
    b = DpPid(M_diag=(1.0, 1.0, 1.0), D_diag=(0.0, 0.0, 0.0), w_n=(1.0, 1.0, 1.0))
    b.eta_d = np.array([0.0, 0.0, math.radians(179.0)])
    tau = b.outputs(0.0, np.r_[0.0, 0.0, math.radians(-179.0), np.zeros(6)])
    assert tau[2] == pytest.approx(-math.radians(2.0))


def test_dp_set_point_filter_and_integral_are_forward_euler():
    b = DpPid()
    u = np.r_[1.0, 2.0, 0.1, np.zeros(3), 4.0, 4.0, 0.8]
    b.advance(0.0, 0.5, u)
    assert np.allclose(b.eta_d, 0.5 * np.array([4.0, 4.0, 0.8]) / (5.0 / np.array([0.1, 0.1, 0.2])))
    assert np.allclose(b.z, 0.5 * np.array([1.0, 2.0, 0.1]))


def test_pseudo_inverse_allocation_reproduces_the_commanded_force():
    a = PinvAllocation3x6()
    v = SupplyVessel()
    tau = np.array([1.2e5, -3.0e4, 2.5e6])
    n = a.outputs(0.0, tau)
    assert np.allclose(v.B @ (np.abs(n) * n), tau, rtol=1e-12)
    # least norm: any other u with B u = tau is longer
    u = np.abs(n) * n
    null = np.linalg.svd(v.B)[2][3:]
    assert np.linalg.norm(u) < np.linalg.norm(u + 1e3 * null[0])


def test_otter_allocation_inverts_the_two_propellers():
    a = PinvAllocation2x2()
    n = a.outputs(0.0, np.array([200.0, -15.0]))
    th = 0.01108 * np.abs(n) * n
    assert th.sum() == pytest.approx(200.0)
    assert 0.395 * (th[0] - th[1]) == pytest.approx(-15.0)


def test_allocation_refuses_a_rank_deficient_configuration():
    with pytest.raises(ParameterError, match="T_cfg: expected a configuration of full row rank 3"):
        PinvAllocation3x6(T_cfg=(1.0,) * 6 + (0.0,) * 6 + (2.0,) * 6)
    with pytest.raises(ParameterError, match="K: expected finite values > 0"):
        PinvAllocation2x2(K=(0.0, 1.0))


def test_heading_gains_and_reference_model_settle_on_the_set_point():
    b = HeadingPpAutopilot()
    assert b.Kp == pytest.approx(41.4 * 2.5 ** 2)
    assert b.Kd == pytest.approx(41.4 * 2 * 2.5 - 41.4)
    assert b.Ki == pytest.approx(0.25 * b.Kp)
    ref, dt, r_max = 1.5, 0.02, math.radians(10.0)
    peak = 0.0
    for k in range(5000):
        b.advance(k * dt, dt, np.array([0.0, 0.0, ref]))
        peak = max(peak, abs(b.x_d[1]))
    assert b.x_d[0] == pytest.approx(ref, abs=1e-6)
    assert peak <= r_max + 1e-15
    assert peak == pytest.approx(r_max)        # a 1.5 rad step at w_d = 0.5 rad/s hits the rate limit


def test_heading_law_is_the_pid_of_the_errors():
    b = HeadingPpAutopilot(m=2.0, d=1.0, k=0.5, w_n=1.0, zeta=1.0)
    b.x_d, b.z = [0.1, 0.02, 0.0], 0.3
    tau = b.outputs(0.0, np.array([0.4, 0.05, 1.0]))[0]
    assert tau == pytest.approx(-(2.0 - 0.5) * 0.3 - (4.0 - 1.0) * 0.03 - 0.1 * 1.5 * 0.3)


@pytest.mark.parametrize("cls, kw, match", [
    (DpPid, {"w_n": (0.1, 0.0, 0.2)}, "w_n: expected finite values > 0"),
    (DpPid, {"M_diag": (1.0, 2.0)}, "M_diag: expected 3 finite values"),
    (HeadingPpAutopilot, {"r_max": 0.0}, "r_max: expected finite values > 0"),
    (HeadingPpAutopilot, {"d": float("inf")}, "d: expected a finite number"),
])
def test_controller_parameters_are_validated(cls, kw, match):
    with pytest.raises(ParameterError, match=match):
        cls(**kw)
