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
#: Further ``components`` folders a data file may be found in: those of the FMUs of this package's
#: own bundle that instantiated in this process (components.fmu.core registers them).
_DATA_ROOTS: list[Path] = []


def data_path(relative: str) -> Path:
    """The data file ``relative`` (a path under ``components/``, e.g. ``"helideck/data/supply.mat"``).

    In a checkout every data file is here. An FMU carries only the data files of its block
    (``Block.DATA_FILES``), and a host runs one copy of this package for all our FMUs (the first
    one loaded, PythonFMU defect B (docs/fmi-notes.md)): a file that copy lacks is taken from the
    first FMU of the same build that has it. Returns the path in this package when no copy has it.
    """
    for root in (_ROOT, *_DATA_ROOTS):
        path = root / relative
        if path.exists():
            return path
    return _ROOT / relative


def add_data_root(root: Path) -> None:
    """Let :func:`data_path` look in ``root`` too (an FMU's ``resources/components`` of the same bundle)."""
    root = Path(root).resolve()
    if root != _ROOT and root not in _DATA_ROOTS:
        _DATA_ROOTS.append(root)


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
