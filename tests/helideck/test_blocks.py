"""Helideck blocks in isolation: ship motion (spec check 6), state save/restore, registry, ports."""
from __future__ import annotations

import math

import numpy as np
import pytest

from components.core.block import ParameterError
from components.helideck import BLOCKS
from components.helideck import metrics as hm
from components.helideck.waves import (HelideckShipMotion, HelideckTwoTone, ittc_spectrum, mss_rao_path,
                                       rao_mss, rao_option_b, spreading, spreading_constant)
from components.registry import block_class

# docs/seeds/helideck.md §11.3 calibration targets (standard deviations; exact MSS RAOs)
SIGMA = {
    "ss2": {"heave": 0.058, "heave_rate": 0.045, "heave_acc": 0.037, "roll_deg": 0.16, "roll_rate_deg": 0.13,
            "pitch_deg": 0.19, "pitch_rate_deg": 0.16},
    "ss4": {"heave": 0.55, "heave_rate": 0.38, "heave_acc": 0.30, "roll_deg": 1.33, "roll_rate_deg": 0.88,
            "pitch_deg": 0.84, "pitch_rate_deg": 0.66},
}
SIGMA_DECK30 = {"ss2": {"heave": 0.129, "heave_rate": 0.105, "heave_acc": 0.090},
                "ss4": {"heave": 0.785, "heave_rate": 0.583, "heave_acc": 0.473}}
SEA = {"ss2": dict(hs=0.5, omega0=0.8, beta_mean=math.radians(30.0), spreading=2.0),
       "ss4": dict(hs=2.5, omega0=0.6, beta_mean=math.radians(120.0), spreading=3.0)}
SIGMA_REL_TOL = 0.25      # spec check 6: within 25 % (600 s realisations, seed-dependent)
HS_REL_TOL = 0.02         # 4 sqrt(sum a^2 / 2) = H_s within 2 % (docs/seeds/helideck.md §11.2)
REALISATION = 600.0       # s
SAMPLE = 0.05             # s


def _sigmas(block):
    y = block.series(np.arange(0.0, REALISATION, SAMPLE))
    return hm.sigma_table(y[:, 3:6], y[:, 6:9], y[:, 9:12])


@pytest.mark.parametrize("sea", ["ss2", "ss4"])
@pytest.mark.parametrize("rao_model", [1, 2], ids=["mss_file", "option_b"])
def test_check6_ship_motion_statistics(sea, rao_model):
    b = HelideckShipMotion(rao_model=rao_model, seed=1, **SEA[sea])
    got = _sigmas(b)
    for k, ref in SIGMA[sea].items():
        assert abs(got[k] / ref - 1.0) <= SIGMA_REL_TOL, (k, got[k], ref)
    a = b.components[2]
    assert 4.0 * math.sqrt(float(np.sum(a * a)) / 2.0) == pytest.approx(SEA[sea]["hs"], rel=HS_REL_TOL)


@pytest.mark.parametrize("sea", ["ss2", "ss4"])
def test_check6_deck_point_heave_statistics(sea):
    got = _sigmas(HelideckShipMotion(rao_model=1, seed=1, x_h=30.0, **SEA[sea]))
    for k, ref in SIGMA_DECK30[sea].items():
        assert abs(got[k] / ref - 1.0) <= SIGMA_REL_TOL, (k, got[k], ref)


def test_ship_motion_same_seed_is_bit_identical_and_seeds_differ():
    t = np.arange(0.0, 5.0, 0.01)
    y1 = np.array([HelideckShipMotion(seed=3).outputs(tk, None) for tk in t])
    b = HelideckShipMotion(seed=3)
    y2 = np.array([b.outputs(tk, None) for tk in t])
    y3 = np.array([HelideckShipMotion(seed=4).outputs(tk, None) for tk in t])
    assert np.array_equal(y1, y2)
    assert not np.allclose(y1[:, :12], y3[:, :12])


def test_ship_motion_derivatives_and_disturbance_are_consistent():
    b = HelideckShipMotion(**SEA["ss4"])
    h = 1e-4
    for t in (3.0, 17.5, 40.0):
        y, yp, ym = b.outputs(t, None), b.outputs(t + h, None), b.outputs(t - h, None)
        np.testing.assert_allclose((yp[3:6] - ym[3:6]) / (2 * h), y[6:9], rtol=1e-5, atol=1e-9)
        np.testing.assert_allclose((yp[6:9] - ym[6:9]) / (2 * h), y[9:12], rtol=1e-5, atol=1e-9)
        tau = np.array([50.0, 1.0, 1.0]) * y[9:12] + np.array([500.0, 50.0, 50.0]) * y[6:9]
        np.testing.assert_allclose(y[0:3], tau, rtol=1e-10, atol=1e-12)
    assert b.outputs(0.0, None)[12] == 1.0   # the shipped MSS file is used


