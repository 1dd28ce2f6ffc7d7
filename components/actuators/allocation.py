"""Thrust allocation by a quadratic program (DAQP), with thrust limits and azimuth angles.

Up to ``N_SLOTS`` = 6 thrusters, each slot ``kind`` 0 (unused), 1 (fixed direction alpha_i: a
main propeller or a tunnel thruster, signed thrust f_i in [f_min_i, f_max_i]) or 2 (azimuth:
the extended-thrust formulation of Fossen 2021 (control allocation), with the force components (F_x, F_y) as two
variables and |F| <= f_max_i imposed by the inscribed regular ``n_poly``-gon

    F_x cos(theta_j) + F_y sin(theta_j) <= f_max cos(pi / n_poly),  theta_j = 2 pi j / n_poly

whose vertices lie on the circle, so a solution is always achievable). A thruster at (l_x, l_y)
pushing along alpha contributes [cos a, sin a, l_x sin a - l_y cos a] f to tau = B z.

Stage 1 (exact): min 1/2 sum w_i |f_i|^2  s.t.  B z = tau_c (equality rows) and the limits.
If DAQP reports it infeasible (tau_c beyond what the thrusters can give), stage 2:

    min 1/2 sum w_i |f_i|^2 + 1/2 q |s|^2   s.t.   B z - s = tau_c, the limits,

always feasible; ``feasible`` says which stage answered and ``tau`` = B z is what is delivered.
Both are solved cold (DAQP's working set reset), so the result depends on the data only.

Outputs per slot: f (signed for fixed thrusters, |F| for azimuths), alpha_c (alpha_i for fixed,
atan2(F_y, F_x) for azimuths; held at its last value while |F| < f_hold), n_c = sign(f)
sqrt(|f| / K_i) the shaft speed giving f with F = K n|n| (:mod:`components.actuators.thruster`).

| port | dir | size | unit | meaning |
|---|---|---|---|---|
| tau_c | in | 3 | N, N, N.m | commanded load [X, Y, N] |
| f | out | 6 | N | thrust per slot |
| alpha_c | out | 6 | rad | thrust direction per slot |
| n_c | out | 6 | rad/s | shaft speed command per slot |
| tau | out | 3 | N, N, N.m | allocated load B z |
| feasible | out | 1 | 1 | 1: tau = tau_c exactly (stage 1), 0: least-squares fallback (stage 2) |

Outputs depend on tau_c (and alpha_c on the held angles). State: ``alpha_held`` (6).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from components.core.block import Block, BlockError, ParameterError, Port, check_count, check_finite, param

N_SLOTS = 6
_INF = 1e30
_TAU = ("N", "N", "N.m")


def _col(alpha: float, lx: float, ly: float) -> np.ndarray:
    c, s = math.cos(alpha), math.sin(alpha)
    return np.array([c, s, lx * s - ly * c])


@dataclass(frozen=True)
class AllocationQpParams:
    kind: tuple = param((1.0, 1.0, 2.0, 2.0, 0.0, 0.0), "1", "per slot: 0 unused, 1 fixed direction, 2 azimuth")
    l_x: tuple = param((30.0, 25.0, -30.0, -30.0, 0.0, 0.0), "m", "per slot: position forward of the origin")
    l_y: tuple = param((0.0, 0.0, -5.0, 5.0, 0.0, 0.0), "m", "per slot: position to starboard of the origin")
    alpha: tuple = param((math.pi / 2, math.pi / 2, 0.0, 0.0, 0.0, 0.0), "rad",
                         "per slot: thrust direction of a fixed thruster (pi/2: tunnel); start angle of an azimuth")
    f_min: tuple = param((-1e5, -1e5, 0.0, 0.0, 0.0, 0.0), "N", "per slot: lowest thrust of a fixed thruster")
    f_max: tuple = param((1e5, 1e5, 3e5, 3e5, 0.0, 0.0), "N", "per slot: highest thrust (azimuth: |F| <= f_max)")
    K: tuple = param((1e3,) * N_SLOTS, "N.s2/rad2", "per slot: thrust coefficient K of F = K n|n| (for n_c)")
    weight: tuple = param((1.0,) * N_SLOTS, "1", "per slot: weight w_i > 0 of |f_i|^2 in the cost")
    slack_weight: float = param(1e6, "1", "weight q > 0 of the unmet load |s|^2 in the fallback (stage 2)")
    n_poly: int = param(16, "1", "sides of the polygon inscribed in an azimuth's thrust circle (>= 4)")
    f_hold: float = param(1.0, "N", "below this azimuth thrust the angle command is held")

    def __post_init__(self):
        for name in ("kind", "l_x", "l_y", "alpha", "f_min", "f_max", "K", "weight"):
            v = getattr(self, name)
            if len(v) != N_SLOTS:
                raise ParameterError(f"{name}: expected {N_SLOTS} values (one per slot), got {len(v)}")
            check_finite(name, v)
        if any(k not in (0.0, 1.0, 2.0) for k in self.kind):
            raise ParameterError(f"kind: expected 0 (unused), 1 (fixed) or 2 (azimuth) per slot, got {self.kind!r}")
        if not any(self.kind):
            raise ParameterError("kind: expected at least one thruster (a slot of kind 1 or 2), got none")
        for i, k in enumerate(self.kind):
            if k == 0:
                continue
            if not (self.K[i] > 0 and self.weight[i] > 0):
                raise ParameterError(f"K, weight: expected values > 0 for slot {i + 1}, got {self.K[i]!r}, "
                                     f"{self.weight[i]!r}")
            lo = 0.0 if k == 2 else self.f_min[i]
            if not lo < self.f_max[i] or (k == 2 and self.f_max[i] <= 0):
                raise ParameterError(f"f_min, f_max: expected f_min < f_max (azimuth: f_max > 0) for slot {i + 1}, "
                                     f"got {self.f_min[i]!r}, {self.f_max[i]!r}")
        if not (self.slack_weight > 0 and math.isfinite(self.slack_weight)):
            raise ParameterError(f"slack_weight: expected a finite weight > 0, got {self.slack_weight!r}")
        check_count("n_poly", self.n_poly, 4)
        if not (self.f_hold >= 0 and math.isfinite(self.f_hold)):
            raise ParameterError(f"f_hold: expected a finite thrust >= 0 N, got {self.f_hold!r}")


class AllocationProblem:
    """The QP's fixed data (built once from the parameters) and its two solves."""

    def __init__(self, p: AllocationQpParams):
        self.p = p
        cols: list[np.ndarray] = []
        w: list[float] = []
        lo: list[float] = []
        hi: list[float] = []
        self.slots: list[tuple[int, int, int]] = []   # (slot, kind, first variable)
        rows: list[tuple[int, float, float]] = []
        rhs: list[float] = []
        for i, k in enumerate(p.kind):
            if k == 1:
                self.slots.append((i, 1, len(cols)))
                cols.append(_col(p.alpha[i], p.l_x[i], p.l_y[i]))
                w.append(p.weight[i])
                lo.append(p.f_min[i])
                hi.append(p.f_max[i])
            elif k == 2:
                j0 = len(cols)
                self.slots.append((i, 2, j0))
                cols += [_col(0.0, p.l_x[i], p.l_y[i]), _col(0.5 * math.pi, p.l_x[i], p.l_y[i])]
                w += [p.weight[i]] * 2
                lo += [-p.f_max[i]] * 2
                hi += [p.f_max[i]] * 2
                th = 2.0 * math.pi * np.arange(p.n_poly) / p.n_poly
                for c, s in zip(np.cos(th), np.sin(th)):
                    rows.append((j0, c, s))
                    rhs.append(p.f_max[i] * math.cos(math.pi / p.n_poly))
        self.B = np.array(cols).T                     # (3, n)
        self.n = self.B.shape[1]
        self.W = np.array(w)
        self.lo, self.hi = np.array(lo), np.array(hi)
        self.G = np.zeros((len(rows), self.n))        # polygon rows G z <= g
        for r, (j0, c, s) in enumerate(rows):
            self.G[r, j0], self.G[r, j0 + 1] = c, s
        self.g = np.array(rhs)

    def solve(self, tau_c: np.ndarray) -> tuple[np.ndarray, bool]:
        """(z, exact): stage 1 if feasible, else the slack fallback (stage 2)."""
        import daqp

        n, m = self.n, self.G.shape[0]
        A = np.vstack([self.B, self.G]) if m else self.B
        bu = np.concatenate([self.hi, tau_c, self.g])
        bl = np.concatenate([self.lo, tau_c, np.full(m, -_INF)])
        sense = np.zeros(n + 3 + m, dtype=np.int32)
        sense[n:n + 3] = 5                             # equality rows
        x, _, flag, _ = daqp.solve(np.diag(self.W), np.zeros(n), np.ascontiguousarray(A), bu, bl, sense,
                                   primal_tol=1e-9)
        if flag >= 1:
            return np.asarray(x, float), True
        # stage 2: z' = [z, s], B z - s = tau_c
        P = np.diag(np.concatenate([self.W, np.full(3, self.p.slack_weight)]))
        A2 = np.hstack([self.B, -np.eye(3)])
        if m:
            A2 = np.vstack([A2, np.hstack([self.G, np.zeros((m, 3))])])
        bu = np.concatenate([self.hi, np.full(3, _INF), tau_c, self.g])
        bl = np.concatenate([self.lo, np.full(3, -_INF), tau_c, np.full(m, -_INF)])
        sense = np.zeros(n + 6 + m, dtype=np.int32)
        sense[n + 3:n + 6] = 5
        x, _, flag, _ = daqp.solve(P, np.zeros(n + 3), np.ascontiguousarray(A2), bu, bl, sense, primal_tol=1e-9)
        if flag < 1:
            raise BlockError(f"thrust allocation: DAQP found no solution of the fallback QP (exit flag {flag})")
        return np.asarray(x, float)[:n], False


