"""FMI 3 arrays and structural parameters in a slot (issue 12): StateSpace and Roberts.

The Reference FMUs' StateSpace has array inputs, outputs and parameters sized by the structural
parameters m, n, r; Roberts has a Boolean structural parameter. Each runs alone and wired to our
blocks, through co-simulation (equal to ``fmpy.simulate_fmu`` on the same FMU at the same step)
and model exchange (within the solver tolerance).

StateSpace v0.0.41 cannot take other sizes: its ``setUInt64`` reads the value before checking
``nValues``, then asks for one value more than it was given, so every structural parameter set is
refused with "Expected nValues >= 2 but was 1" (see docs/fmi-notes.md). The sizes are tested on
the same FMU rebuilt from the C sources it carries with that one check moved (``fixed_state_space``).
"""
from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from orchestration import run_scenario
from orchestration.errors import ScenarioError
from orchestration.fmi.arrays import ArrayBatchError, batch_vrs, sized
from orchestration.fmi.describe import read_fmu
from orchestration.master.api import check_scenario

from tests.core.helpers import scenario, write

from .test_model_exchange import GLOBAL_ERROR_PER_TOLERANCE, TOLERANCE

fmpy = pytest.importorskip("fmpy")
pytestmark = pytest.mark.fmu

REFMUS = Path(__file__).resolve().parents[1] / "data" / "refmus" / "fmi3"
# A step a double holds exactly: FMPy steps by differences of (k + 1) h - k h, the master by h, and
# an FMU with a fixed internal step (Roberts: 1 ms) may take one internal step more or less when
# the two differ in the last bit.
STOP, H = 1.0, 0.125


def copy(tmp_path: Path, model: str) -> str:
    shutil.copy(REFMUS / f"{model}.fmu", tmp_path / f"{model}.fmu")
    return f"{model}.fmu"


def problems(path: Path, **kw) -> list[str]:
    with pytest.raises(ScenarioError) as ei:
        check_scenario(path, **kw)
    return ei.value.problems


def columns(res, prefix: str, n: int) -> np.ndarray:
    return np.column_stack([res.signal(f"{prefix}[{i}]") for i in range(1, n + 1)])


def reference(path: Path, fmi_type: str, names: list[str], **kw) -> np.ndarray:
    """FMPy's own run of the FMU (arrays come back as one column of shape (rows, size))."""
    extra = {"relative_tolerance": TOLERANCE, "record_events": False} if fmi_type == "ModelExchange" else {}
    r = fmpy.simulate_fmu(str(path), fmi_type=fmi_type, stop_time=STOP, output_interval=H, output=names,
                          **extra, **kw)
    return np.column_stack([np.asarray(r[n], dtype=float).reshape(len(r), -1) for n in names])


# -- the interface ---------------------------------------------------------------------------------
def test_state_space_is_sized_by_its_structural_parameters():
    itf, bad = sized(read_fmu(REFMUS / "StateSpace.fmu"))
    assert bad == [] and itf.problems() == []
    assert itf.arrays["A"] == ["A[1,1]", "A[1,2]", "A[1,3]", "A[2,1]", "A[2,2]", "A[2,3]", "A[3,1]", "A[3,2]", "A[3,3]"]
    assert [itf.variables[n].start for n in itf.arrays["u"]] == [1.0, 2.0, 3.0]
    assert itf.variables["y[2]"].vr == 10 and itf.variables["y[2]"].elem == 1
    assert itf.output_deps["y[1]"] is None   # the FMU declares no dependencies: every input
    small, bad = sized(read_fmu(REFMUS / "StateSpace.fmu"), {"n": 2, "m": 1})
    assert bad == [] and small.variables["B[2,1]"].shape == (2, 1) and "x0[3]" not in small.variables
    assert small.variables["u[1]"].start is None   # its 3 start values do not fit the size 1
    assert itf.port_names("input") == ["u"] and itf.port_names("structuralParameter") == ["m", "n", "r"]


