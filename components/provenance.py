"""Which files of ``components/`` a block runs, and their hash (one per block, not one per package).

An FMU bundles the whole package's code (and the data files its block declares) but runs only what
its block's module imports, so that is what its build hash covers: the block's module, the FMU face module, everything either imports from
``components`` (transitively, ``import`` and ``from`` statements anywhere in a file, relative ones
included), every package ``__init__.py`` on the way (Python runs them on import), and the data
files of those packages (non-Python files outside their subpackages, e.g. ``helideck/data``).
The imports are found statically with :mod:`ast`, so nothing is imported to hash it. An edit to
the helideck then changes the hash of the helideck blocks only, and the AUV's FMUs stay valid.
"""
from __future__ import annotations

import ast
import os
from pathlib import Path

__all__ = ["block_files", "block_source_hash", "bundle_hash", "loaded_bundle", "BUNDLE_STAMP", "FMI2_FACE",
           "FMI3_FACE", "PACKAGE_ROOT"]

PACKAGE = "components"
FMI2_FACE = "components.fmu.face"
FMI3_FACE = "components.fmu.face3"
_ROOT = Path(__file__).resolve().parent
PACKAGE_ROOT = _ROOT          # the components package this process loaded
_HASHES: dict[tuple, str] = {}
#: The file in an FMU's ``resources/components`` that says which build its bundle comes from:
#: ``{"bundle": bundle_hash, "fmu": block name}`` (written by orchestration.build, absent in a checkout).
BUNDLE_STAMP = "_bundle.json"


def _module_file(name: str, root: Path) -> Path | None:
    """The file of module ``name`` under ``root`` (the ``components`` folder); None if not ours."""
    parts = name.split(".")
    if parts[0] != PACKAGE:
        return None
    base = root.joinpath(*parts[1:])
    for path in (base / "__init__.py", base.with_suffix(".py")):
        if path.is_file():
            return path
    return None


_PARSED: dict[tuple[str, str], tuple[bytes, set[str]]] = {}


def _statements(body):
    """Every statement in ``body`` and in the blocks nested in it (expressions are not visited:
    an import is a statement, at module level or inside a def, class, if, try or with)."""
    for node in body:
        yield node
        for field in ("body", "orelse", "finalbody", "handlers", "cases"):
            inner = getattr(node, field, None)
            if inner:
                yield from _statements(inner)


def _imported_names(path: Path, name: str) -> set[str]:
    """Every module name the file of module ``name`` may import (some are attributes, not modules).

    Remembered per file content, so the files every block shares are parsed once per process."""
    source = path.read_bytes()
    cached = _PARSED.get((str(path), name))
    if cached is not None and cached[0] == source:
        return cached[1]
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in _statements(ast.parse(source, filename=str(path)).body):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join(anchor + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            out.add(base)
            out.update(f"{base}.{alias.name}" for alias in node.names)
    _PARSED[(str(path), name)] = (source, out)
    return out


def _data_files(package_dir: Path) -> list[Path]:
    """Non-Python files of a package that lie outside its subpackages (caches excluded)."""
    out: list[Path] = []
    for folder, dirs, names in os.walk(package_dir):
        # a subpackage counts only if it is imported; caches never
        dirs[:] = sorted(d for d in dirs
                         if d != "__pycache__" and not os.path.isfile(os.path.join(folder, d, "__init__.py")))
        # the bundle stamp says which build a copy is from; it is not code the block runs
        out.extend(Path(folder) / n for n in names if not n.endswith((".py", ".pyc", ".pyo")) and n != BUNDLE_STAMP)
    return out


def block_files(module: str, face: str | None = FMI2_FACE, root: Path | None = None) -> list[Path]:
    """The files that importing ``module`` (and the face module ``face``) executes or reads, sorted.

    ``module`` is a dotted name such as ``"components.auv.plant"``; ``root`` is the ``components``
    folder to look in (default: this package's). Raises ValueError when ``module`` is not in it.
    """
    root = Path(root).resolve() if root is not None else _ROOT
    if _module_file(module, root) is None:
        raise ValueError(f"expected a module of the components package under {root}, got {module!r}")
    files: dict[str, Path] = {}
    todo = [module] + ([face] if face else [])
    while todo:
        name = todo.pop()
        parts = name.split(".")
        for i in range(1, len(parts) + 1):    # the packages on the way run too
            prefix = ".".join(parts[:i])
            if prefix in files:
                continue
            path = _module_file(prefix, root)
            if path is None:
                continue
            files[prefix] = path
            todo.extend(_imported_names(path, prefix))
    out = set(files.values())
    for path in list(out):
        if path.name == "__init__.py":
            out.update(_data_files(path.parent))
    return sorted(out)


def block_source_hash(module: str, face: str | None = FMI2_FACE, root: Path | None = None,
                      fresh: bool = False) -> str:
    """SHA-256 (first 16 hex digits) over :func:`block_files`: their paths and contents.

    Memoised per process (``fresh=True`` reads the files again): the hash stands for the code this
    process loaded, so an edit on disk during a run (a sweep, a test session) does not make later
    instantiations refuse.
    """
    root = Path(root).resolve() if root is not None else _ROOT
    key = (root, module, face)
    if key in _HASHES and not fresh:
        return _HASHES[key]
    from components import files_digest

    _HASHES[key] = files_digest(block_files(module, face, root), root)
    return _HASHES[key]


def user_block_hash(file: Path, face: str | None = FMI2_FACE, root: Path | None = None) -> str:
    """The build hash of a user's block file (docs/user-blocks.md): its own bytes and the files
    of ``components`` it and the face import (as :func:`block_source_hash` covers them)."""
    import hashlib

    root = Path(root).resolve() if root is not None else _ROOT
    file = Path(file)
    names = sorted(n for n in _imported_names(file, file.stem) if n.split(".")[0] == PACKAGE)
    files: set[Path] = set(block_files(face, None, root)) if face else set()
    for name in names:
        if _module_file(name, root) is not None:
            files.update(block_files(name, None, root))
    from components import files_digest

    digest = hashlib.sha256(file.read_bytes()).hexdigest()
    return hashlib.sha256((digest + files_digest(sorted(files), root)).encode()).hexdigest()[:16]


_LOADED: list[dict | None] = []


def bundle_hash(root: Path) -> str:
    """The version of a whole ``components`` tree (every file, code and data, caches and the stamp
    excluded): FMUs with the same bundle hash were built from the same sources, so any one's copy of
    the package runs every block of the others as it was built (PythonFMU defect B)."""
    from components import files_digest

    root = Path(root).resolve()
    files = sorted(p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts
                   and not p.name.endswith((".pyc", ".pyo")) and p != root / BUNDLE_STAMP)
    return files_digest(files, root)


def loaded_bundle() -> dict | None:
    """The stamp of the ``components`` package this process runs (an FMU's copy, the first one a
    host loaded), read once; None for a checkout or an installed package (no stamp)."""
    if not _LOADED:
        import json

        try:
            stamp = json.loads((_ROOT / BUNDLE_STAMP).read_text(encoding="utf-8"))
            _LOADED.append(stamp if isinstance(stamp, dict) and isinstance(stamp.get("bundle"), str) else None)
        except (OSError, ValueError):
            _LOADED.append(None)
    return _LOADED[0]
