"""The dual mass oscillator split into two FMI 2.0 model-exchange FMUs (``c/dualmass.c``), as
OMSimulator's tests couple them, and its exact solution.

    mass1: m1 = 1 kg on a spring k1 = 10 N/m to the ground, x1(0) = 0.1 m, v1(0) = 0; input F
    mass2: m2 = 1 kg, x2(0) = v2(0) = 0, coupled to mass 1 by a spring k2 = 100 N/m and a damper
           d2 = 1 N s/m; inputs x1, v1, output F = k2 (x2 - x1) + d2 (v2 - v1) (the force on mass 1)
"""
from __future__ import annotations

import uuid
from pathlib import Path

import numpy as np

from .cfmu import build_c_fmu

M1, K1, M2, K2, D2, X1_0 = 1.0, 10.0, 1.0, 100.0, 1.0, 0.1


def _var(name: str, vr: int, causality: str, variability: str, real: str, initial: str = "") -> str:
    init = f' initial="{initial}"' if initial else ""
    return (f'    <ScalarVariable name="{name}" valueReference="{vr}" causality="{causality}" '
            f'variability="{variability}"{init}><Real {real}/></ScalarVariable>\n')


def _xml(mid: str, variables: str, structure: str) -> str:
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{mid}" guid="{{{uuid.uuid4()}}}"
  description="one half of a dual mass oscillator" generationTool="marine-fmu tests: C, gcc"
  variableNamingConvention="structured" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="{mid}" canNotUseMemoryManagementFunctions="true" needsExecutionTool="false"/>
  <ModelVariables>
{variables}  </ModelVariables>
  <ModelStructure>
{structure}  </ModelStructure>
</fmiModelDescription>
"""


def build_mass1(out_dir: str | Path) -> Path:
    v = (_var("x1", 0, "output", "continuous", f'start="{X1_0}"', "exact")
         + _var("v1", 1, "output", "continuous", 'start="0"', "exact")
         + _var("der(x1)", 2, "local", "continuous", 'derivative="1"')
         + _var("der(v1)", 3, "local", "continuous", 'derivative="2"')
         + _var("F", 4, "input", "continuous", 'start="0"')
         + _var("m1", 5, "parameter", "fixed", f'start="{M1}"')
         + _var("k1", 6, "parameter", "fixed", f'start="{K1}"'))
    s = ("    <Outputs><Unknown index=\"1\" dependencies=\"\"/><Unknown index=\"2\" dependencies=\"\"/></Outputs>\n"
         "    <Derivatives><Unknown index=\"3\" dependencies=\"2\"/><Unknown index=\"4\" dependencies=\"1 5\"/></Derivatives>\n"
         "    <InitialUnknowns/>\n")
    return build_c_fmu("dualmass", out_dir, "mass1", _xml("mass1", v, s), defines={"MASS1": "1"})


def build_mass2(out_dir: str | Path) -> Path:
    v = (_var("x2", 0, "local", "continuous", 'start="0"', "exact")
         + _var("v2", 1, "local", "continuous", 'start="0"', "exact")
         + _var("der(x2)", 2, "local", "continuous", 'derivative="1"')
         + _var("der(v2)", 3, "local", "continuous", 'derivative="2"')
         + _var("x1", 4, "input", "continuous", f'start="{X1_0}"')
         + _var("v1", 5, "input", "continuous", 'start="0"')
         + _var("F", 6, "output", "continuous", "")
         + _var("m2", 7, "parameter", "fixed", f'start="{M2}"')
         + _var("k2", 8, "parameter", "fixed", f'start="{K2}"')
         + _var("d2", 9, "parameter", "fixed", f'start="{D2}"'))
    s = ("    <Outputs><Unknown index=\"7\" dependencies=\"1 2 5 6\"/></Outputs>\n"
         "    <Derivatives><Unknown index=\"3\" dependencies=\"2\"/><Unknown index=\"4\" dependencies=\"1 2 5 6\"/></Derivatives>\n"
         "    <InitialUnknowns><Unknown index=\"7\" dependencies=\"1 2 5 6\"/></InitialUnknowns>\n")
    return build_c_fmu("dualmass", out_dir, "mass2", _xml("mass2", v, s), defines={"MASS2": "1"})


def exact_x1(t: float) -> float:
    """x1(t) of the coupled linear system, by the matrix exponential (state x1, v1, x2, v2)."""
    from scipy.linalg import expm

    a = np.array([[0, 1, 0, 0],
                  [-(K1 + K2) / M1, -D2 / M1, K2 / M1, D2 / M1],
                  [0, 0, 0, 1],
                  [K2 / M2, D2 / M2, -K2 / M2, -D2 / M2]])
    return float((expm(a * t) @ np.array([X1_0, 0.0, 0.0, 0.0]))[0])