def test_a_batch_holds_whole_arrays_in_order():
    itf, _ = sized(read_fmu(REFMUS / "StateSpace.fmu"))
    assert batch_vrs(itf, ["y[1]", "y[2]", "y[3]"]) == [10]
    with pytest.raises(ArrayBatchError, match=r"a batch holds part of array 'y'"):
        batch_vrs(itf, ["y[1]", "y[3]"])


# -- check -------------------------------------------------------------------------------------------
def test_state_space_alone_passes_check_with_its_input_noted(tmp_path):
    st = check_scenario(write(tmp_path, scenario({"ss": copy(tmp_path, "StateSpace")}, stop=STOP, step=H)))
    assert "ss: inputs of StateSpace.fmu not connected, they keep their start value: u[1] = 1, u[2] = 2, u[3] = 3" \
        in st.notes
    assert st.column_names() == ["ss.y[1]", "ss.y[2]", "ss.y[3]"]


def test_wrong_shapes_and_indices_are_refused_naming_what_is_there(tmp_path, fmus_built):
    ss = copy(tmp_path, "StateSpace")
    p = write(tmp_path, scenario({"ss": {"fmu": ss, "parameters": {"A": [[1.0, 0.0], [0.0, 1.0]], "x0": [0.0, 0.0, 0.0],
                                                                      "D": [1.0, 0.0, 0.0], "m": 6},
                                         "inputs": {"u": [[1.0, 2.0, 3.0]]}},
                                  "g": "gain"},
                                 [("ss.y[4]", "g.u"), ("ss.y[1,1]", "ss.u[1]")], stop=STOP, step=H))
    got = problems(p)
    assert "[components.ss.parameters]: m is UInt64, got 6; expected a value in its declared [min, max] = [0, 5]" in got
    assert ("[components.ss.parameters]: ss.A expected shape (3, 3) (n, n) (nested lists, one per row), got (2, 2)"
            in got)
    assert ("[components.ss.parameters]: ss.D expected shape (3, 3) (r, m) (nested lists, one per row), got (3,)"
            in got)
    assert "[components.ss.inputs]: ss.u expected shape (3,) (m), got (1, 3)" in got
    assert ("connection ss.y[4] -> g.u: ss.y[4] is out of range: y has shape (3,) (r), elements y[1] .. y[3] "
            "(indices start at 1)") in got
    assert ("connection ss.y[1,1] -> ss.u[1]: ss.y has 1 dimension, shape (3,) (r): expected y[i], got y[1,1]"
            in got)
    assert not any(q.startswith("ss: input") for q in got), got   # the refused input is not also called unconnected


def test_sizes_follow_the_structural_parameters_the_scenario_sets(tmp_path):
    ss = copy(tmp_path, "StateSpace")
    p = write(tmp_path, scenario({"ss": {"fmu": ss, "parameters": {"n": 2, "A": [[1.0, 0.0, 0.0]] * 3}}}, stop=STOP, step=H))
    assert "[components.ss.parameters]: ss.A expected shape (2, 2) (n, n) (nested lists, one per row), got (3, 3)" \
        in problems(p)
    st = check_scenario(p, overrides={"ss.n": 2, "ss.A": [[0.0, 1.0], [-1.0, 0.0]]})
    assert [(v.name, x) for v, x in st.components[0].params][:2] == [("n", 2), ("A[1,1]", 0.0)]


def test_one_element_of_an_array_parameter_is_set_with_the_others_at_start(tmp_path):
    from orchestration.cli import _parse_value

    p = write(tmp_path, scenario({"ss": copy(tmp_path, "StateSpace")}, stop=STOP, step=H))
    st = check_scenario(p, overrides={"ss.A[2, 3]": _parse_value("5")})
    a = {v.name: x for v, x in st.components[0].params}
    assert len(a) == 9 and a["A[2,3]"] == 5 and a["A[2,2]"] == 1.0 and a["A[1,2]"] == 0.0
    assert problems(p, overrides={"ss.A[4,1]": 1.0}) == [
        "[components.ss.parameters]: ss: A[4,1] is out of range: A has shape (3, 3) (n, n), elements A[1,1] .. A[3,3] "
        "(indices start at 1)"]


