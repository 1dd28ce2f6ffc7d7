"""The Jacobian of the algebraic loops from the FMUs' directional derivatives, where they give them.

dG/dx of the loops' span (:mod:`~orchestration.master.loops`) by the chain rule, one column per
tear variable: the seed e_j is written where tear j is kept, flows through the span's sets as
the values do (an input's derivative is its source's), and through each loop member's outputs by
its directional derivative (unknowns: the outputs got, knowns: the inputs set with a nonzero
derivative): ``fmi2GetDirectionalDerivative(c, unknowns, nUnknowns, knowns, nKnowns, dvKnown,
dvUnknown)`` for an FMI 2.0 member, ``fmi3GetDirectionalDerivative(instance, unknowns, nUnknowns,
knowns, nKnowns, seed, nSeed, sensitivity, nSensitivity)`` for an FMI 3.0 one (scalars: nSeed =
nKnowns, nSensitivity = nUnknowns). The FMUs hold the inputs of the last evaluation, which
Newton makes at the point where it asks for the Jacobian. A component outside the loops
contributes nothing (its outputs do not depend on the tear variables, or nothing of the loops
depends on them).

It is used only where every loop member is an FMI 2.0 or 3.0 co-simulation FMU that declares
``providesDirectionalDerivative="true"`` (FMI 2.0) or ``providesDirectionalDerivatives="true"``
(FMI 3.0), whose loop variables are scalar Float64 (Real) ones, and no connection inside the span
is transformed; otherwise the solver takes finite differences
(:func:`~orchestration.master.loopsolve.fd_jacobian`). Model-exchange members never get here:
a loop through one is refused (:func:`~orchestration.master.loops.coupling_schedule`). Newton
converges on the residual, not on the derivative: a wrong derivative slows it down but cannot
give a wrong answer; where Newton fails with it, the derivatives are compared with finite
differences and, if they disagree, finite differences take over for the rest of the run
(:mod:`~orchestration.master.loopexec`, said on stderr and in run.json).
"""
from __future__ import annotations

import ctypes
from typing import Any

import numpy as np

from orchestration.fmi.describe import CO_SIMULATION

VERSIONS = ("2.0", "3.0")


def directional_versions(comps: list, members: set[int], names: dict[int, list[str]] | None = None) -> str:
    """The members' FMI versions ("FMI 2.0", "FMI 3.0" or "FMI 2.0 and 3.0") where every one of
    them gives directional derivatives (and the ``names`` of each, if given, are scalar Float64
    variables), else the empty string."""
    seen = set()
    for c in members:
        cs = comps[c]
        itf = cs.itf
        if not (itf.provides_directional_derivative and itf.fmi_version in VERSIONS and cs.interface == CO_SIMULATION):
            return ""
        for n in (names or {}).get(c, ()):
            v = itf.variables.get(n)
            if v is None or v.machine_type != "Float64" or v.array or v.parent:
                return ""
        seen.add(itf.fmi_version)
    return "FMI " + " and ".join(sorted(seen)) if seen else ""


class DirectionalJacobian:
    """``jacobian(x, r) -> dr/dx`` (r = G(x) - x) of one span; ``label`` says which FMI versions
    gave it, ``t`` is the time its calls report where an FMU fails."""

    def __init__(self, steps: list[tuple], tear_pos: np.ndarray, size: int, adapters: list, label: str) -> None:
        self.steps, self.tear_pos, self.size, self.adapters = steps, tear_pos, size, adapters
        self.label = label
        self.t = 0.0

    def __call__(self, x: np.ndarray, r: np.ndarray) -> np.ndarray:
        n = len(self.tear_pos)
        jac = np.zeros((n, n))
        for j in range(n):
            d = np.zeros(self.size)
            d[self.tear_pos[j]] = 1.0
            din: dict[tuple[int, str], float] = {}
            for kind, c, names, where in self.steps:
                if kind == "set":
                    din.update(((c, nm), d[p]) for nm, p in zip(names, where))
                else:
                    known = [(nm, v) for (ci, nm), v in din.items() if ci == c and v != 0.0]
                    d[where] = self._derivative(self.adapters[c], names, known) if known else 0.0
            jac[:, j] = d[self.tear_pos]
            jac[j, j] -= 1.0        # r = G(x) - x
        return jac

    def _derivative(self, a: Any, unknowns: list[str], known: list[tuple[str, float]]) -> np.ndarray:
        """d(unknowns) for the seed of the ``known`` inputs, by the member's FMI version's call."""
        vr, nu, nk = a.vr, len(unknowns), len(known)
        out = (ctypes.c_double * nu)()
        vk_values = [vr[k] for k, _ in known]
        seed = (ctypes.c_double * nk)(*[v for _, v in known])
        if getattr(a, "fmi3", False):
            vu3 = (ctypes.c_uint32 * nu)(*[vr[u] for u in unknowns])
            vk3 = (ctypes.c_uint32 * nk)(*vk_values)
            a.check(a._f["fmi3GetDirectionalDerivative"](a.c, vu3, nu, vk3, nk, seed, nk, out, nu),
                    "fmi3GetDirectionalDerivative", self.t)
        else:
            vu = (ctypes.c_uint * nu)(*[vr[u] for u in unknowns])
            vk = (ctypes.c_uint * nk)(*vk_values)
            a.check(a._f["fmi2GetDirectionalDerivative"](a.c, vu, nu, vk, nk, seed, out),
                    "fmi2GetDirectionalDerivative", self.t)
        return np.array(out[:])


def directional_jacobian(plan: Any, meta: list, layout: Any, adapters: list, comps: list, first_tick: bool
                         ) -> DirectionalJacobian | None:
    """The Jacobian callable of the span whose operations are ``meta`` (PlanOps), or None."""
    members = {c for lp in plan.loops for c in lp.components}
    used: dict[int, list[str]] = {}
    for op in meta:
        if op.comp in members:
            used.setdefault(op.comp, []).extend(op.names)
    label = directional_versions(comps, members, used)
    if not label:
        return None
    for c in members:
        a = adapters[c]
        fn = "fmi3GetDirectionalDerivative" if getattr(a, "fmi3", False) else "fmi2GetDirectionalDerivative"
        if not (hasattr(a, "_f") and fn in a._f):
            return None
    steps: list[tuple] = []
    for op in meta:
        if op.comp not in members:
            continue
        if op.kind == "set":
            if any(comps[op.comp].inputs[n].transform is not None for n in op.names):
                return None
            steps.append(("set", op.comp, op.names, layout.sources(op.comp, op.names, first_tick)))
        else:
            steps.append(("get", op.comp, op.names, np.array([layout.pos[(op.comp, n)] for n in op.names])))
    tear_pos = np.array([layout.pos[t] for t in plan.tears], dtype=np.intp)
    return DirectionalJacobian(steps, tear_pos, len(layout.ext), adapters, label)
