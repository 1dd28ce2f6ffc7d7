"""The coupling settings of ``[simulation]``: algebraic loops, step retry, input extrapolation.

    algebraic_loops     = "solve" | "refuse"        default "solve"
    loop_method         = "newton" | "fixed_point"  default "newton" (fixed point where Newton stalls)
    loop_tolerance      = 1e-10                      |r_i| <= tol * (1 + |x_i|) on every tear variable
    loop_max_iterations = 100                        per communication point
    loop_relaxation     = 1.0                        fixed point: x <- x + w (G(x) - x), 0 < w <= 1
    loop_jacobian       = "reuse" | "every_iteration"
                                                     default "reuse": Newton keeps its Jacobian across
                                                     iterations and communication points while it
                                                     converges fast (master/loopsolve.py)
    step_retry          = false                      a Discard-ed doStep is rolled back and retried
    min_step            = step / 1024                the smallest retried step
    extrapolation       = 0                          Jacobi: the default order (0, 1, 2) of every
                                                     connection; ``extrapolation`` on a connection
                                                     overrides it
    variable_step       = false                      an error-controlled communication step (master/varstep.py)
    step_error          = "doubling" | "residual"    default: doubling where every component can roll back
    step_tolerance      = 1e-4                       |e_i| <= tol * (1 + |y_i|) on every output, per step
    max_step            = 10 * step                  the largest communication step (min_step: the smallest)

Nothing here imports the rest of the master.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

COUPLING_KEYS = ("algebraic_loops", "loop_method", "loop_tolerance", "loop_max_iterations", "loop_relaxation",
                 "loop_jacobian", "step_retry", "min_step", "extrapolation", "variable_step", "step_error",
                 "step_tolerance", "max_step")
LOOP_MODES = ("solve", "refuse")
LOOP_METHODS = ("newton", "fixed_point")
LOOP_JACOBIANS = ("reuse", "every_iteration")
EXTRAPOLATION_ORDERS = (0, 1, 2)
STEP_ERRORS = ("doubling", "residual")


@dataclass
class Coupling:
    algebraic_loops: str = "solve"
    loop_method: str = "newton"
    loop_tolerance: float = 1e-10
    loop_max_iterations: int = 100
    loop_relaxation: float = 1.0
    loop_jacobian: str = "reuse"
    step_retry: bool = False
    min_step: float | None = None       # None: the base step / 1024
    extrapolation: int = 0
    variable_step: bool = False
    step_error: str | None = None       # None: doubling where every component can roll back, else residual
    step_tolerance: float = 1e-4
    max_step: float | None = None       # None: 10 * the base step
    base_step: float = 0.0              # the scenario's step, as parsed with these settings


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v))


def _flag(sim: dict, key: str, out: Coupling, problems: list[str]) -> None:
    """A true/false key of [simulation] (left at its default when absent)."""
    v = sim.get(key, False)
    if isinstance(v, bool):
        setattr(out, key, v)
    else:
        problems.append(f"[simulation].{key}: expected true or false, got {v!r}")


def _step(sim: dict, key: str, out: Coupling, problems: list[str]) -> None:
    """A step length of [simulation] in s, > 0 (left at its default when absent)."""
    if key in sim:
        v = sim[key]
        if _number(v) and float(v) > 0:
            setattr(out, key, float(v))
        else:
            problems.append(f"[simulation].{key}: expected a step > 0 s, got {v!r}")


def parse_coupling(sim: dict, problems: list[str], step: float | None = None) -> Coupling:
    """The COUPLING_KEYS of a [simulation] table (unknown keys are the caller's to report);
    ``step``: the base step, when valid, that min_step and max_step are checked against."""
    out = Coupling()
    w = "[simulation]"
    for key, allowed in (("algebraic_loops", LOOP_MODES), ("loop_method", LOOP_METHODS),
                         ("loop_jacobian", LOOP_JACOBIANS)):
        if key in sim:
            if sim[key] in allowed:
                setattr(out, key, sim[key])
            else:
                problems.append(f"{w}.{key}: expected one of {', '.join(map(repr, allowed))}, got {sim[key]!r}")
    v = sim.get("loop_tolerance", out.loop_tolerance)
    if _number(v) and 0 < float(v) < 1:
        out.loop_tolerance = float(v)
    else:
        problems.append(f"{w}.loop_tolerance: expected a number in (0, 1), got {v!r}")
    v = sim.get("loop_max_iterations", out.loop_max_iterations)
    if isinstance(v, int) and not isinstance(v, bool) and v >= 1:
        out.loop_max_iterations = v
    else:
        problems.append(f"{w}.loop_max_iterations: expected an integer >= 1, got {v!r}")
    v = sim.get("loop_relaxation", out.loop_relaxation)
    if _number(v) and 0 < float(v) <= 1:
        out.loop_relaxation = float(v)
    else:
        problems.append(f"{w}.loop_relaxation: expected a number in (0, 1], got {v!r}")
    _flag(sim, "step_retry", out, problems)
    _step(sim, "min_step", out, problems)
    out.extrapolation = extrapolation_order(sim, w, problems, 0)
    _variable_step(sim, out, problems, step)
    return out


def _variable_step(sim: dict, out: Coupling, problems: list[str], step: float | None) -> None:
    """``variable_step`` and its settings (master/varstep.py); min_step is parsed already."""
    w = "[simulation]"
    _flag(sim, "variable_step", out, problems)
    if "step_error" in sim:
        if sim["step_error"] in STEP_ERRORS:
            out.step_error = sim["step_error"]
        else:
            problems.append(f"{w}.step_error: expected one of {', '.join(map(repr, STEP_ERRORS))}, "
                            f"got {sim['step_error']!r}")
    v = sim.get("step_tolerance", out.step_tolerance)
    if _number(v) and 0 < float(v) < 1:
        out.step_tolerance = float(v)
    else:
        problems.append(f"{w}.step_tolerance: expected a number in (0, 1), got {v!r}")
    _step(sim, "max_step", out, problems)
    given = [k for k in ("step_error", "step_tolerance", "max_step") if k in sim]
    if given and not out.variable_step:
        problems.append(f"{w}.{given[0]}: applies to variable_step = true only (the step is fixed otherwise)")
    if not (out.variable_step and _number(step) and float(step) > 0):
        return
    out.base_step = float(step)
    lo, hi = out.min_step, out.max_step
    if lo is not None and lo > step:
        problems.append(f"{w}.min_step: expected at most the step ({step:g} s, the first communication step), "
                        f"got {lo:g} s")
    if hi is not None and hi < step:
        problems.append(f"{w}.max_step: expected at least the step ({step:g} s, the first communication step), "
                        f"got {hi:g} s")


def extrapolation_order(table: dict, where: str, problems: list[str], default: int) -> int:
    """``extrapolation`` of a table: 0, 1 or 2 (``default`` when absent)."""
    v = table.get("extrapolation", default)
    if isinstance(v, bool) or v not in EXTRAPOLATION_ORDERS:
        problems.append(f"{where}.extrapolation: expected 0, 1 or 2 (the order of the polynomial through the last "
                        f"communication points), got {v!r}")
        return default
    return int(v)
