"""The dual mass oscillator split into two FMI 2.0 model-exchange FMUs (``c/dualmass.c``), as
OMSimulator's tests couple them, and its exact solution.

    mass1: m1 = 1 kg on a spring k1 = 10 N/m to the ground, x1(0) = 0.1 m, v1(0) = 0; input F
    mass2: m2 = 1 kg, x2(0) = v2(0) = 0, coupled to mass 1 by a spring k2 = 100 N/m and a damper
           d2 = 1 N s/m; inputs x1, v1, output F = k2 (x2 - x1) + d2 (v2 - v1) (the force on mass 1);
           input Fext, an external force on mass 2 (0 unless connected)
    mass1 with ``wall=True``: a wall at x1 = -0.05 m, which reverses v1 times 0.8 (a state event)
    mass2 with ``pulse=True``: a pulse train on mass 2 switched by time events, a force toggling
           between 0 and ``amplitude`` at t_first + k period (parameters; 0.3037 s, 0.7071 s, 0.5 N)
"""
from __future__ import annotations

import uuid
from pathlib import Path

import numpy as np

from .cfmu import build_c_fmu

M1, K1, M2, K2, D2, X1_0 = 1.0, 10.0, 1.0, 100.0, 1.0, 0.1
WALL_X, WALL_E = -0.05, 0.8
PULSE = (0.3037, 0.7071, 0.5)     # mass2 pulse=True: t_first, period, amplitude


def _var(name: str, vr: int, causality: str, variability: str, real: str, initial: str = "") -> str:
    init = f' initial="{initial}"' if initial else ""
    return (f'    <ScalarVariable name="{name}" valueReference="{vr}" causality="{causality}" '
            f'variability="{variability}"{init}><Real {real}/></ScalarVariable>\n')


