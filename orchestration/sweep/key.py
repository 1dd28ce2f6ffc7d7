"""What identifies a run's results: the run key (resume, skip, re-evaluate) and the code fingerprint.

A run's key is a fingerprint of everything that determines its table: the scenario file's contents,
the overrides, the stop time, no_fmi and the fingerprint of the block sources. A sweep started
again finds a run already done by its key (``runs/<key>.json``), also after the grid was extended.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from orchestration.master.scenario import PROJECT


def code_hash() -> str:
    """The fingerprint of the block sources a run's results depend on.

    Part of every run key, and what a runner process must match before it is given a run (a
    worker on another checkout would compute other numbers)."""
    from components import source_hash

    return source_hash()


def digest(obj: Any) -> str:
    """16 hex digits of the SHA-256 of ``obj`` as canonical JSON."""
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:16]


def file_digest(path: Path) -> str:
    """16 hex digits of the SHA-256 of a file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def scenario_ref(path: Path) -> str:
    """How a worker finds the scenario: relative to its own checkout when inside the project."""
    rp = path.resolve()
    try:
        return rp.relative_to(PROJECT.resolve()).as_posix()
    except ValueError:
        return str(rp)


def run_key(scenario: Path, scenario_sha: str, params: dict, stop: float | None, no_fmi: bool,
            code: str) -> str:
    """The key of one run: ``params`` are the varied values ("stop" among them when it varies),
    ``stop`` the run's stop time, ``code`` the :func:`code_hash` of the sweep."""
    return digest({"scenario": scenario_ref(scenario), "scenario_sha": scenario_sha,
                   "overrides": {k: v for k, v in params.items() if k != "stop"}, "stop": stop,
                   "no_fmi": no_fmi, "components": code})
