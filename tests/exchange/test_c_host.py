"""What a non-Python host needs to run our FMUs (docs/fmi-notes.md, defect F), measured with a C importer.

``c/host.c`` is the smallest FMI 2.0 importer a C/C++ tool has: dlopen the FMU's
``binaries/linux64/<id>.so``, instantiate, initialise, step, read, free. These tests pin what the
section "What a host needs to run our FMUs" of docs/exchange.md says:

* the binary does not link libpython: without it, ``dlopen(RTLD_NOW)`` fails on an undefined
  ``_Py...`` symbol (a host that dlopens lazily dies at the first call instead);
* with libpython preloaded, the embedded interpreter takes the first ``python3`` on ``PATH`` as
  its home (or ``PYTHONHOME``) and needs numpy importable there; otherwise instantiation fails with
  a Fatal log message naming the missing module;
* a block's own error reaches the host's logger as an Error-status message with the reason;
* the process may abort at exit (glibc heap corruption in the interpreter's teardown once numpy is
  loaded: measured 5 of 5 runs with ``lag.fmu``, after every FMI call had succeeded); a host that
  ends with ``_exit`` after freeing its instances (``--quick-exit`` here) exits cleanly.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from orchestration.fmi.archive import safe_extract

from .cfmu import C_DIR, fmi_headers

pytestmark = pytest.mark.fmu
EXACT_ZOH = 1e-15      # the lag's exact discretisation, 100 steps: y(1) = 1 - exp(-1/T)


def _libpython() -> Path | None:
    """The shared libpython of the interpreter running the tests (None for a static build)."""
    name = sysconfig.get_config_var("LDLIBRARY") or ""
    if ".so" not in name:
        return None
    for d in (sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LIBPL")):
        if d and (Path(d) / name).is_file():
            return Path(d) / name
    return None


LIBPYTHON = _libpython()


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    if shutil.which("gcc") is None:
        pytest.skip("needs gcc to compile the C host")
    exe = tmp_path_factory.mktemp("host") / "host"
    subprocess.run(["gcc", "-O1", "-Wall", f"-I{fmi_headers()}", "-o", str(exe), str(C_DIR / "host.c"), "-ldl"],
                   check=True, capture_output=True)
    return exe


@pytest.fixture(scope="module")
def lag_dir(fmus_built, tmp_path_factory) -> Path:
    return safe_extract(fmus_built / "lag.fmu", tmp_path_factory.mktemp("lag") / "lag")


def _run(host: Path, lag_dir: Path, *args: str, path: str, preload: bool = True, **env) -> subprocess.CompletedProcess:
    e = {"PATH": path, "HOME": os.environ.get("HOME", "/tmp")}
    if preload:
        if LIBPYTHON is None:
            pytest.skip(f"this Python ({sys.executable}) has no shared libpython to preload")
        e["LD_PRELOAD"] = str(LIBPYTHON)
    e.update(env)
    return subprocess.run([str(host), str(lag_dir), "lag", *args], capture_output=True, text=True, env=e, timeout=120)


VENV_PATH = f"{Path(sys.executable).parent}:/usr/bin:/bin"


def test_without_libpython_dlopen_fails_on_an_undefined_python_symbol(host, lag_dir):
    r = _run(host, lag_dir, path=VENV_PATH, preload=False)
    assert r.returncode == 3
    assert "dlopen failed" in r.stdout and "undefined symbol: " in r.stdout and "Py" in r.stdout.split("undefined symbol: ")[1]


def test_with_libpython_and_the_projects_python_first_on_path_it_runs(host, lag_dir):
    r = _run(host, lag_dir, "0.5", "--quick-exit", path=VENV_PATH)
    assert r.returncode == 0, r.stdout + r.stderr
    y = float(r.stdout.split("y(1.0) = ")[1].split()[0])
    assert abs(y - (1 - 2.718281828459045 ** -2)) <= EXACT_ZOH


def test_a_block_error_reaches_the_hosts_logger_with_its_reason(host, lag_dir):
    r = _run(host, lag_dir, "-1", "--quick-exit", path=VENV_PATH)
    assert r.returncode == 5
    assert "log 3 logStatusError: invalid parameters at t = 0 s" in r.stdout
    assert "T: expected a finite time constant > 0 s, got -1.0" in r.stdout


def test_a_python_without_numpy_first_on_path_fails_at_instantiation_naming_numpy(host, lag_dir, tmp_path):
    bare = tmp_path / "bare"
    # a venv of the same interpreter without the project's packages (no pip: fast)
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(bare)], check=True, capture_output=True)
    r = _run(host, lag_dir, "--quick-exit", path=f"{bare / 'bin'}:/usr/bin:/bin")
    assert r.returncode == 4, r.stdout + r.stderr
    assert "Fatal py exception" in r.stdout and "No module named 'numpy'" in r.stdout