def test_arrays_of_equal_size_but_different_shape_are_not_connected(tmp_path):
    from .test_check_refuses import fake_fmu

    v = ('<Float64 name="Y" valueReference="1" causality="output"><Dimension start="2"/><Dimension start="2"/></Float64>'
         '<Float64 name="u" valueReference="2" causality="input" start="0"><Dimension start="4"/></Float64>')
    xml = ('<?xml version="1.0"?><fmiModelDescription fmiVersion="3.0" modelName="m" instantiationToken="{1}">'
           '<CoSimulation modelIdentifier="m"/><ModelVariables>' + v + '</ModelVariables><ModelStructure>'
           '<Output valueReference="1" dependencies=""/></ModelStructure></fmiModelDescription>')
    fake_fmu(tmp_path / "arr.fmu", xml, libs=("binaries/x86_64-linux/m.so",))
    p = write(tmp_path, scenario({"a": "arr.fmu", "b": "arr.fmu"}, [("a.Y", "b.u")], stop=STOP, step=H))
    assert problems(p) == ["connection a.Y -> b.u: shapes differ (Y (2, 2) -> u (4,))"]
    ok = write(tmp_path, scenario({"a": "arr.fmu", "b": "arr.fmu"}, [("a.Y[2,1]", "b.u[3]")], stop=STOP, step=H))
    b = check_scenario(ok).components[1]
    # u is set whole: its other elements at their start value
    assert sorted(b.inputs) == ["u[1]", "u[2]", "u[3]", "u[4]"] and b.inputs["u[1]"].kind == "fixed"


# -- co-simulation and model exchange, alone: equal to FMPy on the same FMU -----------------------
A3 = [[-1.0, 0.5, 0.0], [0.0, -2.0, 1.0], [0.0, 0.0, -0.5]]


@pytest.mark.parametrize("interface", ["co-simulation", "model-exchange"])
def test_state_space_alone_equals_fmpy(tmp_path, interface, loop):
    ss = copy(tmp_path, "StateSpace")
    comp = {"fmu": ss, "interface": interface, "parameters": {"A": A3}, "inputs": {"u": [1.0, -1.0, 0.5]}}
    if interface == "model-exchange":
        comp["tolerance"] = TOLERANCE
    res = run_scenario(write(tmp_path, scenario({"ss": comp}, stop=STOP, step=H)))
    assert res.ok, res.error
    assert res.columns == ["time", "ss.y[1]", "ss.y[2]", "ss.y[3]"]
    fmi_type = "CoSimulation" if interface == "co-simulation" else "ModelExchange"
    ref = reference(tmp_path / ss, fmi_type, ["y"], start_values={"A": sum(A3, []), "u": [1.0, -1.0, 0.5]})
    ours = columns(res, "ss.y", 3)
    if interface == "co-simulation":
        np.testing.assert_array_equal(ours, ref)
    else:
        assert np.abs(ours - ref).max() <= GLOBAL_ERROR_PER_TOLERANCE * TOLERANCE * max(1.0, np.abs(ref).max())
    assert np.abs(ours[-1] - ours[0]).min() > 0.1   # it moved


@pytest.mark.parametrize("interface", ["co-simulation", "model-exchange"])
@pytest.mark.parametrize("dae", [False, True])
def test_roberts_alone_equals_fmpy_with_its_structural_parameter(tmp_path, interface, dae):
    rb = copy(tmp_path, "Roberts")
    comp = {"fmu": rb, "interface": interface}
    if dae:
        comp["parameters"] = {"dae": True}   # set in configuration mode
    if interface == "model-exchange":
        comp["tolerance"] = TOLERANCE
    res = run_scenario(write(tmp_path, scenario({"rb": comp}, stop=STOP, step=H)))
    assert res.ok, res.error
    ours = np.column_stack([res.signal(f"rb.y{i}") for i in (1, 2, 3)])
    fmi_type = "CoSimulation" if interface == "co-simulation" else "ModelExchange"
    ref = reference(tmp_path / rb, fmi_type, ["y1", "y2", "y3"], start_time=0.0,
                    start_values={"dae": True} if dae else {})
    if interface == "co-simulation":
        np.testing.assert_array_equal(ours, ref)
    else:
        assert (np.abs(ours - ref) / np.maximum(np.abs(ref), 1.0)).max() <= GLOBAL_ERROR_PER_TOLERANCE * TOLERANCE
    # dae = true leaves y3 to the importer: it stays at its start 0
    assert (res.signal("rb.y3") == 0.0).all() == dae


