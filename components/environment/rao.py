"""The MSS supply-vessel RAO tables in all six degrees of freedom, and its mean-drift QTFs.

The data are ``components/helideck/data/supply.mat`` (MSS ``HYDRO/vessels_shipx/supply``, MIT
licence, notice beside the file; see that folder's README), the one the helideck seed ships:

* ``vessel.motionRAO.amp{d}`` / ``.phase{d}``, d = surge, sway, heave, roll, pitch, yaw, indexed
  [frequency, heading, speed]: first-order motion per metre of wave amplitude (m/m, rad/m);
* ``vessel.driftfrc.amp{d}``, d = surge, sway, yaw: mean drift force per squared wave amplitude
  (N/m^2, N.m/m^2);
* ``vessel.motionRAO.w`` (36 frequencies, rad/s) and ``vessel.headings`` (36 relative wave
  directions 0, 10, ..., 350 deg; 0 = following sea, 90 deg = waves travelling to starboard,
  180 deg = head sea). Only the zero-speed column is used (dynamic positioning).

Interpolation: Re and Im (the drift value itself) linearly in frequency, clamped at the table's
ends, and linearly and periodically in heading (350 deg closes on 0 deg), as the helideck's
:func:`components.helideck.waves.rao_mss` does for heave, roll and pitch.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from components.helideck.waves import mss_rao_path

__all__ = ["supply_tables", "at_frequencies", "heading_interp"]


@lru_cache(maxsize=1)
def supply_tables(path: str | None = None):
    """(w (36,), headings (36,), motion (6, 36 w, 36 h) complex, w_drift (36,), drift (3, 36 w, 36 h) real)."""
    from scipy.io import loadmat

    v = loadmat(path or str(mss_rao_path()), squeeze_me=True, struct_as_record=False)["vessel"]
    w = np.asarray(v.motionRAO.w, dtype=float)
    head = np.asarray(v.headings, dtype=float)
    motion = np.stack([np.asarray(v.motionRAO.amp[d], float)[:, :, 0]
                       * np.exp(1j * np.asarray(v.motionRAO.phase[d], float)[:, :, 0]) for d in range(6)])
    drift = np.stack([np.asarray(v.driftfrc.amp[d], float)[:, :, 0] for d in range(3)])
    # the drift table has its own frequency axis (the same frequencies rounded to 4 decimals)
    wd = np.asarray(v.driftfrc.w, dtype=float)
    return w, head, motion, wd, drift


def at_frequencies(table, w_table, w):
    """``table`` (..., n_w, n_h) interpolated linearly at frequencies ``w`` (N,), clamped at the
    ends; returns (..., N, n_h + 1) with the 0-heading column repeated at 360 deg."""
    wc = np.clip(np.asarray(w, float), w_table[0], w_table[-1])
    i = np.clip(np.searchsorted(w_table, wc, side="right") - 1, 0, len(w_table) - 2)
    f = ((wc - w_table[i]) / (w_table[i + 1] - w_table[i]))[:, None]
    out = table[..., i, :] * (1.0 - f) + table[..., i + 1, :] * f
    return np.concatenate([out, out[..., :1]], axis=-1)


def heading_interp(table, beta, d_head: float):
    """Rows of ``table`` (..., N, n_h + 1) (uniform headings 0, d_head, ...) at the relative
    directions ``beta`` (N,) [rad], periodic; returns (..., N)."""
    b = np.mod(np.asarray(beta, float), 2.0 * math.pi) / d_head
    n_h = table.shape[-1] - 1
    j = np.minimum(b.astype(int), n_h - 1)
    f = b - j
    k = np.arange(b.size)
    return table[..., k, j] * (1.0 - f) + table[..., k, j + 1] * f
