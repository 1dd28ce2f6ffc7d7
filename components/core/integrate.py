"""Fixed-step integrators and SO(3) helpers used by the blocks' ``advance``.

Dynamics follow the python-control signature ``rhs(t, x, u, p) -> xdot``; the integrators never
mutate the caller's arrays.
"""
from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

Rhs = Callable[[float, np.ndarray, Any, Any], np.ndarray]


def rk4_step(rhs: Rhs, t: float, x: np.ndarray, u: Any, p: Any, h: float) -> np.ndarray:
    """One classical Runge-Kutta step of size ``h`` with ``u`` held; returns the new state."""
    k1 = rhs(t, x, u, p)
    k2 = rhs(t + 0.5 * h, x + (0.5 * h) * k1, u, p)
    k3 = rhs(t + 0.5 * h, x + (0.5 * h) * k2, u, p)
    k4 = rhs(t + h, x + h * k3, u, p)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def rk4(rhs: Rhs, t: float, x: np.ndarray, u: Any, p: Any, dt: float, n_sub: int = 1) -> np.ndarray:
    """Integrate over ``dt`` with ``n_sub`` equal RK4 sub-steps (sub-step times t + i*h)."""
    h = dt / n_sub
    for i in range(n_sub):
        x = rk4_step(rhs, t + i * h, x, u, p, h)
    return x


def euler(rhs: Rhs, t: float, x: np.ndarray, u: Any, p: Any, dt: float, n_sub: int = 1) -> np.ndarray:
    """Explicit Euler, kept for convergence-order tests and cheap filters."""
    h = dt / n_sub
    for i in range(n_sub):
        x = x + h * rhs(t + i * h, x, u, p)
    return x


def skew(v: np.ndarray) -> np.ndarray:
    """The 3x3 skew matrix v^x with v^x w = v x w."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def vee(S: np.ndarray) -> np.ndarray:
    """Inverse of :func:`skew` (takes the skew part of S)."""
    return 0.5 * np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]])


def so3_exp(w: np.ndarray) -> np.ndarray:
    """Rodrigues' formula: exp(w^x) for a rotation vector w (rad)."""
    th = math.sqrt(float(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]))
    K = skew(w)
    if th < 1e-8:
        # Taylor series to second order keeps the result orthonormal to ~1e-16 here.
        return np.eye(3) + K + 0.5 * (K @ K)
    a = math.sin(th) / th
    b = (1.0 - math.cos(th)) / (th * th)
    return np.eye(3) + a * K + b * (K @ K)


def reorthonormalize(R: np.ndarray) -> np.ndarray:
    """Nearest rotation matrix (polar decomposition via SVD)."""
    U, _, Vt = np.linalg.svd(R)
    Rn = U @ Vt
    if np.linalg.det(Rn) < 0:
        U[:, -1] = -U[:, -1]
        Rn = U @ Vt
    return Rn
