"""``make bench`` case ``native``: the master on native FMUs against the same loop written by hand.

The loop of issue 14: a C first-order lag plant, a C P controller with a sine reference and a C
saturation (``tests/exchange/c/``: lag.c, pctrl.c, saturation_1.c), compiled with gcc here, in
a Gauss-Seidel loop at h = 1 ms recording three signals every 10th step. Three ways, run in
turn, medians of the loop's rate (set-up excluded in all three):

* ``master``: the scenario through the master's API (``run_scenario``), with the loop it chooses
  (``MARINE_FMU_LOOP`` unset: the C executor where it applies);
* ``master_python``: the same with ``MARINE_FMU_LOOP=python`` (the pure-Python loop);
* ``c``: the loop hand-written in C (``orchestration/bench/c/native_loop.c``: dlopen, direct calls);
* ``ctypes``: the loop hand-written in Python, ctypes calls on cached arrays.

Reported: steps/s of each and the master's rates as fractions of the two hand-written loops
(issue 14's target: the master at least 0.2 of the C loop). Needs gcc (and the repository's
``tests/`` folder, where the C models live); without them the case says so and is skipped.
"""
from __future__ import annotations

import ctypes
import os
import shutil
import statistics
import subprocess
import tempfile
import time
import zipfile
from pathlib import Path

H = 0.001
#: Steps per timed run: each hand-written loop and the master run long enough (0.2-2 s) that
#: their set-up is out of the rate; the C loop needs many more steps for that.
STEPS = {"master": 300_000, "master_python": 100_000, "ctypes": 200_000, "c": 5_000_000}
PARAMS = {"plant": {"T": 0.5, "K": 1.0}, "ctrl": {"kp": 4.0, "a": 1.0, "w": 3.0},
          "sat": {"lower[1]": -2.0, "upper[1]": 2.0}}

SCENARIO = """# The native 3-FMU loop of `make bench` (case native): C FMUs compiled by the bench.
#   ctrl (u = kp (sin(w t) - y)) --> sat (+-2) --> plant (lag, T = 0.5 s) --+
#     ^                                                                    |
#     +--------------------------------------------------------------------+
[simulation]
start = 0.0
stop = {stop}
step = {h}
[components.plant]
fmu = "{d}/lag_c.fmu"
[components.plant.parameters]
T = 0.5
K = 1.0
[components.ctrl]
fmu = "{d}/pctrl_c.fmu"
[components.ctrl.parameters]
kp = 4.0
a = 1.0
w = 3.0
[components.sat]
fmu = "{d}/saturation_1_c.fmu"
[components.sat.parameters]
"lower[1]" = -2.0
"upper[1]" = 2.0
[[connections]]
from = "plant.y"
to = "ctrl.y"
[[connections]]
from = "ctrl.u"
to = "sat.u"
[[connections]]
from = "sat.y"
to = "plant.u"
[output]
variables = ["plant.y", "ctrl.u", "sat.y"]
interval = 10
"""


class NativeBenchUnavailable(RuntimeError):
    """gcc or the C models of tests/exchange/c are missing: the case cannot be built here."""


