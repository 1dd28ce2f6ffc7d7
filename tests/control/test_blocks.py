"""Integrator, rate limiter, dead band, quantiser, linear systems, filters and routing against
their equations and analytic responses."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from components.control.coeffs import matrix, vector
from components.control.linear import Lowpass1, Lowpass2, Notch, StateSpace, TransferFunction, TransferFunctionSP
from components.control.nonlinear import DeadBand, Integrator, Quantiser, RateLimiter
from components.control.routing import Demux3, Mux3, SumN
from components.core.block import ParameterError


def _run(block, inputs, h):
    """Outputs at every communication point for the input rows ``inputs``."""
    return np.array([block.step(k * h, h, np.atleast_1d(np.asarray(u, float))) for k, u in enumerate(inputs)])


# ---- integrator ---------------------------------------------------------------------------------
def test_integrator_ramp_is_exact_for_a_constant_input():
    h = 0.01
    y = _run(Integrator(k=2.0, x0=1.0), [(0.75, 0.0)] * 300, h)[:, 0]
    np.testing.assert_allclose(y, 1.0 + 2.0 * 0.75 * np.arange(300) * h, rtol=0, atol=1e-12)


def test_integrator_limits_and_reset():
    blk = Integrator(k=1.0, lower=-1.0, upper=0.5)
    y = _run(blk, [(1.0, 0.0)] * 100, 0.01)[:, 0]
    assert y.max() == 0.5 and y[-1] == 0.5
    blk.step(1.0, 0.01, np.array([1.0, 1.0]))     # reset high: back to x0 at the next point
    assert blk.outputs(1.01, np.array([1.0, 0.0]))[0] == 0.0
    with pytest.raises(ParameterError, match=r"x0: expected lower <= x0 <= upper, got 0.0 <= 2.0 <= 1.0"):
        Integrator(x0=2.0, lower=0.0, upper=1.0)


# ---- rate limiter, dead band, quantiser ------------------------------------------------------------
def test_rate_limiter_slope_is_the_rising_and_falling_rate():
    h = 0.01
    blk = RateLimiter(rising=2.0, falling=0.5)
    y = _run(blk, [10.0] * 600, h)[:, 0]
    t = np.arange(600) * h
    np.testing.assert_allclose(y, np.minimum(2.0 * t, 10.0), atol=1e-12)
    y = _run(blk, [0.0] * 300, h)[:, 0]          # from the reached 10 down at 0.5 /s
    np.testing.assert_allclose(y, 10.0 - 0.5 * np.arange(300) * h, atol=1e-11)
    with pytest.raises(ParameterError, match=r"falling: expected finite values > 0, got -1.0"):
        RateLimiter(falling=-1.0)


def test_rate_limiter_passes_a_slow_signal_unchanged_one_step_late():
    h = 0.01
    u = 0.1 * np.sin(np.arange(200) * h)
    y = _run(RateLimiter(rising=1.0, falling=1.0), u, h)[:, 0]
    np.testing.assert_allclose(y[1:], u[:-1], atol=1e-15)


def test_dead_band_and_quantiser():
    db = DeadBand(lower=-0.5, upper=1.0)
    assert [db.outputs(0, np.array([x]))[0] for x in (-2.0, -0.5, 0.3, 1.0, 3.0)] == [-1.5, 0.0, 0.0, 0.0, 2.0]
    q = Quantiser(q=0.25)
    assert [q.outputs(0, np.array([x]))[0] for x in (0.1, 0.125, 0.3, -0.3, -0.125)] == [0.0, 0.25, 0.25, -0.25, 0.0]
    with pytest.raises(ParameterError, match=r"lower > upper: expected lower <= upper, got 1.0 > 0.0"):
        DeadBand(lower=1.0, upper=0.0)
    with pytest.raises(ParameterError, match=r"q: expected finite values > 0, got 0.0"):
        Quantiser(q=0.0)


# ---- linear systems -----------------------------------------------------------------------------
def test_transfer_function_step_response_is_exact_with_zoh():
    # 2/(s^2 + 3 s + 2) = 2/((s+1)(s+2)): step response 1 - 2 e^{-t} + e^{-2t}
    h = 0.01
    y = _run(TransferFunction(num="2", den="1, 3, 2"), [1.0] * 500, h)[:, 0]
    t = np.arange(500) * h
    np.testing.assert_allclose(y, 1 - 2 * np.exp(-t) + np.exp(-2 * t), atol=1e-13)


def test_transfer_function_with_feedthrough_and_rk4():
    # (s + 3)/(s + 1): y = u + 2 x; step response 3 - 2 e^{-t}
    h = 0.01
    t = np.arange(300) * h
    y = _run(TransferFunction(num="1 3", den="1 1"), [1.0] * 300, h)[:, 0]
    np.testing.assert_allclose(y, 3 - 2 * np.exp(-t), atol=1e-13)
    y4 = _run(TransferFunction(num="1 3", den="1 1", method="rk4", substeps=4), [1.0] * 300, h)[:, 0]
    np.testing.assert_allclose(y4, 3 - 2 * np.exp(-t), atol=1e-11)   # RK4 error (h/4)^5 per step


def test_transfer_function_equals_scipy_dlsim():
    h = 0.05
    num, den = [1.0, 0.5, 4.0], [1.0, 1.2, 3.0, 0.7]
    u = np.sin(0.7 * np.arange(200) * h) + 0.3
    y = _run(TransferFunction(num=", ".join(map(str, num)), den=" ".join(map(str, den))), u, h)[:, 0]
    _, yd, _ = signal.dlsim(signal.cont2discrete(signal.tf2ss(num, den), h, method="zoh"), u)
    np.testing.assert_allclose(y, yd[:, 0], atol=1e-12)


def test_state_space_matches_the_transfer_function():
    # x1' = x2, x2' = -2 x1 - 3 x2 + u, y = 2 x1: the same 2/(s^2 + 3s + 2)
    h = 0.01
    y = _run(StateSpace(A="0, 1; -2, -3", B="0; 1", C="2, 0", D="0"), [1.0] * 300, h)[:, 0]
    t = np.arange(300) * h
    np.testing.assert_allclose(y, 1 - 2 * np.exp(-t) + np.exp(-2 * t), atol=1e-13)
    y0 = StateSpace(A="-1", B="1", C="1", x0="2").outputs(0.0, np.array([0.0]))[0]
    assert y0 == 2.0


@pytest.mark.parametrize("cls, kw, match", [
    (TransferFunction, {"num": "1, 2, 3", "den": "1, 1"}, r"num: expected a proper transfer function \(degree of num <= degree of den = 1\), got degree 2"),
    (TransferFunction, {"den": "0, 0"}, r"den: expected a non-zero denominator"),
    (TransferFunction, {"num": "1, x"}, r"num: expected numbers separated by commas or spaces, got 'x' in '1, x'"),
    (TransferFunction, {"method": "euler"}, r"method: expected one of zoh, rk4, got 'euler'"),
    (TransferFunctionSP, {"num": "1, 0", "den": "1, 1"}, r"transfer_function_sp needs a strictly proper transfer function"),
    (StateSpace, {"A": "0, 1; -2", "B": "0; 1", "C": "1, 0"}, r"A: expected rows of equal length, got lengths \[2, 1\]"),
    (StateSpace, {"A": "0, 1; -2, -3", "B": "1", "C": "1, 0"}, r"B: expected a 2 x 1 matrix, got 1 x 1 from '1'"),
    (StateSpace, {"A": "-1", "x0": "1, 2"}, r"x0: expected 1 numbers \(one per state\) or '', got 2"),
])
def test_linear_blocks_reject_bad_coefficients(cls, kw, match):
    with pytest.raises(ParameterError, match=match):
        cls(**kw)


def test_coefficients_as_sequences():
    np.testing.assert_array_equal(vector("num", (1, 2)), [1.0, 2.0])
    np.testing.assert_array_equal(matrix("A", [[0, 1], [-2, -3]]), [[0, 1], [-2, -3]])
    y = _run(TransferFunction(num=(2.0,), den=(1.0, 3.0, 2.0)), [1.0] * 3, 0.1)[:, 0]
    np.testing.assert_allclose(y, _run(TransferFunction(num="2", den="1 3 2"), [1.0] * 3, 0.1)[:, 0], rtol=0)


# ---- filters: Bode points measured from a simulated sine ----------------------------------------------
def _gain_at(block, w: float, periods: int = 16, settle: int = 8) -> float:
    """|H(j w)| as the amplitude of the steady output over the input's (fitted sin/cos at w).

    A step of 0.02/w: the held samples' fundamental is sinc(w h / 2) = 1 - 2e-5 of the sine."""
    h = 0.02 / w
    n = int(round(periods * 2 * math.pi / w / h))
    t = np.arange(n) * h
    # the ZOH input is the sampled sine delayed by h/2 on average: sample at mid-step to remove that
    y = _run(block, np.sin(w * (t + h / 2)), h)[:, 0]
    keep = t >= settle * 2 * math.pi / w
    basis = np.column_stack([np.sin(w * t[keep]), np.cos(w * t[keep])])
    coef, *_ = np.linalg.lstsq(basis, y[keep], rcond=None)
    return float(np.hypot(*coef))


