"""Our FMUs in plain C hosts, with nothing preloaded (issue 23; docs/exchange.md, "What a host
needs to run our FMUs"; docs/fmi-notes.md, "Our export library").

The hosts are small C programs compiled here with gcc, run with only ``PATH`` (the venv's
``bin/`` first) and ``HOME`` in their environment, as a C/C++ tool loads an FMU:

* ``c/fmus_host.c`` dlopens FMUs, instantiates, initialises, steps 200 times, reads, frees,
  dlcloses, does it all again and returns from main; one FMU after another, or several at once;
* ``c/host.c`` runs ``lag`` (a block's error, the exit, which Python is found);
* ``c/strict.c`` asks ``lag`` what a compliance checker asks (value references it does not have,
  calls in the wrong state);
* ``c/cosim_host.c`` runs our ``export-osp`` output on libcosim's C library (libcosimc).

The oracles: each block's maths stepped directly in Python (no FMI, no library: bit for bit),
the lag's exact discretisation, and our Jacobi run for libcosim.
"""
from __future__ import annotations

import importlib
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from orchestration.fmi.archive import safe_extract

from .cfmu import C_DIR, fmi_headers
from .conftest import DEMO, PROJECT

pytestmark = pytest.mark.fmu
EXACT_ZOH = 1e-15      # the lag's exact discretisation, 100 steps: y(1) = 1 - exp(-1/T)
LIBCOSIM_VS_JACOBI = 1e-13     # as tests/exchange/test_osp_export.py, through libcosimpy
AUV_VS_LIBCOSIM = 1e-9
STEPS, H = 200, 0.01
VENV_PATH = f"{Path(sys.executable).parent}:/usr/bin:/bin"
AUV = PROJECT / "scenarios" / "auv" / "case1_ic1.toml"
STEP_OF = {"fault": 0.004}     # its default parameters inject a failure at t = 1 s (200 steps: 0.8 s)


def _gcc(src: str, exe: Path, *extra: str) -> Path:
    if shutil.which("gcc") is None:
        pytest.skip("needs gcc to compile the C host")
    subprocess.run(["gcc", "-O1", "-Wall", f"-I{fmi_headers()}", "-o", str(exe), str(C_DIR / src), *extra],
                   check=True, capture_output=True)
    return exe