def build(tmp: Path) -> dict[str, Path]:
    """The three FMUs, their unzipped libraries and the hand-written C loop, built into ``tmp``:
    {"plant"|"ctrl"|"sat": library, "scenario_dir": tmp, "exe": the C loop}."""
    if shutil.which("gcc") is None:
        raise NativeBenchUnavailable("expected gcc on PATH to build the native FMUs, got none")
    try:
        from tests.exchange.cfmu import build_lag, build_pctrl, build_saturation_1, fmi_headers
    except ImportError as exc:
        raise NativeBenchUnavailable(f"expected the C models of tests/exchange/ beside the package, got {exc}") from None
    out: dict[str, Path] = {"scenario_dir": tmp}
    for name, fn in (("plant", build_lag), ("ctrl", build_pctrl), ("sat", build_saturation_1)):
        fmu = fn(tmp)
        with zipfile.ZipFile(fmu) as z:
            so = next(n for n in z.namelist() if n.startswith("binaries/") and n.endswith(".so"))
            z.extract(so, tmp / name)
        out[name] = tmp / name / so
    exe = tmp / "native_loop"
    src = Path(__file__).resolve().parent / "c" / "native_loop.c"
    proc = subprocess.run(["gcc", "-O2", f"-I{fmi_headers()}", "-o", str(exe), str(src), "-ldl"],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise NativeBenchUnavailable(f"gcc failed for {src.name}:\n{proc.stderr}")
    out["exe"] = exe
    return out


def c_loop(paths: dict[str, Path], n: int) -> float:
    """Steps/s of the hand-written C loop over ``n`` steps."""
    proc = subprocess.run([str(paths["exe"]), str(paths["plant"]), str(paths["ctrl"]), str(paths["sat"]), str(n)],
                          capture_output=True, text=True, check=True)
    return float(proc.stdout.split()[1])


def ctypes_loop(paths: dict[str, Path], n: int) -> float:
    """Steps/s of the same loop hand-written in Python: ctypes functions with argtypes, arrays
    and scalars cached before the loop (the best a Python master can do call by call)."""
    from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CallbackAllocateMemoryTYPE, \
        fmi2CallbackFreeMemoryTYPE, fmi2StepFinishedTYPE

    cd, vr_t, ptr = ctypes.c_double, ctypes.c_uint, ctypes.POINTER(ctypes.c_double)

    @fmi2CallbackLoggerTYPE
    def log(env, name, status, category, message):   # pragma: no cover - the models log nothing here
        pass

    cb = fmi2CallbackFunctions(logger=log, allocateMemory=fmi2CallbackAllocateMemoryTYPE(ctypes.CDLL(None).calloc),
                               freeMemory=fmi2CallbackFreeMemoryTYPE(ctypes.CDLL(None).free),
                               stepFinished=fmi2StepFinishedTYPE(), componentEnvironment=None)
    fmus = {}
    params = {"plant": ([0, 1], [0.5, 1.0]), "ctrl": ([0, 1, 2], [4.0, 1.0, 3.0]), "sat": ([0, 1], [-2.0, 2.0])}
    for name in ("plant", "ctrl", "sat"):
        lib = ctypes.CDLL(str(paths[name]))
        lib.fmi2Instantiate.restype = ctypes.c_void_p
        lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                        ctypes.POINTER(fmi2CallbackFunctions), ctypes.c_int, ctypes.c_int]
        for f in ("fmi2SetReal", "fmi2GetReal"):
            getattr(lib, f).argtypes = [ctypes.c_void_p, ctypes.POINTER(vr_t), ctypes.c_size_t, ptr]
        lib.fmi2DoStep.argtypes = [ctypes.c_void_p, cd, cd, ctypes.c_int]
        for f in ("fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode"):
            getattr(lib, f).argtypes = [ctypes.c_void_p] + ([ctypes.c_int, cd, cd, ctypes.c_int, cd]
                                                             if f == "fmi2SetupExperiment" else [])
        c = lib.fmi2Instantiate(name.encode(), 1, b"", b"", ctypes.byref(cb), 0, 0)
        vrs, vals = params[name]
        lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
        lib.fmi2SetReal(c, (vr_t * len(vrs))(*vrs), len(vrs), (cd * len(vals))(*vals))
        lib.fmi2EnterInitializationMode(c)
        lib.fmi2ExitInitializationMode(c)
        fmus[name] = (lib, c)
    (pl, pc), (cl, cc), (sl, sc) = fmus["plant"], fmus["ctrl"], fmus["sat"]
    vr = {k: (vr_t * 1)(v) for k, v in (("yp", 4), ("up", 3), ("yc", 3), ("uc", 4), ("us", 2), ("ys", 3))}
    yp, uc, ys = (cd * 1)(), (cd * 1)(), (cd * 1)()
    rec = [[0.0] * 4 for _ in range(n // 10 + 1)]
    p_get, p_set, p_step = pl.fmi2GetReal, pl.fmi2SetReal, pl.fmi2DoStep
    c_get, c_set, c_step = cl.fmi2GetReal, cl.fmi2SetReal, cl.fmi2DoStep
    s_get, s_set, s_step = sl.fmi2GetReal, sl.fmi2SetReal, sl.fmi2DoStep
    v_yp, v_up, v_yc, v_uc, v_us, v_ys = (vr[k] for k in ("yp", "up", "yc", "uc", "us", "ys"))
    a = time.perf_counter()
    for k in range(n):
        t = k * H
        if (p_get(pc, v_yp, 1, yp) | c_set(cc, v_yc, 1, yp) | c_get(cc, v_uc, 1, uc) | s_set(sc, v_us, 1, uc)
                | s_get(sc, v_ys, 1, ys)) > 1:
            raise RuntimeError(f"an FMI call failed at step {k}")
        if k % 10 == 0:
            row = rec[k // 10]
            row[0], row[1], row[2], row[3] = t, yp[0], uc[0], ys[0]
        if (p_set(pc, v_up, 1, ys) | p_step(pc, t, H, 1) | c_step(cc, t, H, 1) | s_step(sc, t, H, 1)) > 1:
            raise RuntimeError(f"an FMI call failed at step {k}")
    rate = n / (time.perf_counter() - a)
    for lib, c in fmus.values():
        lib.fmi2FreeInstance.argtypes = [ctypes.c_void_p]
        lib.fmi2FreeInstance(c)
    return rate


def master_loop(scenario: Path, loop: str | None) -> float:
    """Steps/s of the master's loop (its wall time less set-up) through ``run_scenario``."""
    from orchestration.master.api import run_scenario

    old = os.environ.get("MARINE_FMU_LOOP")
    try:
        if loop is None:
            os.environ.pop("MARINE_FMU_LOOP", None)
        else:
            os.environ["MARINE_FMU_LOOP"] = loop
        r = run_scenario(scenario)
    finally:
        if old is None:
            os.environ.pop("MARINE_FMU_LOOP", None)
        else:
            os.environ["MARINE_FMU_LOOP"] = old
    if not r.ok:
        raise RuntimeError(f"benchmark run failed: {r.error}")
    return r.steps / (r.wall_time - r.setup_time)


def case_native(repeat: int) -> dict:
    tmp = Path(tempfile.mkdtemp(prefix="bench-native-"))
    try:
        paths = build(tmp)
    except NativeBenchUnavailable as exc:
        return {"case": f"native: skipped ({exc})"}
    scen = {}
    for side in ("master", "master_python"):
        scen[side] = tmp / f"{side}.toml"
        scen[side].write_text(SCENARIO.format(stop=STEPS[side] * H, h=H, d=tmp), encoding="utf-8")
    runs = {"master": lambda: master_loop(scen["master"], None),
            "master_python": lambda: master_loop(scen["master_python"], "python"),
            "c": lambda: c_loop(paths, STEPS["c"]),
            "ctypes": lambda: ctypes_loop(paths, STEPS["ctypes"])}
    rates: dict[str, list[float]] = {k: [] for k in runs}
    runs["master"]()   # warm-up: imports, FMU extraction
    for i in range(max(3, repeat)):
        order = list(runs)[i % 4:] + list(runs)[:i % 4]
        for key in order:
            rates[key].append(runs[key]())
    med = {k: statistics.median(v) for k, v in rates.items()}
    row: dict = {"case": "native: 3 C FMUs (lag, P + sine, saturation), Gauss-Seidel, h = 1 ms, record every 10th"}
    for k in runs:
        row[f"{k}_steps_per_s"] = med[k]
    for side in ("master", "master_python"):
        row[f"{side}_over_c"] = med[side] / med["c"]
        row[f"{side}_over_ctypes"] = med[side] / med["ctypes"]
    shutil.rmtree(tmp, ignore_errors=True)
    return row


CASES = {"native": case_native}