def test_lowpass_1_gain_at_the_corner_is_one_over_root_two():
    assert _gain_at(Lowpass1(wc=2.0), 2.0) == pytest.approx(1 / math.sqrt(2), rel=1e-3)
    assert _gain_at(Lowpass1(wc=2.0), 20.0) == pytest.approx(2 / math.hypot(2, 20), rel=1e-3)


@pytest.mark.parametrize("zeta", [0.2, 0.7071067811865476, 1.5])
def test_lowpass_2_gain_at_wn_is_one_over_two_zeta(zeta):
    assert _gain_at(Lowpass2(wn=3.0, zeta=zeta), 3.0) == pytest.approx(1 / (2 * zeta), rel=2e-3)


def test_notch_gain_at_wn_and_far_from_it():
    assert _gain_at(Notch(wn=2.0, zeta_p=0.5, zeta_z=0.05), 2.0) == pytest.approx(0.1, rel=1e-2)
    # The ideal notch (zeta_z = 0) of the held input: the staircase's harmonics alias back, so the
    # depth at wn is about wn h / 2 (h = 0.01 here), as the ZOH-equivalent's response says exactly.
    deep = _gain_at(Notch(wn=2.0, zeta_p=0.5), 2.0)
    zoh = signal.cont2discrete(signal.tf2ss([1.0, 0.0, 4.0], [1.0, 2.0, 4.0]), 0.01, method="zoh")
    _, hd = signal.dfreqresp(signal.dlti(*zoh[:4], dt=0.01), [2.0 * 0.01])
    assert deep < 2.0 * 0.01 / 2 * 1.1
    assert deep == pytest.approx(abs(hd[0]), rel=1e-3)
    assert _gain_at(Notch(wn=2.0, zeta_p=0.5), 0.05, periods=4, settle=2) == pytest.approx(1.0, abs=2e-3)


