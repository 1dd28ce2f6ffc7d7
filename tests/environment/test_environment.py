"""Current, wind and waves against their equations, spectra and statistics (issue 26)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from components.core.block import ParameterError
from components.environment.current import Current
from components.environment.rao import supply_tables
from components.environment.spectra import jonswap, jonswap_factor, norsok_mean, norsok_wind
from components.environment.waves import Waves
from components.environment.wind import Wind, blendermann
from components.helideck.waves import rao_mss

N_SIGMA = 4.0          # statistical tolerances: 4 standard deviations of the estimator
EXACT = 1e-12


def _zeta(block, t):
    w, _, a, eps = block.components
    out = np.empty(t.size)
    for i0 in range(0, t.size, 4000):
        out[i0:i0 + 4000] = np.cos(np.multiply.outer(t[i0:i0 + 4000], w) + eps) @ a
    return out


def _rel_std_of_variance(S, lo, hi, m0, T):
    """Relative standard deviation of the sample variance of a Gaussian process of one-sided
    spectrum S (per rad/s) over a record T: Var(m0_hat) = (2 pi / T) int S^2 dw."""
    return math.sqrt(2.0 * math.pi * quad(lambda w: float(S(w)) ** 2, lo, hi, limit=200)[0] / T) / m0


@pytest.mark.parametrize("gamma", [1.0, 3.3])
def test_realised_significant_wave_height_is_four_sqrt_m0_within_its_statistical_tolerance(gamma):
    hs, wp, T, dt = 3.0, 0.6, 3 * 3600.0, 0.5
    b = Waves(hs=hs, omega_p=wp, gamma=gamma, n_freq=200, seed=7)
    z = np.array([b.outputs(tk, np.array([0.0]))[0] for tk in np.arange(0.0, 600.0, dt)])
    t = np.arange(0.0, T, dt)
    series = _zeta(b, t)
    np.testing.assert_allclose(series[:z.size], z, rtol=0, atol=1e-10)   # the block's own output
    hs_real = 4.0 * math.sqrt(float(np.var(series)))
    m0 = hs * hs / 16.0

    def S(w):
        return jonswap(w, hs, wp, gamma)
    # what the band [0.5, 4] w_p leaves out (deterministic), plus 4 sigma of the estimator
    band = quad(S, 0.5 * wp, 4.0 * wp, limit=200)[0]
    deficit = 1.0 - math.sqrt(band / m0)
    sigma_hs = 0.5 * _rel_std_of_variance(S, 0.5 * wp, 4.0 * wp, m0, T)
    assert deficit < 0.005 and sigma_hs < 0.02
    assert abs(hs_real / hs - 1.0) <= deficit + N_SIGMA * sigma_hs, (hs_real, deficit, sigma_hs)


def test_jonswap_is_normalised_to_hs_squared_over_16_and_close_to_dnv_closed_form():
    for gamma in (1.0, 2.0, 3.3, 5.0):
        m0 = quad(lambda w: float(jonswap(w, 2.0, 0.7, gamma)), 0.0, np.inf, limit=400)[0]
        assert m0 == pytest.approx(0.25, rel=1e-8)
        assert jonswap_factor(gamma) == pytest.approx(1.0 - 0.287 * math.log(gamma), rel=0.005)
    w = np.linspace(0.3, 2.0, 2001)
    assert w[np.argmax(jonswap(w, 2.0, 0.7, 3.3))] == pytest.approx(0.7, abs=1e-3)   # the peak


def test_waves_same_seed_is_bit_identical_and_another_seed_differs():
    psi = np.array([0.3])
    runs = [[Waves(seed=s).outputs(0.1 * k, psi) for k in range(50)] for s in (4, 4, 5)]
    a, b, c = (np.array(r) for r in runs)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a[:, 0], c[:, 0])


def test_first_order_heave_roll_pitch_match_the_helideck_rao_interpolation_on_one_component():
    b = Waves(hs=2.0, n_freq=1, seed=3, beta_wave=1.2)
    w, beta, a, eps = b.components
    for psi, t in ((0.0, 3.0), (0.4, 17.5), (-2.0, 100.0)):
        y = b.outputs(t, np.array([psi]))
        h3, h4, h5 = rao_mss(w, beta - psi)
        for got, h in zip(y[3:6], (h3, h4, h5)):
            assert got == pytest.approx(float((h * a * np.exp(1j * (w * t + eps))).real[0]), abs=1e-12)
        c, s = math.cos(psi), math.sin(psi)
        assert y[7:10] == pytest.approx([c * y[1] - s * y[2], s * y[1] + c * y[2], y[6]], abs=EXACT)


def test_mean_drift_is_sum_of_a_squared_times_the_qtf_and_pushes_astern_in_head_seas():
    hs, wp = 2.5, 0.6
    b = Waves(hs=hs, omega_p=wp, n_freq=100, beta_wave=math.pi, seed=2)
    w, _, a, _ = b.components
    _, head, _, wd, drift = supply_tables()
    j = int(np.argmin(abs(head - math.pi)))           # head sea: the 180 deg column, no heading interpolation
    want = [float(np.sum(a * a * np.interp(w, wd, drift[d][:, j]))) for d in range(3)]
    got = b.outputs(0.0, np.array([0.0]))[10:13]
    assert got == pytest.approx(want, rel=1e-12, abs=1e-9)
    assert got[0] < 0 and abs(got[1]) < 1e-3 * abs(got[0])
    # 2 int S D dw of the continuous spectrum, to the discretisation's accuracy
    cont = 2.0 * quad(lambda x: float(jonswap(x, hs, wp, 3.3) * np.interp(x, wd, drift[0][:, j])),
                      0.5 * wp, 4.0 * wp, limit=200, points=wd[(wd > 0.5 * wp) & (wd < 4.0 * wp)])[0]
    assert got[0] == pytest.approx(cont, rel=0.03)
    # quadratic in H_s; and the block's switch
    assert Waves(hs=2 * hs, omega_p=wp, beta_wave=math.pi, seed=2).outputs(0.0, np.array([0.0]))[10] == \
        pytest.approx(4.0 * got[0], rel=1e-12)
    assert np.all(Waves(drift=False).outputs(0.0, np.array([0.0]))[10:13] == 0.0)


@pytest.mark.parametrize("dt", [1.0, 10.0])
def test_gauss_markov_current_has_the_stationary_variance_and_correlation_at_any_step(dt):
    sigma, mu, n = 0.1, 0.02, 100_000
    b = Current(V_mean=1.0, sigma_V=sigma, mu_V=mu, seed=11)
    x = np.empty(n)
    for k in range(n):
        b.advance(k * dt, dt, None)
        x[k] = b.outputs(0.0, None)[0] - 1.0
    a = math.exp(-mu * dt)
    n_eff = n * (1 - a * a) / (1 + a * a)              # AR(1): Var(sample variance) = 2 sigma^4 / n_eff
    assert np.var(x) == pytest.approx(sigma ** 2, rel=N_SIGMA * math.sqrt(2.0 / n_eff))
    rho = float(np.corrcoef(x[:-1], x[1:])[0, 1])
    assert rho == pytest.approx(a, abs=N_SIGMA * (1 - a * a) / math.sqrt(n))


def test_constant_current_components_and_seed_determinism():
    y = Current(V_mean=0.5, beta_mean=math.radians(20.0)).outputs(0.0, None)
    assert y == pytest.approx([0.5, math.radians(20.0), 0.5 * math.cos(math.radians(20.0)),
                               0.5 * math.sin(math.radians(20.0))], abs=EXACT)
    series = []
    for seed in (3, 3, 4):
        b = Current(sigma_V=0.05, sigma_beta=0.1, seed=seed)
        series.append([b.step(k, 1.0, None) for k in range(100)])
    assert np.array_equal(series[0], series[1]) and not np.array_equal(series[0], series[2])


def test_mean_wind_load_matches_blendermann_by_hand_at_head_beam_and_quartering_wind():
    p = dict(U10=15.0, z=10.0, gust=False, A_Fw=300.0, A_Lw=800.0, L_oa=76.2, s_L=4.0)
    q = 0.5 * 1.225 * 15.0 ** 2
    head = Wind(beta_w=0.0, **p).outputs(0.0, np.zeros(4))
    assert head[:3] == pytest.approx([-q * 0.55 * 300.0, 0.0, 0.0], abs=1e-9)
    # wind from starboard (beta_w = 90 deg, psi = 0): gamma_rw = -90 deg, pushed to port
    beam = Wind(beta_w=math.pi / 2, **p).outputs(0.0, np.zeros(4))
    assert beam[5] == pytest.approx(-math.pi / 2)
    assert beam[:3] == pytest.approx([0.0, -q * 0.90 * 800.0, -q * 0.90 * 800.0 * 4.0], abs=1e-6)
    # wind from 45 deg off the port bow, by the formula with its cross-force denominator
    g = math.pi / 4
    cdl = 0.55 * 300.0 / 800.0
    den = 1.0 - 0.5 * 0.55 * (1.0 - cdl / 0.90)
    want = [-q * 0.55 * math.cos(g) / den * 300.0, q * 0.90 * math.sin(g) / den * 800.0,
            q * (4.0 / 76.2 + 0.18 * math.pi / 4) * 0.90 * math.sin(g) / den * 800.0 * 76.2]
    assert Wind(beta_w=-g, **p).outputs(0.0, np.zeros(4))[:3] == pytest.approx(want, rel=1e-12)
    assert blendermann(-g, 0.9, 0.55, 0.8, 0.55, 300.0, 800.0, 4.0, 76.2)[2] == pytest.approx(-want[2] / (q * 800 * 76.2))


def test_relative_wind_adds_the_vessel_velocity():
    # heading north into a 10 m/s north wind at 5 m/s: 15 m/s on the bow
    y = Wind(U10=10.0, gust=False, beta_w=0.0).outputs(0.0, np.array([0.0, 5.0, 0.0, 0.0]))
    assert y[4] == pytest.approx(15.0) and y[5] == pytest.approx(0.0)
    # the same wind seen with the vessel turned to east (psi = 90 deg): from port, gamma_rw = +90 deg
    y = Wind(U10=10.0, gust=False, beta_w=0.0).outputs(0.0, np.array([math.pi / 2, 0.0, 0.0, 0.0]))
    assert y[5] == pytest.approx(math.pi / 2) and y[1] > 0


def test_gust_variance_is_the_norsok_spectrum_integral_and_the_realised_series_matches():
    u0, z, T = 15.0, 20.0, 20 * 3600.0
    b = Wind(U10=u0, z=z, seed=5)
    assert b.mean == pytest.approx(norsok_mean(u0, z))
    band = quad(lambda f: float(norsok_wind(f, u0, z)), b.p.f_min, b.p.f_max, limit=400)[0]
    m0 = float(np.sum(b.amplitudes ** 2)) / 2.0
    assert m0 == pytest.approx(band, rel=0.01)         # 200 geometric bins
    v = np.concatenate([b.speed(np.arange(i, i + 3600.0, 1.0)) for i in np.arange(0.0, T, 3600.0)])
    rel = math.sqrt(quad(lambda f: float(norsok_wind(f, u0, z)) ** 2, b.p.f_min, b.p.f_max, limit=400)[0] / T) / m0
    assert np.var(v) == pytest.approx(m0, rel=N_SIGMA * rel)
    assert np.mean(v) == pytest.approx(b.mean, abs=N_SIGMA * math.sqrt(m0 * rel))
    assert b.outputs(123.0, np.zeros(4))[3] == pytest.approx(float(b.speed(123.0)), abs=EXACT)


@pytest.mark.parametrize("cls, kwargs, match", [
    (Waves, dict(hs=-1.0), r"hs: expected a wave height >= 0 m, got -1.0"),
    (Waves, dict(gamma=0.5), r"gamma: expected a peak enhancement in \[1, 10\], got 0.5"),
    (Waves, dict(w_min_factor=5.0), r"w_min_factor, w_max_factor: expected 0 < w_min_factor < w_max_factor"),
    (Waves, dict(n_freq=0), r"n_freq: expected an integer >= 1, got 0"),
    (Current, dict(sigma_V=-0.1), r"sigma_V: expected a value >= 0, got -0.1"),
    (Current, dict(mu_V=0.0), r"mu_V: expected an inverse time constant > 0 1/s, got 0.0"),
    (Wind, dict(z=0.5), r"z: expected a height >= 1 m"),
    (Wind, dict(f_min=1.0), r"f_min, f_max: expected 0 < f_min < f_max"),
    (Wind, dict(A_Lw=0.0), r"A_Lw: expected a value > 0, got 0.0"),
    (Wind, dict(U10=float("nan")), r"U10: expected a finite number, got nan"),
])
def test_environment_parameters_are_validated(cls, kwargs, match):
    with pytest.raises(ParameterError, match=match):
        cls(**kwargs)