def _xml(mid: str, variables: str, structure: str, nz: int = 0) -> str:
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{mid}" guid="{{{uuid.uuid4()}}}"
  description="one half of a dual mass oscillator" generationTool="marine-fmu tests: C, gcc"
  variableNamingConvention="structured" numberOfEventIndicators="{nz}">
  <ModelExchange modelIdentifier="{mid}" canNotUseMemoryManagementFunctions="true" needsExecutionTool="false"/>
  <ModelVariables>
{variables}  </ModelVariables>
  <ModelStructure>
{structure}  </ModelStructure>
</fmiModelDescription>
"""


def build_mass1(out_dir: str | Path, wall: bool = False) -> Path:
    v = (_var("x1", 0, "output", "continuous", f'start="{X1_0}"', "exact")
         + _var("v1", 1, "output", "continuous", 'start="0"', "exact")
         + _var("der(x1)", 2, "local", "continuous", 'derivative="1"')
         + _var("der(v1)", 3, "local", "continuous", 'derivative="2"')
         + _var("F", 4, "input", "continuous", 'start="0"')
         + _var("m1", 5, "parameter", "fixed", f'start="{M1}"')
         + _var("k1", 6, "parameter", "fixed", f'start="{K1}"'))
    s = ("    <Outputs><Unknown index=\"1\" dependencies=\"\"/><Unknown index=\"2\" dependencies=\"\"/></Outputs>\n"
         "    <Derivatives><Unknown index=\"3\" dependencies=\"2\"/><Unknown index=\"4\" dependencies=\"1 5\"/></Derivatives>\n"
         "    <InitialUnknowns><Unknown index=\"3\" dependencies=\"2\"/><Unknown index=\"4\" dependencies=\"1 5\"/>"
         "</InitialUnknowns>\n")
    mid = "mass1wall" if wall else "mass1"
    defines = {"MASS1": "1", "WALL": "1"} if wall else {"MASS1": "1"}
    return build_c_fmu("dualmass", out_dir, mid, _xml(mid, v, s, 1 if wall else 0), defines=defines)


def build_mass2(out_dir: str | Path, pulse: bool = False) -> Path:
    v = (_var("x2", 0, "local", "continuous", 'start="0"', "exact")
         + _var("v2", 1, "local", "continuous", 'start="0"', "exact")
         + _var("der(x2)", 2, "local", "continuous", 'derivative="1"')
         + _var("der(v2)", 3, "local", "continuous", 'derivative="2"')
         + _var("x1", 4, "input", "continuous", f'start="{X1_0}"')
         + _var("v1", 5, "input", "continuous", 'start="0"')
         + _var("F", 6, "output", "continuous", "")
         + _var("m2", 7, "parameter", "fixed", f'start="{M2}"')
         + _var("k2", 8, "parameter", "fixed", f'start="{K2}"')
         + _var("d2", 9, "parameter", "fixed", f'start="{D2}"')
         + _var("Fext", 10, "input", "continuous", 'start="0"'))
    if pulse:
        v += (_var("Fpulse", 11, "local", "discrete", "", "calculated")
              + _var("t_first", 12, "parameter", "fixed", f'start="{PULSE[0]}"')
              + _var("period", 13, "parameter", "fixed", f'start="{PULSE[1]}"')
              + _var("amplitude", 14, "parameter", "fixed", f'start="{PULSE[2]}"'))
    s = ("    <Outputs><Unknown index=\"7\" dependencies=\"1 2 5 6\"/></Outputs>\n"
         "    <Derivatives><Unknown index=\"3\" dependencies=\"2\"/><Unknown index=\"4\" dependencies=\"1 2 5 6 11\"/></Derivatives>\n"
         "    <InitialUnknowns><Unknown index=\"3\" dependencies=\"2\"/><Unknown index=\"4\" dependencies=\"1 2 5 6 11\"/>"
         "<Unknown index=\"7\" dependencies=\"1 2 5 6\"/></InitialUnknowns>\n")
    mid = "mass2pulse" if pulse else "mass2"
    defines = {"MASS2": "1", "PULSE": "1"} if pulse else {"MASS2": "1"}
    return build_c_fmu("dualmass", out_dir, mid, _xml(mid, v, s), defines=defines)


A = np.array([[0, 1, 0, 0],
              [-(K1 + K2) / M1, -D2 / M1, K2 / M1, D2 / M1],
              [0, 0, 0, 1],
              [K2 / M2, D2 / M2, -K2 / M2, -D2 / M2]])     # d/dt (x1, v1, x2, v2) = A (x1, v1, x2, v2)


def exact_x1(t: float, f_ext: float = 0.0) -> float:
    """x1(t) of the coupled linear system with a constant external force ``f_ext`` on mass 2, by
    the matrix exponential of the system augmented with the force (d f_ext / dt = 0)."""
    from scipy.linalg import expm

    aug = np.zeros((5, 5))
    aug[:4, :4], aug[3, 4] = A, 1.0 / M2
    return float((expm(aug * t) @ np.array([X1_0, 0.0, 0.0, 0.0, f_ext]))[0])


def wall_x1(t_end: float) -> tuple[float, list[float]]:
    """x1(t_end) and the times of the bounces on the wall, independently: each flight between two
    bounces by the matrix exponential, each bounce located by Brent's method on x1 - WALL_X (to
    1e-14 s) over a grid of 1 ms (the fastest mode's period is 0.44 s)."""
    from scipy.linalg import expm
    from scipy.optimize import brentq

    y, t, bounces, dt = np.array([X1_0, 0.0, 0.0, 0.0]), 0.0, [], 1e-3
    step = expm(A * dt)
    while t < t_end - 1e-15:
        h = min(dt, t_end - t)
        y_next = step @ y if h == dt else expm(A * h) @ y
        if y_next[0] < WALL_X <= y[0] + 1e-12 and y[0] > WALL_X:
            y0 = y
            tau = brentq(lambda s: (expm(A * s) @ y0)[0] - WALL_X, 0.0, h, xtol=1e-14)
            y = expm(A * tau) @ y0
            y[1] = -WALL_E * y[1]
            t = t + tau
            bounces.append(t)
            continue
        y, t = y_next, t + h
    return float(y[0]), bounces


def pulse_x1(t_end: float, t_first: float = PULSE[0], period: float = PULSE[1], amplitude: float = PULSE[2],
             f_ext: float = 0.0) -> float:
    """x1(t_end) with the pulse train on mass 2 (and a constant ``f_ext``), independently: the
    matrix exponential of the system augmented with the force over each interval between two
    switches."""
    from scipy.linalg import expm

    aug = np.zeros((5, 5))
    aug[:4, :4], aug[3, 4] = A, 1.0 / M2
    y, t, k = np.array([X1_0, 0.0, 0.0, 0.0]), 0.0, 0
    while t < t_end:
        t_next = min(t_end, t_first + k * period)
        f = f_ext + (amplitude if k % 2 else 0.0)
        y = (expm(aug * (t_next - t)) @ np.append(y, f))[:4]
        t, k = t_next, k + 1
    return float(y[0])