class AllocationQp(Block):
    """Thrust allocation tau_c -> thrusts, angles and shaft speeds by DAQP (state: ``alpha_held``)."""

    DESCRIPTION = "Thrust allocation by QP (DAQP): fixed and azimuth thrusters with limits, exact when feasible"
    Params = AllocationQpParams
    INPUTS = (Port("tau_c", "input", _TAU, "commanded load in body axes [X, Y, N]", 0.0, 3),)
    OUTPUTS = (
        Port("f", "output", "N", "thrust per slot (signed for fixed thrusters, magnitude for azimuths)",
             0.0, N_SLOTS, ("tau_c",)),
        Port("alpha_c", "output", "rad", "thrust direction per slot (azimuth angle command)", 0.0, N_SLOTS, ("tau_c",)),
        Port("n_c", "output", "rad/s", "shaft speed command per slot, sign(f) sqrt(|f|/K)", 0.0, N_SLOTS, ("tau_c",)),
        Port("tau", "output", _TAU, "allocated load B z [X, Y, N]", 0.0, 3, ("tau_c",)),
        Port("feasible", "output", "1", "1: tau = tau_c exactly; 0: least-squares fallback", 0.0, 1, ("tau_c",)),
    )
    STATE = ("alpha_held",)

    def reset(self):
        self.problem = AllocationProblem(self.p)
        self.alpha_held = [float(a) for a in self.p.alpha]
        self._key = None

    def _solve(self, tau_c):
        key = (*(float(v) for v in tau_c), *self.alpha_held)    # the held angles: a restored state
        if key != self._key:
            z, exact = self.problem.solve(np.array(key[:3]))
            p = self.p
            f = np.zeros(N_SLOTS)
            alpha = np.array(self.alpha_held)
            for i, k, j in self.problem.slots:
                if k == 1:
                    f[i] = z[j]
                else:
                    f[i] = math.hypot(z[j], z[j + 1])
                    if f[i] >= p.f_hold:
                        alpha[i] = math.atan2(z[j + 1], z[j])
            n_c = np.sign(f) * np.sqrt(np.abs(f) / np.asarray(p.K, float))
            self._y = np.concatenate([f, alpha, n_c, self.problem.B @ z, [1.0 if exact else 0.0]])
            self._key = key
        return self._y

    def outputs(self, t, u):
        return self._solve(u).copy()

    def advance(self, t, dt, u):
        y = self._solve(u)
        self.alpha_held = [float(a) for a in y[N_SLOTS:2 * N_SLOTS]]
        self._key = None