# -- wired to our blocks ---------------------------------------------------------------------------
@pytest.mark.parametrize("interface", ["co-simulation", "model-exchange"])
def test_state_space_wired_to_our_blocks(tmp_path, fmus_built, interface, loop):
    """Our constant drives one element of u (the others keep their start values); the whole y
    drives our 3-element saturation, and y[2] our gain."""
    ss = copy(tmp_path, "StateSpace")
    comp = {"fmu": ss, "interface": interface, "parameters": {"A": A3}}
    if interface == "model-exchange":
        comp["tolerance"] = TOLERANCE
    data = scenario({"src": {"fmu": "constant", "parameters": {"value": -4.0}}, "ss": comp,
                     "sat": {"fmu": "saturation_3", "parameters": {"lower": [-2.0, -2.0, -2.0], "upper": [2.0, 2.0, 2.0]}},
                     "amp": {"fmu": "gain", "parameters": {"k": 3.0}}},
                    [("src.y", "ss.u[2]"), ("ss.y", "sat.u"), ("ss.y[2]", "amp.u")], stop=STOP, step=H,
                    output={"variables": ["ss.y", "sat.y", "amp.y"]})
    res = run_scenario(write(tmp_path, data))
    assert res.ok, res.error
    y = columns(res, "ss.y", 3)
    fmi_type = "CoSimulation" if interface == "co-simulation" else "ModelExchange"
    ref = reference(tmp_path / ss, fmi_type, ["y"], start_values={"A": sum(A3, []), "u": [1.0, -4.0, 3.0]})
    if interface == "co-simulation":
        np.testing.assert_array_equal(y, ref)
    else:
        assert np.abs(y - ref).max() <= GLOBAL_ERROR_PER_TOLERANCE * TOLERANCE * max(1.0, np.abs(ref).max())
    # same tick, in dependency order: the blocks read the y got this tick
    np.testing.assert_array_equal(columns(res, "sat.y", 3), np.clip(y, -2.0, 2.0))
    np.testing.assert_array_equal(res.signal("amp.y"), 3.0 * y[:, 1])
    assert (np.abs(y) > 2.0).any()   # the saturation was active


def test_roberts_wired_to_our_gain(tmp_path, fmus_built):
    rb = copy(tmp_path, "Roberts")
    res = run_scenario(write(tmp_path, scenario({"rb": {"fmu": rb, "parameters": {"dae": False}},
                                                 "amp": {"fmu": "gain", "parameters": {"k": 1e4}}},
                                                [("rb.y2", "amp.u")], stop=STOP, step=H)))
    assert res.ok, res.error
    ref = reference(tmp_path / rb, "CoSimulation", ["y2"], start_time=0.0)[:, 0]
    np.testing.assert_array_equal(res.signal("rb.y2"), ref)
    np.testing.assert_array_equal(res.signal("amp.y"), 1e4 * ref)


# -- other sizes: StateSpace rebuilt from its own sources with its nValues check fixed ---------------
_DEFECT = "    const uint64_t v = values[(*index)++];\n"


