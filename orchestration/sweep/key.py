"""What identifies a run's results: the run key (resume, skip, re-evaluate) and the code fingerprint.

A run's key is a fingerprint of everything that determines its table: the scenario file's contents,
the overrides, the stop time, no_fmi and the fingerprint of the sources of the blocks it runs. A
sweep started again finds a run already done by its key (``runs/<key>.json``), also after the grid
was extended.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from orchestration.paths import PROJECT


def code_hash(scenario: Path | None = None) -> str:
    """The fingerprint of the code a run's results depend on.

    With ``scenario``: the source hash of each block it runs (:mod:`components.provenance`; a
    component given as a path to another FMU counts with that file's digest), part of every run
    key, so an edit to one seed's blocks leaves the other seeds' runs done. Without: the whole
    components package, what a runner process must match before it is given a run (a worker on
    another checkout would compute other numbers)."""
    from components import source_hash

    if scenario is None:
        return source_hash()
    from components.provenance import block_source_hash
    from components.registry import block_paths
    from orchestration.master.scenario import load_raw

    paths, scen = block_paths(), load_raw(scenario, [])

    def one(c) -> str:
        if c.registry_name:
            return block_source_hash(paths[c.registry_name].split(":")[0])
        return file_digest(c.path) if c.path is not None and c.path.is_file() else c.fmu

    return digest({c.name: one(c) for c in (scen.components.values() if scen is not None else ())})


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