def test_spectrum_and_spreading_integrate_to_their_moments():
    w = np.linspace(1e-3, 20.0, 400001)
    m0 = np.trapezoid(ittc_spectrum(w, 2.5, 0.6), w)
    assert 4.0 * math.sqrt(m0) == pytest.approx(2.5, rel=1e-3)
    psi = np.linspace(-math.pi, math.pi, 200001)
    for s in (2.0, 3.0):
        assert np.trapezoid(spreading(psi, 0.3, s), psi) == pytest.approx(1.0, rel=1e-6)
    assert spreading_constant(2.0) == pytest.approx(2 ** 3 * 2 * 1 / (math.pi * 6))


def test_mss_raos_interpolate_the_table_and_option_b_is_close():
    assert mss_rao_path().is_file()
    h3, h4, h5 = rao_mss(np.array([0.1047198]), np.array([0.0]))
    assert abs(h3[0]) == pytest.approx(0.99982276, rel=1e-6)        # first table entry
    # Periodic in heading: 355 deg lies between 350 deg and 0 deg.
    a = rao_mss(np.array([0.6]), np.array([math.radians(355.0)]))[0]
    b0 = rao_mss(np.array([0.6]), np.array([math.radians(350.0)]))[0]
    b1 = rao_mss(np.array([0.6]), np.array([0.0]))[0]
    assert a[0] == pytest.approx(0.5 * (b0[0] + b1[0]))
    # Option B fits the MSS amplitudes (spec: RMS error 6 % heave, 14 % roll, 9 % pitch of the maximum).
    W, B = np.meshgrid(np.linspace(0.25, 1.6, 40), np.radians(np.arange(0, 360, 10)), indexing="ij")
    for k, tol in ((0, 0.10), (1, 0.20), (2, 0.15)):
        ha, hb = np.abs(rao_mss(W, B)[k]), np.abs(rao_option_b(W, B)[k])
        assert np.sqrt(np.mean((ha - hb) ** 2)) <= tol * ha.max(), k


def test_two_tone_disturbance():
    b = HelideckTwoTone()
    y = b.outputs(2.0, None)
    assert y[0] == pytest.approx(150 * math.sin(1.2) + 150 * math.sin(1.6 + 1.0))
    assert y[2] == pytest.approx(math.sin(1.2 + 1.5) + math.sin(1.6 + 2.5))
    with pytest.raises(ParameterError, match="amplitude: expected 6 finite values"):
        HelideckTwoTone(amplitude=(1.0, 2.0))


def test_ship_motion_parameter_messages():
    with pytest.raises(ParameterError, match="rao_model: expected 0 \\(auto\\), 1"):
        HelideckShipMotion(rao_model=3)
    with pytest.raises(ParameterError, match="spreading: expected s >= 1"):
        HelideckShipMotion(spreading=0.5)
    with pytest.raises(ParameterError, match="n_freq: expected an integer >= 1"):
        HelideckShipMotion(n_freq=0)


# ---- every block: registry, port contract, state save/restore -------------------------------------
def _drive(block, n, t0=0.0, h=1e-3):
    rng = np.random.default_rng(5)
    ys = []
    for k in range(n):
        u = block.default_inputs()
        if u.size:
            u = u + 0.01 * rng.standard_normal(u.size)
            if type(block).__name__ in ("HelideckStbPpc", "HelideckConventionalPpc"):
                u[0:3] = [0.5, 0.02, -0.02]
        t = t0 + k * h
        ys.append(block.outputs(t, u))
        block.advance(t, h, u)
    return np.array(ys)


@pytest.mark.parametrize("name", sorted(BLOCKS))
def test_block_contract_and_state_round_trip(name):
    cls = block_class(name)
    assert name.startswith("helideck_")
    for port in cls.OUTPUTS:
        assert set(port.depends_on) <= {p.name for p in cls.INPUTS}
    b = cls()
    _drive(b, 50)
    state = b.get_state()
    y1 = _drive(b, 30, t0=0.05)
    b.set_state(state)
    y2 = _drive(b, 30, t0=0.05)
    assert np.array_equal(y1, y2)
    b.reset()
    c = cls()
    assert np.array_equal(_drive(b, 10), _drive(c, 10))