@pytest.fixture(scope="module")
def fixed_state_space(tmp_path_factory) -> Path:
    """StateSpace.fmu with its library rebuilt by gcc from the sources inside it, setUInt64 reading
    its value after the nValues check and advancing the index once it has stored it."""
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("needs gcc to rebuild StateSpace from its sources")
    work = tmp_path_factory.mktemp("statespace")
    with zipfile.ZipFile(REFMUS / "StateSpace.fmu") as z:
        z.extractall(work / "fmu")
    src = work / "fmu" / "sources"
    text = (src / "model.c").read_text()
    start, end = text.index("Status setUInt64("), text.index("Status eventUpdate(")
    body = text[start:end]
    assert body.count(_DEFECT) == 1, "the defect this fixture repairs is not in this StateSpace any more"
    body = body.replace(_DEFECT, "    ASSERT_NVALUES(1);\n    const uint64_t v = values[*index];\n")
    body = body.replace("    comp->isDirtyValues = true;\n", "    (*index)++;\n    comp->isDirtyValues = true;\n")
    (src / "model.c").write_text(text[:start] + body + text[end:])
    headers = Path(fmpy.__file__).resolve().parent / "c-code"
    lib = work / "fmu" / "binaries" / "x86_64-linux" / "StateSpace.so"
    cmd = [gcc, "-O2", "-shared", "-fPIC", "-DFMI_VERSION=3", "-DDISABLE_PREFIX", f"-I{src}", f"-I{headers}",
           *(str(src / f) for f in ("fmi3Functions.c", "model.c", "cosimulation.c")), "-o", str(lib)]
    subprocess.run(cmd, check=True, capture_output=True, timeout=120)
    out = work / "StateSpaceFixed.fmu"
    with zipfile.ZipFile(out, "w") as z:
        for f in sorted((work / "fmu").rglob("*")):
            if f.is_file():
                z.write(f, f.relative_to(work / "fmu").as_posix())
    return out


SIZES = {"m": 2, "n": 2, "r": 2}   # m = r: v0.0.41 sums B*u over r, not m (docs/fmi-notes.md)
A2, B2 = [[0.0, 1.0], [-1.0, -0.5]], [[0.0, 0.0], [1.0, 0.5]]
C2, D2 = [[1.0, 0.0], [0.0, 1.0]], [[0.0, 0.0], [0.0, 0.0]]
U2 = [1.0, 2.0]


def _fmpy_configured(fmu: Path, stop: float, h: float) -> np.ndarray:
    """The same FMU through FMPy's FMU3Slave, configured by hand (configuration mode, the sizes,
    the matrices), stepped at h: the reference of the master's co-simulation."""
    from fmpy.fmi3 import FMU3Slave

    d = fmpy.extract(str(fmu))
    md = fmpy.read_model_description(d)
    f = FMU3Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="StateSpace", instanceName="ref")
    f.instantiate()
    f.enterConfigurationMode()
    f.setUInt64([1, 2, 3], [SIZES["m"], SIZES["n"], SIZES["r"]])
    f.exitConfigurationMode()
    for vr, value in ((4, A2), (5, B2), (6, C2), (7, D2), (9, [U2])):
        f.setFloat64([vr], sum(value, []))
    f.enterInitializationMode(startTime=0.0, stopTime=stop)
    f.exitInitializationMode()
    rows = [f.getFloat64([10], 2)]
    for k in range(round(stop / h)):
        f.doStep(k * h, h)
        rows.append(f.getFloat64([10], 2))
    f.terminate()
    f.freeInstance()
    return np.array(rows)


def test_the_nan_check_of_a_resized_model_checks_the_states_it_has(tmp_path, fixed_state_space):
    """The model description counts 3 states (n at its start value); with n = 2 set in
    configuration mode the NaN/Inf guard must check 2 derivatives, not read a third past the
    solver's buffer (which held NaN now and then: a CI failure of the test below)."""
    import fmpy

    from orchestration.fmi.model_exchange import ModelExchangeFmu
    from orchestration.fmi.archive import safe_extract

    md = fmpy.read_model_description(str(fixed_state_space))
    assert md.numberOfContinuousStates == 3
    m = ModelExchangeFmu(md, str(safe_extract(fixed_state_space, tmp_path / "ss")), "ss")
    try:
        m.enter_initialization(0.0, STOP, structural=SIZES)
        assert (m.nx, m._finite.nx) == (2, 2)
        m._finite.derivatives(0.0, [0.0, 0.0, float("nan")])   # a third value is not a state: not checked
    finally:
        m.close()


