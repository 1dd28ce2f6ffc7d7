"""The Jacobian of the algebraic loops from the FMUs' directional derivatives, where they give them.

dG/dx of the loops' span (:mod:`~orchestration.master.loops`) by the chain rule, one column per
tear variable: the seed e_j is written where tear j is kept, flows through the span's sets as
the values do (an input's derivative is its source's), and through each loop member's outputs by
``fmi2GetDirectionalDerivative`` (unknowns: the outputs got, knowns: the inputs set with a
nonzero derivative). The FMUs hold the inputs of the last evaluation, which Newton makes at the
point where it asks for the Jacobian. A component outside the loops contributes nothing (its
outputs do not depend on the tear variables, or nothing of the loops depends on them).

It is used only where every loop member is an FMI 2.0 co-simulation FMU that declares
``providesDirectionalDerivative="true"`` and no connection inside the span is transformed;
otherwise the solver takes finite differences (:func:`~orchestration.master.loopsolve.fd_jacobian`).
"""
from __future__ import annotations

import ctypes
from typing import Any, Callable

import numpy as np

from orchestration.fmi.describe import CO_SIMULATION


def directional_jacobian(plan: Any, meta: list, layout: Any, adapters: list, comps: list, first_tick: bool
                         ) -> Callable[[np.ndarray, np.ndarray], np.ndarray] | None:
    """The Jacobian callable of the span whose operations are ``meta`` (PlanOps), or None."""
    members = {c for lp in plan.loops for c in lp.components}
    for c in members:
        a, cs = adapters[c], comps[c]
        if not (cs.itf.provides_directional_derivative and cs.itf.fmi_version == "2.0"
                and cs.interface == CO_SIMULATION and hasattr(a, "_f") and "fmi2GetDirectionalDerivative" in a._f):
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
    n = len(tear_pos)
    size = len(layout.ext)

    def jacobian(x: np.ndarray, r: np.ndarray) -> np.ndarray:
        jac = np.zeros((n, n))
        for j in range(n):
            d = np.zeros(size)
            d[tear_pos[j]] = 1.0
            din: dict[tuple[int, str], float] = {}
            for kind, c, names, where in steps:
                if kind == "set":
                    din.update(((c, nm), d[p]) for nm, p in zip(names, where))
                else:
                    known = [(nm, v) for (ci, nm), v in din.items() if ci == c and v != 0.0]
                    d[where] = _derivative(adapters[c], names, known) if known else 0.0
            jac[:, j] = d[tear_pos]
            jac[j, j] -= 1.0        # r = G(x) - x
        return jac
    return jacobian


def _derivative(a: Any, unknowns: list[str], known: list[tuple[str, float]]) -> np.ndarray:
    """d(unknowns) for the seed of the ``known`` inputs: fmi2GetDirectionalDerivative."""
    vr = a.vr
    vu = (ctypes.c_uint * len(unknowns))(*[vr[u] for u in unknowns])
    vk = (ctypes.c_uint * len(known))(*[vr[k] for k, _ in known])
    dv = (ctypes.c_double * len(known))(*[v for _, v in known])
    out = (ctypes.c_double * len(unknowns))()
    a.check(a._f["fmi2GetDirectionalDerivative"](a.c, vu, len(unknowns), vk, len(known), dv, out),
            "fmi2GetDirectionalDerivative", 0.0)
    return np.array(out[:])
