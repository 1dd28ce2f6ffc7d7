"""A test system in the Open Simulation Platform's format, built here from native C FMUs.

A three-axis "vessel body" (mass-damper, ``c/body3.c``) exported as an **FMI 1.0** co-simulation
FMU, and a proportional speed controller (``c/pgain3.c``) as an **FMI 2.0** one; each FMU has its
``<modelName>_OspModelDescription.xml`` beside it, grouping the vectors into typed groups (a
``Force`` and a ``LinearVelocity`` inside a ``LinearMechanicalPort``), and an
``OspSystemStructure.xml`` connects the two ports with one ``VariableGroupConnection``::

    ctrl (FMI 2.0, stepSize 2h)  --port: Force F[1..3] ------------------>  body (FMI 1.0, h)
                                 <--port: LinearVelocity v[1..3] --------

    from tests.exchange.osp_system import build_osp_system
    config = build_osp_system(tmp_path)          # tmp_path/OspSystemStructure.xml and the FMUs
"""
from __future__ import annotations

import uuid
from pathlib import Path

from .cfmu import build_c_fmu

BASE_STEP = 0.01
STOP = 2.0


def _sv1(name: str, vr: int, causality: str, unit: str, start: float | None, variability: str = "continuous") -> str:
    start_attr = f' start="{start!r}"' if start is not None else ""
    unit_attr = f' unit="{unit}"' if unit else ""
    return (f'\n    <ScalarVariable name="{name}" valueReference="{vr}" causality="{causality}" '
            f'variability="{variability}"><Real{start_attr}{unit_attr}/></ScalarVariable>')


def _md1(model_identifier: str, description: str, variables: str) -> str:
    """An FMI 1.0 co-simulation (stand-alone) modelDescription.xml."""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="1.0" modelName="{model_identifier}" modelIdentifier="{model_identifier}"
  guid="{{{uuid.uuid4()}}}" description="{description}"
  generationTool="marine-fmu tests: C stand-in compiled with gcc" numberOfContinuousStates="0"
  numberOfEventIndicators="0">
  <ModelVariables>{variables}
  </ModelVariables>
  <Implementation>
    <CoSimulation_StandAlone>
      <Capabilities canHandleVariableCommunicationStepSize="true" canHandleEvents="false"
        canRejectSteps="false" canInterpolateInputs="false" maxOutputDerivativeOrder="0"
        canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false"
        canNotUseMemoryManagementFunctions="true"/>
    </CoSimulation_StandAlone>
  </Implementation>