def test_a_nan_derivative_of_an_array_state_names_its_element_at_the_size_set(tmp_path, fixed_state_space):
    """der(x) is one variable for every element of x: the second state is der(x)[2] (of x[2]) at
    the size n = 2 set in configuration mode, not the second derivative variable of the model
    description, and never a neighbour's name where the elements do not add up."""
    from types import SimpleNamespace

    import fmpy

    from orchestration.fmi.archive import safe_extract
    from orchestration.fmi.model_exchange import ModelExchangeFmu, NonFinite, _Finite

    md = fmpy.read_model_description(str(fixed_state_space))
    m = ModelExchangeFmu(md, str(safe_extract(fixed_state_space, tmp_path / "ss")), "ss")
    try:
        m.enter_initialization(0.0, STOP, structural=SIZES)
        with pytest.raises(NonFinite, match=r": the derivative der\(x\)\[2\] \(of the state x\[2\]\) is nan"):
            m._finite.derivatives(0.0, [0.0, float("nan")])
    finally:
        m.close()
    # an array derivative der(x) of size n (start 3, then 2), then a scalar der(z)
    dims = [SimpleNamespace(start=None, valueReference=7)]
    fake = SimpleNamespace(
        derivatives=[SimpleNamespace(variable=SimpleNamespace(name="der(x)", derivative=SimpleNamespace(name="x"),
                                                              dimensions=dims)),
                     SimpleNamespace(variable=SimpleNamespace(name="der(z)", derivative=SimpleNamespace(name="z"),
                                                              dimensions=[]))],
        eventIndicators=[], modelVariables=[SimpleNamespace(valueReference=7, start="3")],
        numberOfContinuousStates=4, numberOfEventIndicators=0)
    guard = _Finite(fake, "f")
    with pytest.raises(NonFinite, match=r": the derivative der\(x\)\[2\] \(of the state x\[2\]\)"):
        guard.derivatives(0.0, [0.0, float("nan"), 0.0, 0.0])     # before: "the derivative der(z) (of the state z)"
    guard.resize(3, 0, {7: 2})
    with pytest.raises(NonFinite, match=r": the derivative der\(z\) \(of the state z\)"):
        guard.derivatives(0.0, [0.0, 0.0, float("inf")])
    guard.resize(5, 0, {7: 2})              # counts that do not add up: named by number only
    with pytest.raises(NonFinite, match=r": the derivative of continuous state 2 of 5 is nan"):
        guard.derivatives(0.0, [0.0, float("nan"), 0.0, 0.0, 0.0])


@pytest.mark.parametrize("interface", ["co-simulation", "model-exchange"])
def test_structural_parameters_set_in_configuration_mode_size_the_arrays(tmp_path, fixed_state_space, interface):
    shutil.copy(fixed_state_space, tmp_path / "ss.fmu")
    comp = {"fmu": "ss.fmu", "interface": interface, "parameters": {**SIZES, "A": A2, "B": B2, "C": C2, "D": D2},
            "inputs": {"u": U2}}
    if interface == "model-exchange":
        comp["tolerance"] = TOLERANCE
    res = run_scenario(write(tmp_path, scenario({"ss": comp}, stop=STOP, step=H)))
    assert res.ok, res.error
    assert res.columns == ["time", "ss.y[1]", "ss.y[2]"]
    y = columns(res, "ss.y", 2)
    if interface == "co-simulation":
        np.testing.assert_array_equal(y, _fmpy_configured(tmp_path / "ss.fmu", STOP, H))
    else:   # x' = A x + B u, x(0) = 0, y = x: the exact solution through the augmented matrix exponential
        from scipy.linalg import expm

        aug = np.zeros((3, 3))
        aug[:2, :2], aug[:2, 2] = A2, np.array(B2) @ U2
        exact = np.array([(expm(aug * t) @ [0.0, 0.0, 1.0])[:2] for t in res.time])
        assert np.abs(y - exact).max() <= GLOBAL_ERROR_PER_TOLERANCE * TOLERANCE


