"""A catalogue of misbehaving FMUs (issue 24), built by the tests: what a user's bad day brings.

Native FMI 2.0 co-simulation FMUs from ``c/bad_cs.c`` (the C lag with one fault per build) and
model-exchange FMUs from ``c/bad_me.c``, compiled with gcc as ``cfmu.build_c_fmu`` does; a
PythonFMU FMU whose ``do_step`` loops for ever in Python.

    fmu = build_bad_cs(tmp_path, "segv_step")      # tmp_path/bad_segv_step.fmu, drop-in for `lag`
    fmu = build_bad_me(tmp_path, "storm")          # tmp_path/bad_me_storm.fmu (model exchange)
"""
from __future__ import annotations

import uuid
from pathlib import Path

from .cfmu import build_c_fmu, lag_xml

#: fault name -> what it does (``bad_cs.c``'s switches, from the first step at or after t_bad)
CS_FAULTS = {
    "segv_step": "fmi2DoStep writes through a null pointer (SIGSEGV)",
    "exit0_step": "fmi2DoStep calls exit(0)",
    "hang_step": "fmi2DoStep never returns",
    "slow_step": "fmi2DoStep takes 20 ms per step",
    "exit3_instantiate": "fmi2Instantiate calls exit(3)",
    "abort_free": "fmi2FreeInstance calls abort()",
}
ME_FAULTS = {
    "storm": "a state-event storm from t = 0.5 s",
    "nan_der": "the derivative der(x) is NaN from t_bad on",
    "nan_z": "the event indicator is NaN from t_bad on",
}


def build_bad_cs(out_dir: str | Path, fault: str) -> Path:
    """``out_dir/bad_<fault>.fmu``: the C lag's interface (T, K, x0, u, y) plus ``t_bad`` (start
    0.5 s, as compiled into ``bad_cs.c``; set it as a parameter)."""
    if fault not in CS_FAULTS:
        raise ValueError(f"fault: expected one of {', '.join(CS_FAULTS)}, got {fault!r}")
    mid = f"bad_{fault}"
    xml = lag_xml(mid).replace("First-order lag T*dy/dt = -y + K*u (native C stand-in)",
                               f"C lag that misbehaves: {CS_FAULTS[fault]}").replace(
        "\n  </ModelVariables>",
        '\n    <ScalarVariable name="t_bad" valueReference="5" description="time from which it misbehaves" '
        'causality="parameter" variability="fixed"><Real start="0.5" unit="s"/></ScalarVariable>'
        '\n  </ModelVariables>')
    return build_c_fmu("bad_cs", out_dir, mid, xml, defines={f"BAD_{fault.upper()}": "1"})


def _me_xml(mid: str, fault: str) -> str:
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{mid}" guid="{{{uuid.uuid4()}}}"
  description="model exchange that misbehaves: {ME_FAULTS[fault]}" generationTool="marine-fmu tests: C, gcc"
  variableNamingConvention="structured" numberOfEventIndicators="1">
  <ModelExchange modelIdentifier="{mid}" canNotUseMemoryManagementFunctions="true" needsExecutionTool="false"/>
  <UnitDefinitions><Unit name="s"><BaseUnit s="1"/></Unit></UnitDefinitions>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" description="the state" causality="output" variability="continuous" initial="exact"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="der(x)" valueReference="1" description="its derivative" causality="local" variability="continuous"><Real derivative="1"/></ScalarVariable>
    <ScalarVariable name="t_bad" valueReference="2" description="time from which it misbehaves" causality="parameter" variability="fixed"><Real start="0.5" unit="s"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1" dependencies=""/></Outputs>
    <Derivatives><Unknown index="2" dependencies=""/></Derivatives>
  </ModelStructure>
</fmiModelDescription>
"""


def build_bad_me(out_dir: str | Path, fault: str) -> Path:
    """``out_dir/bad_me_<fault>.fmu``: one state x (output), der(x), parameter t_bad."""
    if fault not in ME_FAULTS:
        raise ValueError(f"fault: expected one of {', '.join(ME_FAULTS)}, got {fault!r}")
    mid = f"bad_me_{fault}"
    return build_c_fmu("bad_me", out_dir, mid, _me_xml(mid, fault), defines={f"BAD_{fault.upper()}": "1"})


PY_HANG = '''
import sys
import time

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class {name}(Fmi2Slave):
    """y follows u; from t_hang on, do_step loops for ever in Python (a test's misbehaving block)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u, self.y, self.t_hang = 0.0, 0.0, 0.5
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(Real("t_hang", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))

    def do_step(self, current_time, step_size):
        if current_time >= self.t_hang:
            print(f"py_hang: do_step hangs from t = {{current_time:g}}", file=sys.stderr, flush=True)   # a test waits for it
        while current_time >= self.t_hang:
            sum(range(1000))       # busy, in Python: a bug's endless loop
        self.y = self.u
        return True
'''


def build_python_hang(out_dir: str | Path, name: str = "py_hang") -> Path:
    """``out_dir/<name>.fmu``: a PythonFMU FMU (u -> y) whose do_step never returns from t_hang on."""
    from pythonfmu.builder import FmuBuilder

    out_dir = Path(out_dir)
    src = out_dir / f"{name}_src" / f"{name}.py"
    src.parent.mkdir(parents=True, exist_ok=True)
    src.write_text(PY_HANG.format(name=name), encoding="utf-8")
    return Path(FmuBuilder.build_FMU(src, dest=out_dir))