</fmiModelDescription>
"""


def body_xml_fmi1(model_identifier: str = "body") -> str:
    """FMI 1.0 modelDescription.xml of ``body3.c``: parameters m, d; inputs F[1..3]; outputs v[1..3]."""
    variables = (_sv1("m", 0, "internal", "kg", 100.0, "parameter") + _sv1("d", 1, "internal", "N.s/m", 20.0, "parameter")
                 + "".join(_sv1(f"F[{i + 1}]", 2 + i, "input", "N", 0.0) for i in range(3))
                 + "".join(_sv1(f"v[{i + 1}]", 5 + i, "output", "m/s", None) for i in range(3)))
    return _md1(model_identifier, "three-axis mass-damper (native C, FMI 1.0)", variables)


def lag_xml_fmi1(model_identifier: str = "lag_fmi1") -> str:
    """FMI 1.0 modelDescription.xml of the C lag (``lag.c``), the interface of our ``lag`` block."""
    variables = (_sv1("T", 0, "internal", "s", 1.0, "parameter") + _sv1("K", 1, "internal", "1", 1.0, "parameter")
                 + _sv1("x0", 2, "internal", "", 0.0, "parameter") + _sv1("u", 3, "input", "", 0.0)
                 + _sv1("y", 4, "output", "", None))
    return _md1(model_identifier, "first-order lag (native C, FMI 1.0)", variables)


def build_lag_fmi1(folder: str | Path, model_identifier: str = "lag_fmi1") -> Path:
    """The C lag as an FMI 1.0 co-simulation FMU ``folder/<model_identifier>.fmu``."""
    return build_c_fmu("lag", folder, model_identifier, lag_xml_fmi1(model_identifier), fmi_version="1.0",
                       defines={"FMI_SHELL": '"fmi1_cs.h"', "MODEL_IDENTIFIER": model_identifier})


def _sv2(name: str, vr: int, causality: str, unit: str, start: float | None, variability: str = "continuous") -> str:
    start_attr = f' start="{start!r}"' if start is not None else ""
    unit_attr = f' unit="{unit}"' if unit else ""
    initial = ' initial="calculated"' if causality == "output" else ""
    return (f'\n    <ScalarVariable name="{name}" valueReference="{vr}" causality="{causality}" '
            f'variability="{variability}"{initial}><Real{start_attr}{unit_attr}/></ScalarVariable>')


def ctrl_xml_fmi2(model_identifier: str = "ctrl") -> str:
    """FMI 2.0 modelDescription.xml of ``pgain3.c``: F[i] depends on v[i] (direct feedthrough)."""
    refs = (1.0, -0.5, 0.25)
    variables = (_sv2("K", 0, "parameter", "N.s/m", 50.0, "fixed")
                 + "".join(_sv2(f"v_ref[{i + 1}]", 1 + i, "parameter", "m/s", refs[i], "fixed") for i in range(3))
                 + "".join(_sv2(f"v[{i + 1}]", 4 + i, "input", "m/s", 0.0) for i in range(3))
                 + "".join(_sv2(f"F[{i + 1}]", 7 + i, "output", "N", None) for i in range(3)))
    outputs = "".join(f'<Unknown index="{8 + i}" dependencies="{5 + i}"/>' for i in range(3))
    initial = "".join(f'<Unknown index="{8 + i}"/>' for i in range(3))
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{model_identifier}" guid="{{{uuid.uuid4()}}}"
  description="three-axis proportional speed controller (native C, FMI 2.0)"
  generationTool="marine-fmu tests: C stand-in compiled with gcc" variableNamingConvention="structured"
  numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="{model_identifier}" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canNotUseMemoryManagementFunctions="true" needsExecutionTool="false"/>
  <UnitDefinitions>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="N.s/m"><BaseUnit kg="1" s="-1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
  </UnitDefinitions>
  <ModelVariables>{variables}
  </ModelVariables>
  <ModelStructure>
    <Outputs>{outputs}</Outputs>
    <InitialUnknowns>{initial}</InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def osp_md(port: str, force: tuple[str, str], velocity: tuple[str, str], force_type: str = "Force") -> str:
    """An OSP model description with one LinearMechanicalPort ``port`` of a Force group
    (name, variable base) and a LinearVelocity group (name, variable base), three variables each."""
    def group(tag: str, name: str, base: str, unit: str) -> str:
        vs = "".join(f'\n          <Variable ref="{base}[{i + 1}]" unit="{unit}"/>' for i in range(3))
        return f'\n        <{tag} name="{name}">{vs}\n        </{tag}>'
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<OspModelDescription xmlns="https://open-simulation-platform.com/OspModelDescription/1.0.0" version="1.0">
  <UnitDefinitions>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
  </UnitDefinitions>
  <VariableGroups>
    <LinearMechanicalPort name="{port}">{group(force_type, force[0], force[1], "N")}{group("LinearVelocity", velocity[0], velocity[1], "m/s")}
    </LinearMechanicalPort>
  </VariableGroups>
</OspModelDescription>
"""


def system_structure(body: str = "vessel body", ctrl: str = "speed ctrl", ctrl_step: float = 2 * BASE_STEP,
                     end: float | None = STOP) -> str:
    """OspSystemStructure.xml of the two simulators (names with spaces) and one port connection."""
    end_el = f"\n  <EndTime>{end!r}</EndTime>" if end is not None else ""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<OspSystemStructure xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure" version="0.1">
  <StartTime>0.0</StartTime>{end_el}
  <BaseStepSize>{BASE_STEP!r}</BaseStepSize>
  <Algorithm>fixedStep</Algorithm>
  <Simulators>
    <Simulator name="{body}" source="body.fmu" stepSize="{BASE_STEP!r}">
      <InitialValues>
        <InitialValue variable="m"><Real value="80.0"/></InitialValue>
      </InitialValues>
    </Simulator>
    <Simulator name="{ctrl}" source="ctrl.fmu" stepSize="{ctrl_step!r}">
      <InitialValues>
        <InitialValue variable="K"><Real value="40.0"/></InitialValue>
      </InitialValues>
    </Simulator>
  </Simulators>
  <Connections>
    <VariableGroupConnection>
      <VariableGroup simulator="{ctrl}" name="thruster port"/>
      <VariableGroup simulator="{body}" name="hull port"/>
    </VariableGroupConnection>
  </Connections>
</OspSystemStructure>
"""


def build_osp_system(folder: str | Path, **structure) -> Path:
    """Build the FMUs, their OSP model descriptions and OspSystemStructure.xml into ``folder``;
    returns the configuration's path. ``structure``: keyword arguments of :func:`system_structure`."""
    folder = Path(folder)
    build_c_fmu("body3", folder, "body", body_xml_fmi1("body"), fmi_version="1.0",
                defines={"FMI_SHELL": '"fmi1_cs.h"', "MODEL_IDENTIFIER": "body"})
    build_c_fmu("pgain3", folder, "ctrl", ctrl_xml_fmi2("ctrl"))
    (folder / "body_OspModelDescription.xml").write_text(osp_md("hull port", ("hull force", "F"), ("hull velocity", "v")))
    (folder / "ctrl_OspModelDescription.xml").write_text(osp_md("thruster port", ("thrust", "F"), ("measured velocity", "v")))
    config = folder / "OspSystemStructure.xml"
    config.write_text(system_structure(**structure))
    return config