def test_the_shipped_state_space_refuses_other_sizes_with_its_own_message(tmp_path):
    ss = copy(tmp_path, "StateSpace")
    res = run_scenario(write(tmp_path, scenario({"ss": {"fmu": ss, "parameters": {"m": 2, "r": 2},
                                                        "inputs": {"u": U2}}}, stop=STOP, step=H)))
    assert not res.ok and res.error.component == "ss"
    assert "Expected nValues >= 2 but was 1" in res.error.message


def test_jacobi_and_a_delayed_array_connection(tmp_path, fmus_built, loop):
    """Jacobi reads every output before any input is set: our saturation sees the y of the tick
    before; a delayed whole-array edge gives the same, with its initial value (nested lists
    flattened row-major) at tick 0. StateSpace itself sees only our constant, so its y equals FMPy's."""
    ss = copy(tmp_path, "StateSpace")
    comps = {"src": {"fmu": "constant", "parameters": {"value": -4.0}}, "ss": {"fmu": ss, "parameters": {"A": A3}},
             "sat": {"fmu": "saturation_3", "parameters": {"lower": [-2.0] * 3, "upper": [2.0] * 3}}}
    out = {"variables": ["ss.y", "sat.y"]}
    jacobi = run_scenario(write(tmp_path, scenario(comps, [("src.y", "ss.u[2]"), ("ss.y", "sat.u")], stop=STOP,
                                                   step=H, algorithm="jacobi", output=out), "jacobi.toml"))
    delayed = run_scenario(write(tmp_path, scenario(comps, [("src.y", "ss.u[2]"),
                                                            ("ss.y", "sat.u", {"delay": 1, "initial": [0.5, 0.0, -9.0]})],
                                                    stop=STOP, step=H, output=out), "delayed.toml"))
    assert jacobi.ok and delayed.ok, (jacobi.error, delayed.error)
    ref = reference(tmp_path / ss, "CoSimulation", ["y"], start_values={"A": sum(A3, []), "u": [1.0, -4.0, 3.0]})
    y = columns(delayed, "ss.y", 3)
    np.testing.assert_array_equal(y, ref)
    np.testing.assert_array_equal(columns(delayed, "sat.y", 3)[1:], np.clip(y[:-1], -2.0, 2.0))
    np.testing.assert_array_equal(columns(delayed, "sat.y", 3)[0], [0.5, 0.0, -2.0])
    # Jacobi from tick 1 on (what tick 0 reads depends on how the initialisation moves values)
    yj = columns(jacobi, "ss.y", 3)
    np.testing.assert_array_equal(yj[1:], ref[1:])
    np.testing.assert_array_equal(columns(jacobi, "sat.y", 3)[2:], np.clip(yj[1:-1], -2.0, 2.0))


def test_the_swap_diff_sees_array_elements(tmp_path, fixed_state_space, fmus_built):
    from orchestration.exchange.swap.report import swap_report

    ss = copy(tmp_path, "StateSpace")
    shutil.copy(fixed_state_space, tmp_path / "ss_fixed.fmu")
    p = write(tmp_path, scenario({"src": "constant", "ss": {"fmu": ss, "inputs": {"u[1]": 0.0, "u[3]": 0.0}},
                                  "amp": "gain"}, [("src.y", "ss.u[2]"), ("ss.y[3]", "amp.u")], stop=STOP, step=H))
    rep = swap_report(p, {"ss": str(tmp_path / "ss_fixed.fmu")})
    assert rep.ok, rep.all_problems   # the same interface: every element used is there
    assert rep.structure is not None and rep.structure.components[1].itf.arrays["u"] == ["u[1]", "u[2]", "u[3]"]


