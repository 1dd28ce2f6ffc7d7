"""GNSS, compass, gyro and transport delay: statistics, holds, exact delays, seeds (issue 26)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from components.core.block import ParameterError
from components.sensors.delay import TransportDelay, TransportDelay3
from components.sensors.navigation import Compass, Gnss, Gyro

N_SIGMA = 4.0


def _run(block, u_of_t, dt, n):
    return np.array([block.step(k * dt, dt, np.asarray(u_of_t(k * dt), float)) for k in range(n)])


def test_gnss_white_noise_has_its_standard_deviation_and_zero_mean():
    n = 20000
    y = _run(Gnss(T_s=1.0, sigma=(0.5, 0.8), sigma_b=(0.0, 0.0), seed=3), lambda t: [10.0, -5.0], 1.0, n)
    for i, (mean, sd) in enumerate(((10.0, 0.5), (-5.0, 0.8))):
        assert np.std(y[:, i]) == pytest.approx(sd, rel=N_SIGMA / math.sqrt(2 * n))
        assert np.mean(y[:, i]) == pytest.approx(mean, abs=N_SIGMA * sd / math.sqrt(n))
    assert np.all(y[:, 2] == 1.0)


def test_gnss_gauss_markov_bias_has_its_variance_and_correlation():
    n, T_b, s_b = 100_000, 50.0, 2.0
    y = _run(Gnss(T_s=1.0, sigma=(0.0, 0.0), sigma_b=(s_b, s_b), T_b=T_b, bias0=(0.0, 0.0), seed=4),
             lambda t: [0.0, 0.0], 1.0, n)
    b = y[1000:, 0]          # the bias in each sample; started at 0, stationary after 20 T_b
    a = math.exp(-1.0 / T_b)
    n_eff = b.size * (1 - a * a) / (1 + a * a)
    assert np.var(b) == pytest.approx(s_b ** 2, rel=N_SIGMA * math.sqrt(2.0 / n_eff))
    assert np.array_equal(y[:, 0], y[:, 3])         # measurement = true (0) + bias, no noise
    assert float(np.corrcoef(b[:-1], b[1:])[0, 1]) == pytest.approx(a, abs=N_SIGMA * (1 - a * a) / math.sqrt(b.size))


def test_gnss_samples_at_its_period_and_holds_between():
    y = _run(Gnss(T_s=1.0, sigma=(0.1, 0.1), sigma_b=(0.0, 0.0), seed=1), lambda t: [t, 0.0], 0.1, 50)
    for k0 in range(0, 50, 10):
        assert np.all(y[k0:k0 + 10, 0] == y[k0, 0])
        assert y[k0, 0] == pytest.approx(k0 * 0.1, abs=0.5)


def test_gnss_scheduled_outage_holds_the_last_fix_and_says_so():
    g = Gnss(T_s=1.0, sigma=(0.2, 0.2), sigma_b=(0.0, 0.0), t_out_start=10.0, t_out_end=20.0, seed=2)
    y = _run(g, lambda t: [t, 2 * t], 0.5, 60)
    t = 0.5 * np.arange(60)
    out = (t >= 10.0) & (t < 20.0)
    last = y[int(np.flatnonzero(t == 9.0)[0]), :2]
    assert np.all(y[out, 2] == 0.0) and np.all(y[~out, 2] == 1.0)
    assert np.all(y[out, :2] == last)
    assert y[np.flatnonzero(t == 20.0)[0], 0] == pytest.approx(20.0, abs=1.0)     # back at 20 s


def test_gnss_markov_dropouts_hold_and_take_their_stationary_share():
    n, pl, pr = 40_000, 0.02, 0.2
    y = _run(Gnss(T_s=1.0, sigma=(0.3, 0.3), sigma_b=(0.0, 0.0), p_loss=pl, p_recover=pr, seed=8),
             lambda t: [t, 0.0], 1.0, n)
    lost = y[:, 2] == 0.0
    share = pl / (pl + pr)
    # a two-state chain: the share's variance is inflated by the runs' correlation (1 - pl - pr)
    lam = 1.0 - pl - pr
    sd = math.sqrt(share * (1 - share) * (1 + lam) / (1 - lam) / n)
    assert lost.mean() == pytest.approx(share, abs=N_SIGMA * sd)
    k = np.flatnonzero(lost[1:] & ~lost[:-1]) + 1       # first samples of dropouts
    assert np.all(y[k, 0] == y[k - 1, 0])


@pytest.mark.parametrize("cls", [Gnss, Compass, Gyro])
def test_sensors_same_seed_is_bit_identical_and_another_seed_differs(cls):
    u = (lambda t: [t, -t]) if cls is Gnss else (lambda t: [0.01 * t])
    runs = [_run(cls(seed=s), u, 0.1, 300) for s in (5, 5, 6)]
    assert np.array_equal(runs[0], runs[1]) and not np.array_equal(runs[0], runs[2])


def test_compass_bias_is_a_random_walk_and_the_output_is_wrapped_and_quantised():
    n, T_s, rw = 20_000, 0.1, 1e-3
    y = _run(Compass(T_s=T_s, sigma=0.0, sigma_rw=rw, seed=3), lambda t: [3.1], T_s, n)
    inc = np.diff(y[:, 1])
    assert np.var(inc) == pytest.approx(rw * rw * T_s, rel=N_SIGMA * math.sqrt(2.0 / n))
    assert abs(np.mean(inc)) < N_SIGMA * rw * math.sqrt(T_s / n)
    assert np.all(np.abs(y[:, 0]) <= math.pi)
    q = math.radians(0.1)
    y = _run(Compass(T_s=T_s, sigma=0.01, sigma_rw=0.0, resolution=q, seed=3), lambda t: [0.3], T_s, 500)
    assert np.allclose(y[:, 0] / q, np.round(y[:, 0] / q), rtol=0, atol=1e-9)
    w = _run(Compass(T_s=T_s, sigma=0.0, sigma_rw=0.0, bias0=0.2), lambda t: [3.1], T_s, 3)
    assert w[0, 0] == pytest.approx(3.3 - 2 * math.pi)


def test_gyro_measures_rate_plus_bias_and_noise():
    n = 20_000
    y = _run(Gyro(T_s=0.1, sigma=1e-3, sigma_rw=0.0, bias0=5e-4, seed=2), lambda t: [0.02], 0.1, n)
    assert np.mean(y[:, 0]) == pytest.approx(0.0205, abs=N_SIGMA * 1e-3 / math.sqrt(n))
    assert np.std(y[:, 0]) == pytest.approx(1e-3, rel=N_SIGMA / math.sqrt(2 * n))


@pytest.mark.parametrize("m, frac", [(3, 0.0), (3, 0.5), (1, 0.0)])
def test_transport_delay_is_exact_on_the_held_input(m, frac):
    dt = 0.1
    T = (m + frac) * dt if frac else m * dt
    d = TransportDelay(T=T, y0=(-7.0,))
    u = np.sin(0.3 * np.arange(200))
    y = np.array([d.step(k * dt, dt, np.array([u[k]]))[0] for k in range(200)])
    lag = m + (1 if frac else 0)                  # u(t - T) of the held input: the point at or before t - T
    assert np.all(y[:lag] == -7.0)
    assert np.array_equal(y[lag:], u[:-lag])
    assert len(d.times) <= lag + 1               # only what t - T can still reach is kept


def test_transport_delay_3_and_a_variable_step():
    d = TransportDelay3(T=1.0)
    times = [0.0, 0.25, 0.5, 1.0, 1.1, 1.6, 2.0, 2.6]
    ys = []
    for k, t in enumerate(times[:-1]):
        ys.append(d.step(t, times[k + 1] - t, np.array([t, 2 * t, 3 * t]))[0])
    # y(t) = u at the latest t_i <= t - 1
    want = [0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 1.0]
    assert ys == pytest.approx(want)


@pytest.mark.parametrize("cls, kwargs, match", [
    (Gnss, dict(T_s=0.0), r"T_s: expected a sample period > 0 s, got 0.0"),
    (Gnss, dict(sigma=(0.1, -0.1)), r"sigma: expected noise standard deviations >= 0"),
    (Gnss, dict(p_loss=1.5), r"p_loss: expected a probability in \[0, 1\], got 1.5"),
    (Gnss, dict(t_out_start=5.0, t_out_end=5.0), r"t_out_end: expected an outage end > t_out_start = 5.0"),
    (Compass, dict(sigma_rw=-1.0), r"sigma_rw: expected a random-walk intensity >= 0, got -1.0"),
    (Gyro, dict(resolution=-0.1), r"resolution: expected a quantisation step >= 0 \(0: none\), got -0.1"),
    (TransportDelay, dict(T=0.0), r"T: expected a delay > 0 s, got 0.0"),
    (TransportDelay3, dict(y0=(0.0,)), r"y0: expected 3 values, got 1"),
])
def test_sensor_parameters_are_validated(cls, kwargs, match):
    with pytest.raises(ParameterError, match=match):
        cls(**kwargs)
