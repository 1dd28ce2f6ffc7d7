"""Our FMI 3.0 FMUs (pythonfmu3, ``orchestration.build --fmi3``) in a plain C host with nothing
preloaded: our FMI 3.0 export library (orchestration/fmubinary/fmi3_export.c) in place of
pythonfmu3's binary, which a C host cannot even dlopen (it does not link libpython).

The host, ``c/host3.c``, runs with only ``PATH`` (the venv's ``bin/`` first) and ``HOME``: it
dlopens, instantiates, sets, steps 200 times, reads, asks what a compliance checker asks, frees,
dlcloses, does it all again and returns from main. The oracles: each block's maths stepped
directly in Python (bit for bit) and the lag's exact discretisation.
"""
from __future__ import annotations

import importlib
import math
import shutil
import zipfile
from pathlib import Path

import pytest

from orchestration.fmi.archive import safe_extract

from .test_c_host import EXACT_ZOH, STEPS, _env, _gcc, _run

pytestmark = pytest.mark.fmu
LAG = "0=0.5,3=1"                       # T = 0.5 s, u = 1: y(2 s) = 1 - exp(-4)
SAT = "0=-0.5,1=0.5,2=2"                # limits +-0.5, u = 2: y = 0.5, delta = -1.5


@pytest.fixture(scope="module")
def host3(tmp_path_factory) -> Path:
    return _gcc("host3.c", tmp_path_factory.mktemp("host3") / "host3", "-ldl")


@pytest.fixture(scope="module")
def fmi3_unzipped(fmi3_dir, tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("fmi3x")
    return {n: safe_extract(fmi3_dir / f"{n}_fmi3.fmu", root / n) for n in ("lag", "saturation_1")}


def _maths(name: str, values: dict[str, float], steps: int = STEPS) -> list[float]:
    """The block stepped as its face steps it, without FMI: t = k h, outputs after the last step."""
    import numpy as np

    from components.core.block import ParamValues
    from components.registry import block_paths

    module, cls_name = block_paths()[name].split(":")
    cls = getattr(importlib.import_module(module), cls_name)
    pv = ParamValues(cls.Params)
    for k, v in values.items():
        if k != "u":
            pv.set(k, v)
    block = cls(pv.params())
    u = np.array([values["u"]], dtype=float)
    for k in range(steps):
        block.advance(k * 0.01, 0.01, u)
    return [float(v) for v in np.asarray(block.outputs(steps * 0.01, u), dtype=float).ravel()]


def _values(out: str, fmu: str, round_: int) -> list[float]:
    line = next(ln for ln in out.splitlines() if ln.startswith(f"values {fmu} {round_}:"))
    return [float(v) for v in line.split(":", 1)[1].split()]


def test_the_fmi3_fmus_carry_our_export_library_and_the_building_python(fmi3_dir):
    import sys

    for name in ("lag", "saturation_1"):
        with zipfile.ZipFile(fmi3_dir / f"{name}_fmi3.fmu") as z:
            assert b"_marine_fmu_export" in z.read(f"binaries/x86_64-linux/{name}_fmi3.so")
            assert z.read("resources/export_python.txt").decode().strip() == sys.executable


@pytest.mark.parametrize("together", [False, True], ids=["one-after-another", "together"])
def test_fmi3_fmus_run_in_a_plain_c_host_twice_with_dlclose_and_reject_what_a_checker_rejects(
        host3, fmi3_unzipped, together):
    specs = [f"{fmi3_unzipped['lag']}:lag_fmi3:{LAG}:4", f"{fmi3_unzipped['saturation_1']}:saturation_1_fmi3:{SAT}:3,4"]
    r = _run([host3, *(["--together"] if together else []), "--steps", STEPS, *specs])
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert r.stdout.rstrip().endswith("done")
    lag = _maths("lag", {"T": 0.5, "u": 1.0})
    sat = _maths("saturation_1", {"lower[1]": -0.5, "upper[1]": 0.5, "u": 2.0})
    assert _values(r.stdout, "lag_fmi3", 0) == _values(r.stdout, "lag_fmi3", 1) == lag
    assert abs(lag[0] - (1 - math.exp(-4))) <= 2 * EXACT_ZOH
    assert _values(r.stdout, "saturation_1_fmi3", 0) == _values(r.stdout, "saturation_1_fmi3", 1) == sat == [0.5, -1.5]
    for fmu in ("lag_fmi3", "saturation_1_fmi3"):
        for round_ in (0, 1):
            assert f"strict {fmu} {round_}: 61 of 61" in r.stdout
    for message in ("fmi3GetFloat64 is not allowed in Instantiated",
                    "fmi3GetFloat64: value reference 7 is not a variable of this FMU",
                    "fmi3GetFloat64: value reference 63 is not a variable of this FMU",
                    "fmi3SetFloat64: value reference 4 (y) cannot be set: only inputs and parameters can",
                    "fmi3SetFloat64: value reference 3 (y) cannot be set: only inputs and parameters can",
                    "fmi3DoStep is not allowed in Terminated"):
        assert f"log 3 logStatusError: {message}" in r.stdout, message
    assert "log 4 " not in r.stdout


def test_fmi3_without_a_python_gives_null_and_one_fatal_message(host3, fmi3_unzipped, tmp_path):
    lag = shutil.copytree(fmi3_unzipped["lag"], tmp_path / "lag")
    (lag / "resources" / "export_python.txt").write_text("/nonexistent/bin/python3\n")
    r = _run([host3, f"{lag}:lag_fmi3:{LAG}:4"], env=_env(path=str(tmp_path / "no-such-bin")))
    assert r.returncode == 4, r.stdout + r.stderr
    logs = [ln for ln in r.stdout.splitlines() if ln.startswith("log ")]
    assert len(logs) == 1 and logs[0].startswith("log 4 logStatusFatal: no usable Python found"), logs
    assert "the build's interpreter /nonexistent/bin/python3: not found" in logs[0]


def test_a_script_running_fmi3_fmus_needs_no_exit_process_and_simply_ends_with_0(fmi3_dir, fmus_built, tmp_path):
    import subprocess
    import sys

    from orchestration.fmi.loader import has_our_export_library

    from .conftest import PROJECT
    from .test_third_party import _demo_with

    assert has_our_export_library(safe_extract(fmi3_dir / "lag_fmi3.fmu", tmp_path / "x"))
    scen = _demo_with(tmp_path, fmi3_dir, lag="lag_fmi3.fmu", saturation_1="saturation_1_fmi3.fmu")
    script = tmp_path / "run.py"
    script.write_text("import sys\nfrom orchestration import run_scenario\nfrom orchestration.fmi import loader\n"
                      "r = run_scenario(sys.argv[1], stop=0.5)\nassert r.ok, r.error\n"
                      "print('ran', len(r.time), 'exit_process needed:', loader.exit_defect_loaded())\n")
    for _ in range(5):
        r = subprocess.run([sys.executable, str(script), str(scen)], capture_output=True, text=True,
                           cwd=PROJECT, timeout=300)
        assert r.returncode == 0 and "exit_process needed: False" in r.stdout, r.stdout + r.stderr
