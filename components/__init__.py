"""Marine vehicle control blocks: FMI-free maths (plants, controllers, observers, sources).

Subpackages: ``core`` (block contract, integrators), ``generic`` (saturation, lag, gain/sum,
sources), ``auv`` (seed 000), ``helideck`` (seed 001), ``mpc`` (seed 002), ``fmu`` (the thin
PythonFMU faces; the only place that imports pythonfmu). ``provenance`` finds the files a block
runs and hashes them (the build hash of its FMU).
"""
from __future__ import annotations

import hashlib
from importlib import metadata
from pathlib import Path

#: The distribution whose metadata holds the version (pyproject.toml's [project] name and version,
#: the one place the version is written).
DISTRIBUTION = "marine-fmu"
try:
    __version__ = metadata.version(DISTRIBUTION)
except metadata.PackageNotFoundError:   # not installed: an FMU's copy of this package on a foreign host
    __version__ = "0+unknown"

_ROOT = Path(__file__).resolve().parent
_HASHES: dict[Path, str] = {}


def source_hash(root: Path | None = None, fresh: bool = False) -> str:
    """SHA-256 (first 16 hex digits) over the whole package's .py files, paths and contents.

    The version of the package as a whole (sweep workers compare theirs with the driver's). An
    FMU carries the hash of its own block's files instead (:mod:`components.provenance`), compared
    at instantiation so that FMUs built from different versions of that code are refused rather
    than silently sharing one copy of it in ``sys.modules`` (PythonFMU defect B (docs/fmi-notes.md)).
    """
    root = (Path(root) if root is not None else _ROOT).resolve()
    # Memoised per process: the hash stands for the code this process loaded, so an edit on disk
    # during a run (a sweep, a test session) does not make later instantiations refuse.
    if root in _HASHES and not fresh:
        return _HASHES[root]
    files = [p for p in sorted(root.rglob("*.py")) if "__pycache__" not in p.parts]
    _HASHES[root] = files_digest(files, root)
    return _HASHES[root]


def files_digest(files, root: Path) -> str:
    """16 hex digits of sha256 over each file's path (relative to ``root``) and bytes, in the
    given order: the one digest of the package hash and of the per-block hashes (provenance)."""
    h = hashlib.sha256()
    for path in files:
        h.update(path.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()[:16]
