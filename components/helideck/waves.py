"""Ship motion of the MSS supply vessel in irregular seas and the disturbance it induces.

docs/seeds/helideck.md §11 (paper §4, Tables 2-3; cited: MSS ``Wave_init.m``, ``waveMotionRAO.m``).

Sea state (§11.2): ITTC spectrum S(w) = (5/16) H_s^2 w0^4 w^-5 exp(-(5/4)(w0/w)^4) [m^2 s];
directional spreading D(psi) = K(s) cos^{2s}(psi - beta_mean) for |psi - beta_mean| <= pi/2,
K(s) = 2^{2s-1} s! (s-1)! / (pi (2s-1)!). N_w frequencies on (0, 3 w0], one drawn uniformly inside
each bin, N_psi directions spaced pi/N_psi and centred on beta_mean; amplitudes
a_jk = sqrt(2 S(w_j) D(psi_k) dw dpsi) and independent phases eps_jk ~ U[0, 2 pi), all from
``np.random.Generator(PCG64(seed))`` at reset, so the same seed gives bit-identical motion.
Directions follow MSS: relative wave direction, 0 = following sea, pi/2 = beam, pi = head sea
(ship heading 0, zero speed, so the encounter frequency is the wave frequency).

Ship response (§11.3), heave/roll/pitch of the platform base, NED (z down):

    eta_d(t) = Re sum_jk H_d(w_j, psi_k) a_jk exp(i (w_j t + eps_jk)),   d in {3, 4, 5}

velocities and accelerations with i w H and -w^2 H (analytic). Deck point (x_h, y_h) from the
motion reference point: z_h = z - x_h theta + y_h phi (complex RAOs combined).

RAOs: Option A [cited: MSS] from ``data/supply.mat`` (MSS ``HYDRO/vessels_shipx/supply``, MIT
licence, notice in ``data/LICENSE``): Re and Im of amp * exp(i phase) interpolated linearly in
frequency (clamped at the table ends) and periodically in heading. Option B [reconstructed: the
spec's least-squares fit to the MSS amplitudes] the parametric forms of §11.3. ``rao_model``:
0 = the file if present, else Option B (the ``rao_source`` output says which: 1 file, 2 parametric),
1 = the file (ParameterError if missing), 2 = Option B.

Ship-induced disturbance (§11.4) [reconstructed; the paper only names it]:

    tau_s = scale * (M_a q_s'' + D_a q_s'),   q_s = [z_h, phi_s, theta_s]

i.e. the spec's default ``relative_terms = False``: the legs' inertial reaction to the base
acceleration and their damping on the base velocity, purely exogenous as the internal-model
assumption (§9) requires. (The -D_a q' - K_a q relative parts and the "moving_frame" model of
§11.4 are not implemented: they would make tau_s depend on the platform state.)

The wave sum (N_w * N_psi = 660 components) is the main cost of the whole simulation (docs/seeds/helideck.md §13); it
is one cos/sin evaluation of the 660 phases and one (12 x 1320) matrix-vector product per
communication point, cached for repeated ``outputs`` calls at the same t.

| port | dir | size | unit | meaning |
|---|---|---|---|---|
| tau_s | out | 3 | N, N.m, N.m | ship-induced disturbance on [heave, roll, pitch] |
| q_s | out | 3 | m, rad, rad | deck motion [z_h (+down), phi_s, theta_s] |
| qdot_s | out | 3 | m/s, rad/s, rad/s | its rate |
| qddot_s | out | 3 | m/s2, rad/s2, rad/s2 | its acceleration |
| rao_source | out | 1 | 1 | 1: MSS RAO file, 2: parametric Option B |

All outputs are functions of time only.

The module also holds :class:`HelideckTwoTone`, the two-tone disturbance of §11.4 used to test
the disturbance estimator exactly inside its k = 2 internal model.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

import components
from components.core.block import Block, ParameterError, Port, check_count, param

__all__ = ["ittc_spectrum", "spreading", "spreading_constant", "rao_option_b", "rao_mss", "mss_rao_path",
           "wave_components", "HelideckShipMotion", "HelideckTwoTone"]

MSS_FILE = "supply.mat"
L_PP = 82.8      # m, length between perpendiculars (paper Table 2)
BEAM = 19.2      # m, breadth (paper Table 2)
G_WAVE = 9.81    # m/s2, gravity in the wave dispersion relation (MSS vessel.main.g)

_FORCE = ("N", "N.m", "N.m")


def ittc_spectrum(w, hs: float, w0: float):
    """ITTC (modified Pierson-Moskowitz) wave spectrum S(w) [m^2 s] for w > 0 (rad/s)."""
    w = np.asarray(w, dtype=float)
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        s = (5.0 / 16.0) * hs * hs * w0 ** 4 * w ** -5.0 * np.exp(-1.25 * (w0 / w) ** 4)
    return np.where(w > 0, s, 0.0)


def spreading_constant(s: float) -> float:
    """K(s) = 2^{2s-1} s! (s-1)! / (pi (2s-1)!), with Gamma functions for non-integer s."""
    return 2.0 ** (2.0 * s - 1.0) * math.gamma(s + 1.0) * math.gamma(s) / (math.pi * math.gamma(2.0 * s))


def spreading(psi, beta_mean: float, s: float):
    """Directional spreading D(psi) (1/rad), zero beyond +-pi/2 from the mean direction."""
    d = np.angle(np.exp(1j * (np.asarray(psi, dtype=float) - beta_mean)))
    return np.where(np.abs(d) <= 0.5 * math.pi, spreading_constant(s) * np.cos(d) ** (2.0 * s), 0.0)


def _sinc(x):
    return np.sinc(np.asarray(x) / math.pi)


def _so(wn: float, zeta: float, w):
    return wn * wn / (wn * wn - w * w + 2j * zeta * wn * w)


def rao_option_b(w, beta):
    """Parametric heave/roll/pitch RAOs (docs/seeds/helideck.md §11.3 Option B); returns (H3 m/m, H4 rad/m, H5 rad/m)."""
    w = np.asarray(w, dtype=float)
    beta = np.asarray(beta, dtype=float)
    k = w * w / G_WAVE
    cb, sb = np.abs(np.cos(beta)), np.abs(np.sin(beta))
    lz = 0.8628 * L_PP * cb + 0.2378 * BEAM * sb
    lp = 0.6332 * L_PP * cb + 0.3 * BEAM * sb
    h3 = _so(1.117, 0.546, w) * _sinc(k * lz / 2.0)
    h4 = -1j * 1.4751 * k * np.sin(beta) * _so(0.4311, 0.2672, w)
    h5 = 1j * 0.8463 * k * np.cos(beta) * _so(0.8841, 0.3932, w) * np.abs(_sinc(k * lp / 2.0))
    return h3, h4, h5


def mss_rao_path() -> Path:
    """The MSS RAO file (the one of the FMU that carries it, in a host that runs several of ours)."""
    return components.data_path(f"helideck/data/{MSS_FILE}")


@lru_cache(maxsize=2)
def _mss_tables(path: str):
    from scipy.io import loadmat

    v = loadmat(path, squeeze_me=True, struct_as_record=False)["vessel"]
    w = np.asarray(v.motionRAO.w, dtype=float)
    head = np.asarray(v.headings, dtype=float)
    tabs = []
    for dof in (2, 3, 4):  # 0-based heave, roll, pitch
        amp = np.asarray(v.motionRAO.amp[dof], dtype=float)[:, :, 0]
        ph = np.asarray(v.motionRAO.phase[dof], dtype=float)[:, :, 0]
        tabs.append(amp * np.exp(1j * ph))
    return w, head, tuple(tabs)


def rao_mss(w, beta, path: Path | None = None):
    """MSS supply-vessel RAOs at frequencies ``w`` and relative directions ``beta`` (same shape).

    Re and Im are interpolated bilinearly: in frequency (clamped at the table ends) and in heading
    (periodic, the 350-360 deg gap closes on 0 deg). Returns (H3 m/m, H4 rad/m, H5 rad/m).
    """
    wt, ht, tabs = _mss_tables(str(path or mss_rao_path()))
    w = np.asarray(w, dtype=float)
    beta = np.mod(np.asarray(beta, dtype=float), 2.0 * math.pi)
    hp = np.append(ht, 2.0 * math.pi)
    j = np.clip(np.searchsorted(hp, beta, side="right") - 1, 0, len(ht) - 1)
    fb = (beta - hp[j]) / (hp[j + 1] - hp[j])
    j1 = (j + 1) % len(ht)
    wc = np.clip(w, wt[0], wt[-1])
    i = np.clip(np.searchsorted(wt, wc, side="right") - 1, 0, len(wt) - 2)
    fw = (wc - wt[i]) / (wt[i + 1] - wt[i])
    out = []
    for tab in tabs:
        v00, v10 = tab[i, j], tab[i + 1, j]
        v01, v11 = tab[i, j1], tab[i + 1, j1]
        out.append((1 - fw) * (1 - fb) * v00 + fw * (1 - fb) * v10 + (1 - fw) * fb * v01 + fw * fb * v11)
    return tuple(out)


def wave_components(hs: float, w0: float, beta_mean: float, s: float, n_freq: int, n_dir: int, seed: int,
                    w_max_factor: float = 3.0):
    """Discretised directional sea (docs/seeds/helideck.md §11.2).

    Returns (w, psi, a, eps), each of shape (n_freq, n_dir): frequency (rad/s), direction (rad),
    amplitude (m) and phase (rad). The RNG draws the in-bin frequencies first, then the phases.
    """
    rng = np.random.Generator(np.random.PCG64(seed))
    dw = w_max_factor * w0 / n_freq
    w = (np.arange(n_freq) + rng.uniform(size=n_freq)) * dw
    dpsi = math.pi / n_dir
    psi = beta_mean + (np.arange(n_dir) - 0.5 * (n_dir - 1)) * dpsi
    eps = rng.uniform(0.0, 2.0 * math.pi, size=(n_freq, n_dir))
    a = np.sqrt(2.0 * ittc_spectrum(w, hs, w0)[:, None] * spreading(psi, beta_mean, s)[None, :] * dw * dpsi)
    W, PSI = np.meshgrid(w, psi, indexing="ij")
    return W, PSI, a, eps


@dataclass(frozen=True)
class HelideckShipMotionParams:
    hs: float = param(0.5, "m", "significant wave height H_s (SS2 0.5, SS4 2.5; paper Table 3)")
    omega0: float = param(0.8, "rad/s", "spectral peak frequency w0 (SS2 0.8, SS4 0.6)")
    beta_mean: float = param(math.radians(30.0), "rad", "mean relative wave direction (0 following, pi/2 beam, "
                             "pi head sea; SS2 30 deg, SS4 120 deg)")
    spreading: float = param(2.0, "1", "spreading factor s of cos^{2s} (SS2 2, SS4 3)")
    n_freq: int = param(60, "1", "number of frequency bins N_w on (0, w_max_factor*w0]")
    n_dir: int = param(11, "1", "number of directions N_psi (spacing pi/N_psi, centred on beta_mean)")
    w_max_factor: float = param(3.0, "1", "upper frequency of the discretisation / w0")
    seed: int = param(1, "1", "seed of the PCG64 generator (in-bin frequencies, then phases)")
    rao_model: int = param(0, "1", "0: MSS supply.mat if present else parametric; 1: MSS file; "
                           "2: parametric Option B (docs/seeds/helideck.md §11.3)")
    x_h: float = param(0.0, "m", "deck point x (forward) from the motion reference point")
    y_h: float = param(0.0, "m", "deck point y (starboard) from the motion reference point")
    m_a: tuple = param((50.0, 1.0, 1.0), "", "leg inertia M_a diagonal [kg, kg.m2, kg.m2] (docs/seeds/helideck.md §11.4)")
    d_a: tuple = param((500.0, 50.0, 50.0), "", "leg damping D_a diagonal [N.s/m, N.m.s/rad, N.m.s/rad] "
                       "(docs/seeds/helideck.md §11.4)")
    disturbance_scale: float = param(1.0, "1", "global factor on tau_s (ship_disturbance_scale)")

    def __post_init__(self):
        for name in ("hs", "spreading"):
            v = getattr(self, name)
            if not (v >= 0 and math.isfinite(v)):
                raise ParameterError(f"{name}: expected a finite value >= 0, got {v!r}")
        for name in ("omega0", "w_max_factor"):
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise ParameterError(f"{name}: expected a finite value > 0, got {v!r}")
        if self.spreading < 1.0:
            raise ParameterError(f"spreading: expected s >= 1, got {self.spreading!r}")
        for name in ("n_freq", "n_dir"):
            v = getattr(self, name)
            check_count(name, v)
        check_count("seed", self.seed, 0)
        if self.rao_model not in (0, 1, 2):
            raise ParameterError(f"rao_model: expected 0 (auto), 1 (MSS file) or 2 (parametric), got {self.rao_model!r}")
        if self.rao_model == 1 and not mss_rao_path().is_file():
            raise ParameterError(f"rao_model: expected the MSS RAO file at {mss_rao_path()}, it is missing "
                                 f"(use rao_model = 2 for the parametric RAOs)")
        for name in ("m_a", "d_a"):
            v = getattr(self, name)
            if len(v) != 3 or not all(math.isfinite(float(x)) for x in v):
                raise ParameterError(f"{name}: expected 3 finite values, got {v!r}")


class HelideckShipMotion(Block):
    """Supply-vessel deck motion in a directional ITTC sea and the induced disturbance tau_s."""

    DESCRIPTION = "MSS supply vessel heave/roll/pitch in an ITTC directional sea (RAOs) and tau_s = M_a q_s'' + D_a q_s'"
    Params = HelideckShipMotionParams
    DATA_FILES = ("helideck/data",)   # supply.mat (rao_model 0 and 1) with its licence and source
    INPUTS = ()
    OUTPUTS = (
        Port("tau_s", "output", _FORCE, "ship-induced disturbance on the platform [heave force (N, +down), "
             "roll moment (N.m), pitch moment (N.m)]", 0.0, 3, ()),
        Port("q_s", "output", ("m", "rad", "rad"), "deck motion at the platform base, NED [z_h (m, +down), "
             "roll phi_s (rad), pitch theta_s (rad)]", 0.0, 3, ()),
        Port("qdot_s", "output", ("m/s", "rad/s", "rad/s"), "deck motion rate [z_h', phi_s', theta_s']", 0.0, 3, ()),
        Port("qddot_s", "output", ("m/s2", "rad/s2", "rad/s2"), "deck motion acceleration [z_h'', phi_s'', "
             "theta_s'']", 0.0, 3, ()),
        Port("rao_source", "output", "1", "RAOs in use: 1 MSS supply.mat (Option A), 2 parametric (Option B)",
             0.0, 1, ()),
    )
    STATE = ()

    def reset(self):
        p = self.p
        W, PSI, a, eps = wave_components(p.hs, p.omega0, p.beta_mean, p.spreading, p.n_freq, p.n_dir, p.seed,
                                         p.w_max_factor)
        use_file = p.rao_model == 1 or (p.rao_model == 0 and mss_rao_path().is_file())
        h3, h4, h5 = (rao_mss if use_file else rao_option_b)(W, PSI)
        self.rao_source = 1.0 if use_file else 2.0
        zh = h3 - p.x_h * h5 + p.y_h * h4
        keep = (a > 0).ravel()
        w = W.ravel()[keep]
        c = (a * np.exp(1j * eps)).ravel()[keep]
        pos = np.stack([zh.ravel()[keep], h4.ravel()[keep], h5.ravel()[keep]]) * c   # (3, N) complex
        vel = pos * (1j * w)
        acc = pos * (-w * w)
        ma = np.asarray(p.m_a, float)[:, None]
        da = np.asarray(p.d_a, float)[:, None]
        tau = p.disturbance_scale * (ma * acc + da * vel)
        coef = np.vstack([tau, pos, vel, acc])                                      # (12, N)
        # Re(A e^{iwt}) = Re(A) cos(wt) - Im(A) sin(wt): one real (12, 2N) matrix on [cos; sin].
        self._W = np.ascontiguousarray(np.hstack([coef.real, -coef.imag]))
        self._w = np.ascontiguousarray(w)
        n = w.size
        self._n = n
        self._wt = np.empty(n)
        self._cs = np.empty(2 * n)
        self._y = np.zeros(13)
        self._y[12] = self.rao_source
        self._t_cached = None
        self.components = (W, PSI, a, eps)

    def outputs(self, t, u):
        if t != self._t_cached:
            n = self._n
            np.multiply(self._w, t, out=self._wt)
            np.cos(self._wt, out=self._cs[:n])
            np.sin(self._wt, out=self._cs[n:])
            np.dot(self._W, self._cs, out=self._y[:12])
            self._t_cached = t
        return self._y.copy()

    def advance(self, t, dt, u):
        pass

    def series(self, t):
        """All 12 signals [tau_s, q_s, qdot_s, qddot_s] at the times ``t`` (array (len(t), 12)), vectorised."""
        t = np.asarray(t, dtype=float)
        out = np.empty((t.size, 12))
        for i0 in range(0, t.size, 2000):
            wt = np.multiply.outer(t[i0:i0 + 2000], self._w)
            out[i0:i0 + 2000] = np.hstack([np.cos(wt), np.sin(wt)]) @ self._W.T
        return out


N_TONES = 2


@dataclass(frozen=True)
class HelideckTwoToneParams:
    omega: tuple = param((0.6, 0.8), "rad/s", "tone frequencies w_j (docs/seeds/helideck.md §11.4)")
    amplitude: tuple = param((150.0, 150.0, 1.0, 1.0, 1.0, 1.0), "",
                             "amplitudes A_ij, row-major (channel i = heave, roll, pitch; tone j): "
                             "N for heave, N.m for roll/pitch")
    phase: tuple = param((0.0, 1.0, 0.5, 2.0, 1.5, 2.5), "rad", "phases phi_ij, row-major like amplitude")

    def __post_init__(self):
        if len(self.omega) != N_TONES:
            raise ParameterError(f"omega: expected {N_TONES} values, got {len(self.omega)}")
        for name in ("amplitude", "phase"):
            v = getattr(self, name)
            if len(v) != 3 * N_TONES or not all(math.isfinite(float(x)) for x in v):
                raise ParameterError(f"{name}: expected {3 * N_TONES} finite values, got {v!r}")


class HelideckTwoTone(Block):
    """Two-tone disturbance tau_s,i = sum_j A_ij sin(w_j t + phi_ij) (docs/seeds/helideck.md §11.4, ADE test)."""

    DESCRIPTION = "Two-tone disturbance tau_s,i(t) = sum_j A_ij sin(w_j t + phi_ij) on heave/roll/pitch"
    Params = HelideckTwoToneParams
    INPUTS = ()
    OUTPUTS = (Port("tau_s", "output", _FORCE, "two-tone disturbance [heave force (N, +down), roll moment "
                    "(N.m), pitch moment (N.m)]", 0.0, 3, ()),)
    STATE = ()

    def reset(self):
        self._A = np.asarray(self.p.amplitude, float).reshape(3, N_TONES)
        self._ph = np.asarray(self.p.phase, float).reshape(3, N_TONES)
        self._w = np.asarray(self.p.omega, float)

    def outputs(self, t, u):
        return (self._A * np.sin(self._w[None, :] * t + self._ph)).sum(axis=1)

    def advance(self, t, dt, u):
        pass