# ---- routing --------------------------------------------------------------------------------
def test_sum_n_signs():
    s = SumN(signs="+-+")
    assert s.outputs(0, np.array([1.0, 2.0, 4.0, 100.0, 100.0, 100.0]))[0] == 3.0
    assert SumN.unused_inputs(s.p) == ("u4", "u5", "u6")
    for bad in ("", "+*", "+" * 7):
        with pytest.raises(ParameterError, match=r"signs: expected 1 to 6 characters '\+' or '-'"):
            SumN(signs=bad)


def test_mux_demux_round_trip():
    v = np.array([1.5, -2.0, 3.25])
    np.testing.assert_array_equal(Demux3().outputs(0, Mux3().outputs(0, v)), v)


def test_realisation_and_discretisation_equal_scipy_signal():
    # the blocks use neither (scipy.signal loads uarray, see components/control/linear.py)
    from components.control.linear import tf_to_ss, zoh

    num, den = np.array([2.0, 0.5, 4.0]), np.array([3.0, 1.2, 3.0, 0.7])
    for mine, ref in zip(tf_to_ss(num, den), signal.tf2ss(num, den)):
        np.testing.assert_allclose(mine, np.atleast_2d(ref), rtol=1e-14, atol=1e-15)
    a, b, c, d = tf_to_ss(num, den)
    ad, bd = zoh(a, b, 0.05)
    ref = signal.cont2discrete((a, b, c, d), 0.05, method="zoh")
    np.testing.assert_allclose(ad, ref[0], rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(bd, ref[1], rtol=1e-13, atol=1e-15)
    assert tf_to_ss(np.array([3.0]), np.array([2.0]))[3][0, 0] == 1.5       # a static gain


def test_the_control_blocks_never_load_scipy_signal():
    import subprocess
    import sys

    code = ("import sys\nfrom components.control import BLOCKS\nfrom components.registry import block_class\n"
            "for n in BLOCKS:\n    c = block_class(n)\n    c().step(0.0, 0.1, c.default_inputs())\n"
            "print(sorted(m for m in sys.modules if m.startswith(('scipy.signal', 'scipy.fft'))))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