@pytest.fixture(scope="module")
def hosts(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("hosts")
    return {name: _gcc(f"{name}.c", d / name, "-ldl") for name in ("host", "fmus_host", "strict")}


@pytest.fixture(scope="module")
def unzipped(fmus_built, tmp_path_factory):
    root = tmp_path_factory.mktemp("fmus")
    cache: dict[str, Path] = {}

    def get(name: str) -> Path:
        if name not in cache:
            cache[name] = safe_extract(fmus_built / f"{name}.fmu", root / name)
        return cache[name]
    return get


def _env(path: str = VENV_PATH, **more) -> dict[str, str]:
    return {"PATH": path, "HOME": os.environ.get("HOME", "/tmp"), **more}


def _run(argv: list, env: dict | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([str(a) for a in argv], capture_output=True, text=True, env=env or _env(),
                          timeout=timeout)


def _outputs(folder: Path) -> list[int]:
    from fmpy import read_model_description

    md = read_model_description(str(folder / "modelDescription.xml"))
    return sorted(v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real")


def _block(name: str):
    """(the block's class, its default parameters, its communication step: Ts if it has one)."""
    from components.core.block import ParamValues
    from components.registry import block_paths

    module, cls_name = block_paths()[name].split(":")
    cls = getattr(importlib.import_module(module), cls_name)
    params = ParamValues(cls.Params).params()
    return cls, params, float(getattr(params, "Ts", STEP_OF.get(name, H)))


def _spec(folder: Path, name: str) -> str:
    return f"{folder}:{name}:{_block(name)[2]!r}:{','.join(map(str, _outputs(folder)))}"


def _maths(name: str, steps: int = STEPS) -> list[float]:
    """The block stepped as its face steps it, without FMI: default parameters and inputs,
    t = k h, outputs read after the last step."""
    cls, params, h = _block(name)
    block = cls(params)
    u = cls.default_inputs()
    t = 0.0
    for k in range(steps):
        block.advance(k * h, h, u)
        t = k * h + h
    return [float(v) for v in np.asarray(block.outputs(t, u), dtype=float).ravel()]


def _values(out: str, name: str, round_: int) -> list[float]:
    line = next(ln for ln in out.splitlines() if ln.startswith(f"values {name} {round_}:"))
    return [float(v) for v in line.split(":", 1)[1].split()]


def _bad_logs(out: str) -> list[str]:
    return [ln for ln in out.splitlines() if ln.startswith(("log 3 ", "log 4 "))]


def _blocks() -> list[str]:
    from components.registry import block_paths

    return sorted(block_paths())


@pytest.mark.parametrize("name", _blocks())
def test_each_fmu_runs_in_a_plain_c_host_twice_with_a_dlclose_between_and_exits_0(hosts, unzipped, name):
    folder = unzipped(name)
    r = _run([hosts["fmus_host"], "--steps", STEPS, _spec(folder, name)])
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert r.stdout.rstrip().endswith("done") and not _bad_logs(r.stdout), r.stdout[-3000:]
    assert _values(r.stdout, name, 0) == _values(r.stdout, name, 1) == _maths(name)


def test_three_different_fmus_live_in_one_c_process_freed_in_another_order(hosts, unzipped):
    names = ["auv_plant", "lag", "helideck_ship_motion"]
    r = _run([hosts["fmus_host"], "--together", "--steps", STEPS, *(_spec(unzipped(n), n) for n in names)])
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert not _bad_logs(r.stdout)
    for n in names:
        assert _values(r.stdout, n, 0) == _values(r.stdout, n, 1) == _maths(n), n


def test_every_fmu_in_one_c_process_one_after_another(hosts, unzipped):
    names = _blocks()
    r = _run([hosts["fmus_host"], "--steps", 20, *(_spec(unzipped(n), n) for n in names)])
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert r.stdout.count("values ") == 2 * len(names) and not _bad_logs(r.stdout)
    for n in names:
        assert _values(r.stdout, n, 0) == _values(r.stdout, n, 1) == _maths(n, 20), n


def test_the_lag_is_exact_and_the_process_exits_0_every_time_with_or_without_dlclose(hosts, unzipped):
    # PythonFMU's own binary aborted at exit here in 5 of 5 runs (free(): corrupted unsorted chunks)
    for args in (["0.5"], ["0.5", "--dlclose"], ["0.5"], ["0.5", "--dlclose"], ["0.5"]):
        r = _run([hosts["host"], unzipped("lag"), "lag", *args])
        assert r.returncode == 0, r.stdout + r.stderr
        y = float(r.stdout.split("y(1.0) = ")[1].split()[0])
        assert abs(y - (1 - math.exp(-2))) <= EXACT_ZOH


def test_a_block_error_reaches_the_hosts_logger_with_its_reason(hosts, unzipped):
    r = _run([hosts["host"], unzipped("lag"), "lag", "-1"])
    assert r.returncode == 5
    assert "log 3 logStatusError: invalid parameters at t = 0 s" in r.stdout
    assert "T: expected a finite time constant > 0 s, got -1.0" in r.stdout


@pytest.mark.parametrize("extracted", ["whole", "without modelDescription.xml"])
def test_value_references_and_states_are_checked_as_a_compliance_checker_expects(hosts, unzipped, tmp_path,
                                                                                 extracted):
    lag = unzipped("lag")
    if extracted != "whole":   # as FMPy's simulate_fmu extracts: the slave's registered variables serve
        lag = shutil.copytree(lag, tmp_path / "lag")
        (lag / "modelDescription.xml").unlink()
    r = _run([hosts["strict"], lag])
    assert r.returncode == 0, r.stdout + r.stderr
    status = dict(ln[6:].split(" -> ") for ln in r.stdout.splitlines() if ln.startswith("check ") and " -> " in ln)
    ok = {"setReal-T-when-instantiated", "setupExperiment", "enterInitializationMode", "exitInitializationMode",
          "setReal-u", "getReal-y", "terminate"}
    assert {k for k, v in status.items() if v == "0"} == ok
    assert all(v == "3" for k, v in status.items() if k not in ok), status       # fmi2Error
    assert "check getReal-unknown-5-to-63 errors 59" in r.stdout
    for message in ("fmi2DoStep is not allowed in state instantiated",
                    "fmi2GetReal is not allowed in state instantiated",
                    "fmi2ExitInitializationMode is not allowed in state instantiated",
                    "fmi2SetupExperiment is not allowed in state step complete",
                    "fmi2GetReal: value reference 5 (unit) is of type String, not Real",
                    "fmi2GetReal: value reference 6 is not a variable of this FMU",
                    "fmi2GetReal: value reference 63 is not a variable of this FMU",
                    "fmi2GetReal: value reference 17 is not a variable of this FMU",
                    "fmi2SetReal: value reference 99 is not a variable of this FMU",
                    "fmi2SetReal: value reference 0 (T) can be set only before fmi2ExitInitializationMode",
                    "fmi2SetReal: value reference 4 (y) cannot be set: only inputs and parameters can",
                    "fmi2GetInteger: value reference 0 (T) is of type Real, not Integer",
                    "fmi2SetBoolean: value reference 3 (u) is of type Real, not Boolean",
                    "fmi2DoStep is not allowed in state terminated"):
        assert f"log 3 logStatusError: {message}" in r.stdout, message
    # T = 0.25 set before initialisation took effect; the rejected calls changed nothing
    assert abs(float(r.stdout.split("y(1.0) = ")[1].split()[0]) - (1 - math.exp(-4))) <= EXACT_ZOH


def _without_recorded_python(unzipped, tmp_path: Path) -> Path:
    lag = shutil.copytree(unzipped("lag"), tmp_path / "lag")
    (lag / "resources" / "export_python.txt").write_text("/nonexistent/bin/python3\n")
    return lag


def test_no_python_found_gives_null_and_one_fatal_message_saying_what_was_looked_for(hosts, unzipped, tmp_path):
    lag = _without_recorded_python(unzipped, tmp_path)
    r = _run([hosts["host"], lag, "lag"], env=_env(path=str(tmp_path / "no-such-bin")))
    assert r.returncode == 4, r.stdout + r.stderr          # fmi2Instantiate returned NULL, no crash
    logs = [ln for ln in r.stdout.splitlines() if ln.startswith("log ")]
    assert len(logs) == 1 and logs[0].startswith("log 4 logStatusFatal: no usable Python found"), logs
    for what in ("MARINE_FMU_PYTHON: not set", "the build's interpreter /nonexistent/bin/python3: not found",
                 "PYTHONHOME: not set", f"python3 on PATH ({tmp_path / 'no-such-bin'}): none"):
        assert what in logs[0], what


def test_pythonhome_and_path_are_tried_after_the_recorded_interpreter(hosts, unzipped, tmp_path):
    lag = _without_recorded_python(unzipped, tmp_path)
    r = _run([hosts["host"], lag, "lag"])                  # the venv's python3 first on PATH
    assert r.returncode == 0, r.stdout + r.stderr
    home = Path(sys.base_prefix)
    if not (home / "bin" / "python3").is_file():
        pytest.skip(f"no {home}/bin/python3 for PYTHONHOME")
    # PYTHONHOME of the base interpreter plus PYTHONPATH for the venv's packages, nothing on PATH
    site = next(p for p in sys.path if p.endswith("site-packages") and p.startswith(sys.prefix))
    r = _run([hosts["host"], lag, "lag"], env=_env(path="/nonexistent", PYTHONHOME=str(home), PYTHONPATH=site))
    assert r.returncode == 0, r.stdout + r.stderr


def test_marine_fmu_python_chooses_the_interpreter_and_a_python_without_numpy_is_named(hosts, unzipped, tmp_path):
    bare = tmp_path / "bare"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(bare)], check=True, capture_output=True)
    r = _run([hosts["host"], unzipped("lag"), "lag"], env=_env(MARINE_FMU_PYTHON=str(bare / "bin" / "python3")))
    assert r.returncode == 4, r.stdout + r.stderr
    assert "log 4 logStatusFatal: fmi2Instantiate: cannot create the slave" in r.stdout
    assert "No module named 'numpy'" in r.stdout
    r = _run([hosts["host"], unzipped("lag"), "lag"], env=_env(MARINE_FMU_PYTHON="/nonexistent/python3"))
    assert r.returncode == 4
    assert "MARINE_FMU_PYTHON=/nonexistent/python3: /nonexistent/python3 does not run" in r.stdout
    assert "when set, it is the only interpreter tried" in r.stdout


# ---- libcosim's C library --------------------------------------------------------------------

def _libcosimc() -> Path:
    spec = importlib.util.find_spec("libcosimpy")
    lib = Path(spec.origin).parent / "libcosimc" / "libcosimc.so" if spec and spec.origin else None
    if lib is None or not lib.is_file():
        pytest.skip("needs libcosimpy's libcosimc.so (the exchange extra, Python >= 3.11)")
    return lib


@pytest.fixture(scope="module")
def cosim_host(tmp_path_factory) -> Path:
    lib = _libcosimc()
    exe = tmp_path_factory.mktemp("cosim") / "cosim_host"
    return _gcc("cosim_host.c", exe, f"-L{lib.parent}", "-l:libcosimc.so", f"-Wl,-rpath,{lib.parent}")


def _cosim(cosim_host: Path, config: Path, steps: int, names: list[str]) -> dict[str, np.ndarray]:
    r = _run([cosim_host, config, steps, *names], timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    rows = [ln.split()[1:] for ln in r.stdout.splitlines() if ln.startswith("step ")]
    assert len(rows) == steps and r.stdout.rstrip().endswith("done")
    data = np.array(rows, dtype=float)
    return {"step": data[:, 0].astype(int), **{n: data[:, 1 + k] for k, n in enumerate(names)}}


def test_libcosims_c_library_runs_our_osp_export_of_the_demo_like_our_jacobi_run(fmus_built, cosim_host, tmp_path):
    from orchestration import run_scenario
    from orchestration.cli import main

    demo = tmp_path / "lag_loop.toml"
    demo.write_text(DEMO.read_text().replace("interval = 10", "interval = 1"))
    assert main(["export-osp", str(demo), str(tmp_path / "osp")]) == 0
    names = ["ref.y", "ctrl.y", "sat.y", "sat.delta", "plant.y"]
    lc = _cosim(cosim_host, tmp_path / "osp" / "OspSystemStructure.xml", 5000, names)
    ours = run_scenario(demo, algorithm="jacobi")
    assert ours.ok, ours.error
    for name in names:
        np.testing.assert_allclose(lc[name], ours.signal(name)[lc["step"]], rtol=0, atol=LIBCOSIM_VS_JACOBI,
                                   err_msg=name)
    assert lc["plant.y"][-1] == pytest.approx(0.8, abs=1e-3) and lc["sat.y"].max() == 2.0


def test_libcosims_c_library_runs_our_osp_export_of_auv_case1_like_our_jacobi_run(fmus_built, cosim_host, tmp_path):
    from orchestration import run_scenario
    from orchestration.exchange.osp_write import export_osp

    config = export_osp(AUV, tmp_path / "auv", stop=1.0)
    names = ["plant.b[1]", "plant.xi_meas[4]", "ctrl.tau_c[1]", "sat.y[4]", "obs.delta_hat[2]"]
    lc = _cosim(cosim_host, config, 100, names)
    ours = run_scenario(AUV, stop=1.0, algorithm="jacobi")
    assert ours.ok, ours.error
    rows = np.rint(ours.time / 0.01).astype(int)
    for name in names:
        mine = dict(zip(rows, ours.signal(name)))
        np.testing.assert_allclose(lc[name], [mine[k] for k in lc["step"]], rtol=0, atol=AUV_VS_LIBCOSIM,
                                   err_msg=name)


# ---- the Python API ends without exit_process ----------------------------------------------------

def test_a_script_that_runs_a_scenario_and_simply_ends_exits_0_twenty_times_of_twenty(fmus_built, tmp_path):
    script = tmp_path / "run.py"
    script.write_text("import sys\nfrom orchestration import run_scenario\n"
                      "r = run_scenario(sys.argv[1], stop=0.5)\nassert r.ok, r.error\nprint('ran', len(r.time))\n")
    codes = []
    t0 = time.perf_counter()
    for _ in range(20):
        r = subprocess.run([sys.executable, str(script), str(DEMO)], capture_output=True, text=True,
                           cwd=PROJECT, timeout=300)
        codes.append(r.returncode)
        assert "ran " in r.stdout, r.stdout + r.stderr
    assert codes == [0] * 20, (codes, time.perf_counter() - t0)
