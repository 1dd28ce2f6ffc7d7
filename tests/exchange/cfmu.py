"""Build small native FMI 2.0 co-simulation FMUs from C with gcc (stand-ins for third-party FMUs).

A Modelica tool or Simulink Coder exports C compiled into ``binaries/<platform>/<id>.so``; these
FMUs play that part in the tests. The FMI headers are the ones FMPy ships (``fmpy/c-code``).

    from tests.exchange.cfmu import build_c_fmu, build_lag, build_saturation_1, lag_xml
    fmu = build_lag(tmp_path)                         # same interface as our `lag` block
    fmu = build_c_fmu("lag", tmp_path, "my_lag", lag_xml("my_lag"))

The C sources live in ``tests/exchange/c/``: ``fmi2_cs.h`` (the FMI 2.0 shell) and one file per
model. Compiling one takes well under a second.
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path

C_DIR = Path(__file__).resolve().parent / "c"

# Strict IEEE: no fused multiply-add contraction, so the C model rounds like the Python block.
CFLAGS = ["-O2", "-fPIC", "-shared", "-ffp-contract=off", "-fvisibility=default"]


class CFmuBuildError(RuntimeError):
    """gcc is missing or the C source did not compile (the message carries gcc's output)."""


def fmi_headers() -> Path:
    """The folder with FMPy's copy of the FMI 2/3 C headers (``fmi2Functions.h`` ...)."""
    import fmpy

    d = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (d / "fmi2Functions.h").is_file():
        raise CFmuBuildError(f"expected the FMI headers in {d}, got no fmi2Functions.h there")
    return d


def platform_folder() -> str:
    """FMI 2.0 platform folder name of this machine (binaries/<this>/)."""
    if sys.platform.startswith("linux"):
        return "linux64"
    if sys.platform == "darwin":
        return "darwin64"
    return "win64"


def _sources(source_dir_or_name: str | Path) -> tuple[list[Path], Path]:
    p = Path(source_dir_or_name)
    if not p.suffix and not p.is_absolute() and not p.exists():
        p = C_DIR / f"{p}.c"                                    # a model name from tests/exchange/c/
    if p.is_dir():
        files = sorted(p.glob("*.c"))
        if not files:
            raise CFmuBuildError(f"{p}: expected C sources (*.c), got none")
        return files, p
    if not p.is_file():
        raise CFmuBuildError(f"expected a C source or folder, got no file {p}")
    return [p], p.parent


def build_c_fmu(source_dir_or_name: str | Path, out_dir: str | Path, model_identifier: str,
                model_description_xml: str | Path, *, fmi_version: str = "2.0",
                platform: str | None = None, extra_files: dict[str, bytes] | None = None,
                defines: dict[str, str] | None = None) -> Path:
    """Compile C sources into ``out_dir/<model_identifier>.fmu`` and return its path.

    Parameters
    ----------
    source_dir_or_name : str or Path
        A model name of ``tests/exchange/c/`` (``"lag"``, ``"saturation_1"``), a ``.c`` file, or a
        folder whose ``*.c`` files are compiled together.
    out_dir : str or Path
        Where the ``.fmu`` is written (created if missing).
    model_identifier : str
        Name of the shared library inside the FMU (must match the XML's ``modelIdentifier``).
    model_description_xml : str or Path
        The ``modelDescription.xml`` text, or a path to such a file.
    fmi_version : {"1.0", "2.0", "3.0"}
        Decides the binaries folder layout (``linux64`` for 1.0 and 2.0, ``x86_64-linux`` for 3.0).
    platform : str, optional
        Override the binaries folder name (e.g. to make an FMU with no binary for this machine).
    extra_files : dict, optional
        Archive name -> bytes, added as they are (resources, or deliberately broken entries).
    defines : dict, optional
        C macros (``-DNAME=VALUE``): ``FMI_SHELL`` picks the FMI shell of a model file,
        ``MODEL_IDENTIFIER`` names an FMI 1.0 FMU's function prefix.
    """
    if shutil.which("gcc") is None:
        raise CFmuBuildError("expected gcc on PATH to compile a C FMU, got none")
    files, src_dir = _sources(source_dir_or_name)
    xml = model_description_xml
    if isinstance(xml, Path) or (isinstance(xml, str) and not xml.lstrip().startswith("<")):
        xml = Path(xml).read_text(encoding="utf-8")
    if f'modelIdentifier="{model_identifier}"' not in xml:
        raise CFmuBuildError(f"modelDescription.xml: expected modelIdentifier=\"{model_identifier}\", "
                             "got a different one (the library name must match it)")
    if platform is None:
        platform = "x86_64-linux" if fmi_version.startswith("3") else platform_folder()
    ext = ".so" if "linux" in platform else (".dylib" if "darwin" in platform else ".dll")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="cfmu-") as tmp:
        lib = Path(tmp) / f"{model_identifier}.so"
        macros = [f"-D{k}={v}" for k, v in (defines or {}).items()]
        cmd = ["gcc", *CFLAGS, *macros, f"-I{fmi_headers()}", f"-I{C_DIR}", f"-I{src_dir}",
               "-o", str(lib), *map(str, files), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise CFmuBuildError(f"gcc failed for {', '.join(f.name for f in files)}:\n{proc.stderr}")
        fmu = out_dir / f"{model_identifier}.fmu"
        with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", xml)
            z.write(lib, f"binaries/{platform}/{model_identifier}{ext}")
            for f in files:
                z.write(f, f"sources/{f.name}")
            for name, data in (extra_files or {}).items():
                z.writestr(name, data)
    return fmu


# -------------------------------------------------------------------------------------------
# modelDescription.xml of the two stand-ins (same names, value references and units as ours)
# -------------------------------------------------------------------------------------------
def _md(model_identifier: str, description: str, units: str, variables: str, structure: str) -> str:
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{model_identifier}" guid="{{{uuid.uuid4()}}}"
  description="{description}" generationTool="marine-fmu tests: C stand-in compiled with gcc"
  variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="{model_identifier}" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canNotUseMemoryManagementFunctions="true" needsExecutionTool="false"/>
  <UnitDefinitions>{units}</UnitDefinitions>
  <ModelVariables>{variables}
  </ModelVariables>
  <ModelStructure>{structure}
  </ModelStructure>
</fmiModelDescription>
"""


def lag_xml(model_identifier: str = "lag") -> str:
    """modelDescription.xml of the C lag (``lag.c``): parameters T [s], K [1], x0; input u; output y.

    The start values are those compiled into ``lag.c`` (``START``): like a real export, the XML
    and the binary must agree; change parameters through the importer, not here.
    """
    return _md(
        model_identifier, "First-order lag T*dy/dt = -y + K*u (native C stand-in)",
        '<Unit name="1"><BaseUnit/></Unit><Unit name="s"><BaseUnit s="1"/></Unit>',
        """
    <ScalarVariable name="T" valueReference="0" description="time constant T &gt; 0" causality="parameter" variability="fixed"><Real start="1" unit="s"/></ScalarVariable>
    <ScalarVariable name="K" valueReference="1" description="static gain K" causality="parameter" variability="fixed"><Real start="1" unit="1"/></ScalarVariable>
    <ScalarVariable name="x0" valueReference="2" description="initial output x(0)" causality="parameter" variability="fixed"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="3" description="input signal" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="4" description="lag output (state x)" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>""",
        """
    <Outputs><Unknown index="5" dependencies=""/></Outputs>
    <InitialUnknowns><Unknown index="5"/></InitialUnknowns>""")


def saturation_1_xml(model_identifier: str = "saturation_1") -> str:
    """modelDescription.xml of the C scalar saturation (``saturation_1.c``), interface of ``saturation_1``.

    Start values (limits +-1e30, i.e. none) are those compiled into ``saturation_1.c``.
    """
    return _md(
        model_identifier, "Scalar saturation y = clip(u, lower, upper), delta = y - u (native C stand-in)", "",
        """
    <ScalarVariable name="lower[1]" valueReference="0" description="lower limit" causality="parameter" variability="fixed"><Real start="-1e+30"/></ScalarVariable>
    <ScalarVariable name="upper[1]" valueReference="1" description="upper limit" causality="parameter" variability="fixed"><Real start="1e+30"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="2" description="signal to saturate" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="3" description="saturated signal clip(u, lower, upper)" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="delta" valueReference="4" description="saturation excess y - u" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>""",
        """
    <Outputs><Unknown index="4" dependencies="3"/><Unknown index="5" dependencies="3"/></Outputs>
    <InitialUnknowns><Unknown index="4"/><Unknown index="5"/></InitialUnknowns>""").replace(
        "<UnitDefinitions></UnitDefinitions>\n  ", "")


def pctrl_xml(model_identifier: str = "pctrl") -> str:
    """modelDescription.xml of the C P controller with a sine reference (``pctrl.c``): parameters
    kp, a, w [rad/s]; input y; output u = kp (a sin(w t) - y), which depends on y."""
    return _md(
        model_identifier, "P controller u = kp (a sin(w t) - y) (native C stand-in)",
        '<Unit name="1"><BaseUnit/></Unit><Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>',
        """
    <ScalarVariable name="kp" valueReference="0" description="proportional gain" causality="parameter" variability="fixed"><Real start="1" unit="1"/></ScalarVariable>
    <ScalarVariable name="a" valueReference="1" description="reference amplitude" causality="parameter" variability="fixed"><Real start="1" unit="1"/></ScalarVariable>
    <ScalarVariable name="w" valueReference="2" description="reference angular frequency" causality="parameter" variability="fixed"><Real start="1" unit="rad/s"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="3" description="measured output" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="4" description="control signal" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>""",
        """
    <Outputs><Unknown index="5" dependencies="4"/></Outputs>
    <InitialUnknowns><Unknown index="5"/></InitialUnknowns>""")


def build_lag(out_dir: str | Path, model_identifier: str = "lag_c") -> Path:
    """The C lag as ``out_dir/<model_identifier>.fmu`` (drop-in for ``fmu = "lag"``)."""
    return build_c_fmu("lag", out_dir, model_identifier, lag_xml(model_identifier))


def build_saturation_1(out_dir: str | Path, model_identifier: str = "saturation_1_c") -> Path:
    """The C scalar saturation as ``out_dir/<model_identifier>.fmu`` (drop-in for ``saturation_1``)."""
    return build_c_fmu("saturation_1", out_dir, model_identifier, saturation_1_xml(model_identifier))


def build_pctrl(out_dir: str | Path, model_identifier: str = "pctrl_c") -> Path:
    """The C P controller with a sine reference as ``out_dir/<model_identifier>.fmu``."""
    return build_c_fmu("pctrl", out_dir, model_identifier, pctrl_xml(model_identifier))


def build_init_mark(out_dir: str | Path, model_identifier: str = "init_mark_c") -> Path:
    """The C feedthrough ``init_mark.c`` as ``out_dir/<model_identifier>.fmu``: parameter mark;
    input u; output y = u after initialisation mode, u + mark in it (1000 unless set)."""
    return build_c_fmu("init_mark", out_dir, model_identifier, _md(
        model_identifier, "y = u, u + mark in initialisation mode (native C stand-in)", "",
        """
    <ScalarVariable name="mark" valueReference="0" description="offset of y in initialisation mode" causality="parameter" variability="fixed"><Real start="1000"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="1" description="input signal" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="2" description="u (+ mark in initialisation mode)" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>""",
        """
    <Outputs><Unknown index="3" dependencies="2"/></Outputs>
    <InitialUnknowns><Unknown index="3"/></InitialUnknowns>""").replace("<UnitDefinitions></UnitDefinitions>\n  ", ""))


#: The ``<LogCategories>`` of a chatty lag: the FMI standard's names, one a tool of its own adds
#: (described as one for errors) and ``logAll``, which must never be enabled to narrow the logging.
CHATTY_CATEGORIES = """
  <LogCategories>
    <Category name="logEvents" description="Log events"/>
    <Category name="logStatusWarning" description="Log messages with status fmi2Warning"/>
    <Category name="logStatusError" description="Log messages with status fmi2Error"/>
    <Category name="logStatusFatal" description="Log messages with status fmi2Fatal"/>
    <Category name="logSolverTrouble" description="Errors of the internal solver"/>
    <Category name="logAll" description="Log everything"/>
  </LogCategories>"""


def build_chatty_lag(out_dir: str | Path, model_identifier: str = "lag_chatty", *, categories: bool = True,
                     report_categories: bool = False) -> Path:
    """The C lag logging one OK message per doStep while logging is on (``LOG_EACH_STEP``),
    "doStep from t = <t> to t = <t + h>"; with ``categories`` its model description lists
    :data:`CHATTY_CATEGORIES`; with ``report_categories`` its fmi2SetDebugLogging logs, as a
    Warning, "fmi2SetDebugLogging(loggingOn = 1, <n> categories: a,b,...)"."""
    xml = lag_xml(model_identifier).replace("First-order lag T*dy/dt = -y + K*u (native C stand-in)",
                                            "First-order lag that logs every step (native C stand-in)")
    if categories:
        xml = xml.replace("\n  <ModelVariables>", CHATTY_CATEGORIES + "\n  <ModelVariables>")
    defines = {"LOG_EACH_STEP": "1"}
    if report_categories:
        defines["REPORT_CATEGORIES"] = "1"
    return build_c_fmu("lag", out_dir, model_identifier, xml, defines=defines)


def build_hanging_lag(out_dir: str | Path, model_identifier: str = "lag_hang") -> Path:
    """The C lag whose doStep never returns from ``t_hang`` on (``hang.c``; default t_hang = 1 s)."""
    xml = lag_xml(model_identifier).replace(
        "First-order lag T*dy/dt = -y + K*u (native C stand-in)",
        "First-order lag whose doStep hangs from t_hang on (native C stand-in)").replace(
        "\n  </ModelVariables>",
        '\n    <ScalarVariable name="t_hang" valueReference="5" description="time from which doStep hangs" '
        'causality="parameter" variability="fixed"><Real start="1" unit="s"/></ScalarVariable>\n  </ModelVariables>')
    return build_c_fmu("hang", out_dir, model_identifier, xml)

