"""Native FMUs of the coupling-solver tests (issue 25), compiled with gcc as ``cfmu.build_c_fmu`` does.

    fmu = build_cosfb(tmp_path)          # y = cos(u) + b t, direct feedthrough from u (c/cosfb.c)
    fmu = build_cosfb3(tmp_path)         # the same as an FMI 3.0 FMU with fmi3GetDirectionalDerivative
    fmu = build_discard_lag(tmp_path)    # the C lag that Discards steps longer than h_max (c/discard_lag.c)
"""
from __future__ import annotations

import uuid
from pathlib import Path

from .cfmu import _md, build_c_fmu, lag_xml


def cosfb_xml(model_identifier: str = "cosfb", *, state: bool = True, directional: bool = False) -> str:
    xml = _md(
        model_identifier, "y = cos(u) + b t (native C, direct feedthrough)",
        '<Unit name="1/s"><BaseUnit s="-1"/></Unit>',
        """
    <ScalarVariable name="b" valueReference="0" description="slope of the time term" causality="parameter" variability="fixed"><Real start="0" unit="1/s"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="1" description="input" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="2" description="cos(u) + b t" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>""",
        """
    <Outputs><Unknown index="3" dependencies="2"/></Outputs>
    <InitialUnknowns><Unknown index="3" dependencies="2"/></InitialUnknowns>""")
    if directional:   # the C code always gives dy/du = -sin(u); the XML says whether an importer may ask
        xml = xml.replace('canGetAndSetFMUstate="true"', 'canGetAndSetFMUstate="true" providesDirectionalDerivative="true"')
    return xml if state else xml.replace('canGetAndSetFMUstate="true"', 'canGetAndSetFMUstate="false"')


def build_cosfb(out_dir: str | Path, model_identifier: str = "cosfb", *, directional: bool = False) -> Path:
    return build_c_fmu("cosfb", out_dir, model_identifier, cosfb_xml(model_identifier, directional=directional))


def cosfb3_xml(model_identifier: str = "cosfb3", *, directional: bool = True) -> str:
    """The FMI 3.0 model description of c/cosfb.c built with the FMI 3.0 shell (c/fmi3_cs.h)."""
    dd = ' providesDirectionalDerivatives="true"' if directional else ""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="{model_identifier}" instantiationToken="{{{uuid.uuid4()}}}"
  description="y = cos(u) + b t (native C, FMI 3.0, direct feedthrough)"
  generationTool="marine-fmu tests: C stand-in compiled with gcc" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="{model_identifier}" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUState="true" canSerializeFMUState="false"{dd}/>
  <UnitDefinitions><Unit name="1/s"><BaseUnit s="-1"/></Unit><Unit name="s"><BaseUnit s="1"/></Unit></UnitDefinitions>
  <ModelVariables>
    <Float64 name="b" valueReference="0" description="slope of the time term" causality="parameter" variability="fixed" start="0" unit="1/s"/>
    <Float64 name="u" valueReference="1" description="input" causality="input" variability="continuous" start="0"/>
    <Float64 name="y" valueReference="2" description="cos(u) + b t" causality="output" variability="continuous" initial="calculated"/>
    <Float64 name="time" valueReference="3" causality="independent" variability="continuous" unit="s"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2" dependencies="1"/>
    <InitialUnknown valueReference="2" dependencies="1"/>
  </ModelStructure>
</fmiModelDescription>
"""


def build_cosfb3(out_dir: str | Path, model_identifier: str = "cosfb3", *, directional: bool = True,
                 derivative_scale: float | None = None) -> Path:
    """c/cosfb.c as an FMI 3.0 co-simulation FMU; ``derivative_scale``: fmi3GetDirectionalDerivative
    gives that multiple of dy/du = -sin(u) (a deliberately wrong derivative where it is not 1)."""
    defines = {"FMI_SHELL": '"fmi3_cs.h"'}
    if derivative_scale is not None:
        defines["DERIVATIVE_SCALE"] = repr(float(derivative_scale))
    return build_c_fmu("cosfb", out_dir, model_identifier, cosfb3_xml(model_identifier, directional=directional),
                       fmi_version="3.0", defines=defines)


def build_discard_lag(out_dir: str | Path, model_identifier: str = "discard_lag", *, state: bool = True) -> Path:
    xml = lag_xml(model_identifier).replace(
        "First-order lag T*dy/dt = -y + K*u (native C stand-in)",
        "C lag that Discards steps longer than h_max starting in [t_lo, t_hi)").replace(
        "\n  </ModelVariables>",
        '\n    <ScalarVariable name="h_max" valueReference="5" causality="parameter" variability="fixed"><Real start="1e30" unit="s"/></ScalarVariable>'
        '\n    <ScalarVariable name="t_lo" valueReference="6" causality="parameter" variability="fixed"><Real start="0" unit="s"/></ScalarVariable>'
        '\n    <ScalarVariable name="t_hi" valueReference="7" causality="parameter" variability="fixed"><Real start="1e30" unit="s"/></ScalarVariable>'
        "\n  </ModelVariables>")
    if not state:
        xml = xml.replace('canGetAndSetFMUstate="true"', 'canGetAndSetFMUstate="false"')
    return build_c_fmu("discard_lag", out_dir, model_identifier, xml)


def build_integrator(out_dir: str | Path, model_identifier: str = "integrator") -> Path:
    """y = x, x' = u (state only; c/integrator.c)."""
    xml = _md(
        model_identifier, "Integrator y = x, dx/dt = u (native C, exact for a held input)", "",
        """
    <ScalarVariable name="x0" valueReference="0" description="initial value" causality="parameter" variability="fixed"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="1" description="input" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="2" description="x" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>""",
        """
    <Outputs><Unknown index="3" dependencies=""/></Outputs>
    <InitialUnknowns><Unknown index="3"/></InitialUnknowns>""").replace("<UnitDefinitions></UnitDefinitions>\n  ", "")
    return build_c_fmu("integrator", out_dir, model_identifier, xml)
