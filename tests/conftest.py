"""Shared fixtures: the built FMUs (built once, under a lock so pytest-xdist workers share them)."""
from __future__ import annotations

import fcntl
from pathlib import Path

import pytest

PROJECT = Path(__file__).resolve().parent.parent
FMU_DIR = PROJECT / "fmus"


@pytest.fixture(scope="session")
def fmus_built() -> Path:
    """fmus/ with every registered block built from the current source (rebuilt when stale)."""
    from orchestration.build import build

    FMU_DIR.mkdir(exist_ok=True)
    with open(FMU_DIR / ".build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            build(FMU_DIR, quiet=True)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
    return FMU_DIR


_EXIT_STATUS = {"code": 0}


def pytest_sessionfinish(session, exitstatus):
    _EXIT_STATUS["code"] = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    """Leave without native destructors once FMU libraries are loaded (see
    orchestration.master.execution.exit_process): an abort at exit must not fail a green run. Only in
    the process that ran the tests (a single process or an xdist worker), after all reporting."""
    from orchestration.master.execution import exit_process

    if hasattr(config, "workerinput"):
        return  # an xdist worker: let it end normally, the controller has its results already
    exit_process(_EXIT_STATUS["code"])


@pytest.fixture(params=["c", "python"])
def loop(request, monkeypatch) -> str:
    """Runs the test once with each tick loop (MARINE_FMU_LOOP): the C executor and the Python loop."""
    monkeypatch.setenv("MARINE_FMU_LOOP", request.param)
    return request.param
