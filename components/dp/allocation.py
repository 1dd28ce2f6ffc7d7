"""Thrust allocation by the Moore-Penrose pseudo-inverse for fixed propellers (Fossen 2021, Ch. 11.2.2).

Each propeller i gives the thrust K_i |n_i| n_i along a fixed direction; the generalised force is

    tau = T_cfg K u,   u_i = |n_i| n_i,   K = diag(K_i)

and the least-norm u of B = T_cfg K (full row rank) is

    u = B^+ tau,   B^+ = B^T (B B^T)^-1,     n_i = sign(u_i) sqrt(|u_i|)

so that B (|n| n) = tau exactly while no propeller saturates (the test's oracle). Limits are the
thrusters' (the vessel limits its shaft speeds); the allocation itself is unconstrained.

| block | tau (in) | n_c (out, feedthrough) | default data |
|---|---|---|---|
| pinv_allocation_3x6 | [X (N), Y (N), N (N.m)] | 6 shaft speeds (rpm) | the supply vessel's six thrusters |
| pinv_allocation_2x2 | [X (N), N (N.m)] | 2 shaft speeds (rad/s) | the Otter's two propellers |

No state.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from components.core.block import Block, ParameterError, Port, check_positive, param
from components.vessels.vessel import check_vector


def _check(p, n_dof: int, n_thr: int) -> None:
    check_vector("T_cfg", p.T_cfg, n_dof * n_thr)
    check_vector("K", p.K, n_thr)
    check_positive("K", p.K)
    b = np.reshape(p.T_cfg, (n_dof, n_thr)) @ np.diag(p.K)
    if np.linalg.matrix_rank(b) < n_dof:
        raise ParameterError(f"T_cfg: expected a configuration of full row rank {n_dof} (every DOF actuated), "
                             f"got rank {np.linalg.matrix_rank(b)}: {p.T_cfg!r}")


@dataclass(frozen=True)
class Allocation3x6Params:
    T_cfg: tuple = param((0.0, 0.0, 0.0, 0.0, 1.0, 1.0,
                          1.0, 1.0, 1.0, 1.0, 0.0, 0.0,
                          30.0, 22.0, -22.0, -30.0, -8.0, 8.0), "",
                         "thrust configuration matrix (3x6 row-major): rows X, Y (unit force) and N (arm, m)")
    K: tuple = param((3.2, 3.2, 3.2, 3.2, 31.2, 31.2), "N/rpm2", "thrust coefficients K_i")

    def __post_init__(self):
        _check(self, 3, 6)


@dataclass(frozen=True)
class Allocation2x2Params:
    T_cfg: tuple = param((1.0, 1.0, 0.395, -0.395), "",
                         "thrust configuration matrix (2x2 row-major): rows X (unit force) and N (arm, m)")
    K: tuple = param((0.01108, 0.01108), "N.s2/rad2", "thrust coefficients K_i")

    def __post_init__(self):
        _check(self, 2, 2)


class _PinvAllocation(Block):
    N_DOF: ClassVar[int] = 0
    N_THR: ClassVar[int] = 0
    STATE = ()

    def reset(self):
        b = np.reshape(self.p.T_cfg, (self.N_DOF, self.N_THR)) @ np.diag(self.p.K)
        self.B = b
        self.B_pinv = b.T @ np.linalg.inv(b @ b.T)

    def outputs(self, t, u):
        w = self.B_pinv @ np.asarray(u, dtype=float)
        return np.sign(w) * np.sqrt(np.abs(w))

    def advance(self, t, dt, u):
        pass


class PinvAllocation3x6(_PinvAllocation):
    """Pseudo-inverse allocation of [X, Y, N] to six fixed propellers (shaft speeds in rpm)."""

    DESCRIPTION = "Thrust allocation by the pseudo-inverse: tau = [X, Y, N] -> 6 shaft speeds (rpm)"
    Params = Allocation3x6Params
    N_DOF, N_THR = 3, 6
    INPUTS = (Port("tau", "input", ("N", "N", "N.m"), "commanded generalised force [X, Y, N] in body axes", 0.0, 3),)
    OUTPUTS = (Port("n_c", "output", "rpm", "commanded shaft speeds sign(u) sqrt|u|, u = B^+ tau", 0.0, 6, ("tau",)),)


class PinvAllocation2x2(_PinvAllocation):
    """Allocation of [X, N] to two fixed propellers (shaft speeds in rad/s)."""

    DESCRIPTION = "Thrust allocation by the (pseudo-)inverse: tau = [X, N] -> 2 shaft speeds (rad/s)"
    Params = Allocation2x2Params
    N_DOF, N_THR = 2, 2
    INPUTS = (Port("tau", "input", ("N", "N.m"), "commanded [surge force X, yaw moment N] in body axes", 0.0, 2),)
    OUTPUTS = (Port("n_c", "output", "rad/s", "commanded shaft speeds [left, right] sign(u) sqrt|u|", 0.0, 2, ("tau",)),)