def test_an_array_scenario_exports_to_ssp_and_runs_back_the_same(tmp_path, fmus_built):
    from orchestration.exchange.ssp_write import export_ssp

    ss = copy(tmp_path, "StateSpace")
    p = write(tmp_path, scenario({"src": {"fmu": "constant", "parameters": {"value": -4.0}},
                                  "ss": {"fmu": ss, "parameters": {"A": A3}},
                                  "sat": {"fmu": "saturation_3", "parameters": {"lower": [-2.0] * 3, "upper": [2.0] * 3}}},
                                 [("src.y", "ss.u[2]"), ("ss.y", "sat.u")], stop=STOP, step=H))
    direct = run_scenario(p)
    back = run_scenario(export_ssp(p, tmp_path / "arrays.ssp"))
    assert direct.ok and back.ok, (direct.error, back.error)
    assert back.columns == direct.columns and "ss.y[3]" in back.columns
    np.testing.assert_array_equal(back.data, direct.data)


def test_export_fmu_refuses_a_member_with_arrays(tmp_path, fmus_built):
    from orchestration.exchange.fmu_export.subsystem import ExportError, plan

    ss = copy(tmp_path, "StateSpace")
    st = check_scenario(write(tmp_path, scenario({"ss": ss, "sat": "saturation_3"}, [("ss.y", "sat.u")],
                                                 stop=STOP, step=H)))
    with pytest.raises(ExportError, match=r"--components ss: StateSpace\.fmu has FMI 3 arrays \(A, B, C, D, x0, u, y\); "
                                          r"the container sets and gets one value per value reference"):
        plan(st, ["ss", "sat"])


@pytest.mark.parametrize("interface", ["co-simulation", "model-exchange"])
def test_a_library_without_the_fmi_functions_fails_the_run_by_name(tmp_path, interface):
    """A library FMPy cannot wrap (here: no FMI function at all) is a failure of the component,
    not a traceback."""
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("needs gcc")
    (tmp_path / "empty.c").write_text("int not_fmi(void) { return 0; }\n")
    lib = tmp_path / "StateSpace.so"
    subprocess.run([gcc, "-shared", "-fPIC", str(tmp_path / "empty.c"), "-o", str(lib)], check=True, timeout=60)
    with zipfile.ZipFile(REFMUS / "StateSpace.fmu") as src, zipfile.ZipFile(tmp_path / "hollow.fmu", "w") as dst:
        for item in src.infolist():
            data = lib.read_bytes() if item.filename.endswith("StateSpace.so") else src.read(item)
            dst.writestr(item, data)
    res = run_scenario(write(tmp_path, scenario({"ss": {"fmu": "hollow.fmu", "interface": interface}}, stop=STOP, step=H)))
    assert not res.ok and res.error.component == "ss"
    assert "the FMU's library cannot be used" in res.error.message and "undefined symbol" in res.error.message


@pytest.mark.parametrize("interface", ["co-simulation", "model-exchange"])
def test_a_library_that_does_not_load_fails_the_run_by_name_and_keeps_the_working_folder(tmp_path, interface):
    """A corrupt binary (FMPy turns the loader's OSError into a bare Exception, after changing the
    working folder to the binary's): the component's failure, never a traceback, and a relative
    --out still means the folder it meant."""
    import json
    import os

    with zipfile.ZipFile(REFMUS / "StateSpace.fmu") as src, zipfile.ZipFile(tmp_path / "broken.fmu", "w") as dst:
        for item in src.infolist():
            dst.writestr(item, b"not a library" if item.filename.endswith("StateSpace.so") else src.read(item))
    scen = write(tmp_path, scenario({"ss": {"fmu": "broken.fmu", "interface": interface}}, stop=STOP, step=H))
    cwd = os.getcwd()
    res = run_scenario(scen, out_dir=tmp_path / "out")
    assert os.getcwd() == cwd
    assert not res.ok and res.error.component == "ss", res.error
    assert "the FMU's library cannot be used" in res.error.message and "StateSpace.so" in res.error.message
    assert json.loads((tmp_path / "out" / "run.json").read_text())["error"]["component"] == "ss"
