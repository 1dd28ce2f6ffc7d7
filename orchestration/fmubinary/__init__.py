"""Our own export libraries for PythonFMU FMUs (``fmi2_export.c``, and ``fmi3_export.c`` for the
pythonfmu3 FMI 3.0 variants; both include ``pyembed.h``), compiled here and put into every FMU
``make fmus`` and ``--fmi3`` pack, in the place of PythonFMU's binary (docs/fmi-notes.md, "Our export library").

``pythonfmu build`` still packs the FMU (the slave class, the model description, the bundled
``pythonfmu`` and ``components``); :func:`install` then replaces ``binaries/linux64/<id>.so``
(FMI 3.0: ``binaries/x86_64-linux/<id>.so``) with
the library compiled by :func:`compile_library` and records the building interpreter in
``resources/export_python.txt`` (the first place the library looks for a Python when the host has
none). Without a C compiler the FMU keeps PythonFMU's own binary: :func:`compile_library` says why,
once per build; ``MARINE_FMU_REQUIRE_C=1`` (set by CI) makes that an error instead.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: per FMI version: the library's source; both include COMMON (finding, loading and ending Python)
SOURCES = {2: HERE / "fmi2_export.c", 3: HERE / "fmi3_export.c"}
SOURCE = SOURCES[2]
COMMON = HERE / "pyembed.h"
#: where each FMI version keeps the Linux x86-64 binary in the archive
BINARY_DIRS = {2: "binaries/linux64/", 3: "binaries/x86_64-linux/"}
#: written into every FMU: the interpreter that built it (tried when the host runs no Python)
PYTHON_FILE = "resources/export_python.txt"
CFLAGS = ["-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wno-format-truncation"]


class ExportLibraryError(RuntimeError):
    """The export library is required (MARINE_FMU_REQUIRE_C=1) but cannot be compiled."""


def required() -> bool:
    return os.environ.get("MARINE_FMU_REQUIRE_C", "") not in ("", "0")


def _headers(version: int = 2) -> Path:
    import fmpy

    d = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (d / f"fmi{version}Functions.h").is_file():
        raise FileNotFoundError(f"no FMI {version}.0 headers (fmi{version}Functions.h) in {d}")
    return d


def compile_library(build_dir: Path, version: int = 2) -> tuple[Path | None, str]:
    """(the compiled library, "") or (None, why not). The library is cached under ``build_dir``
    by the hash of its source and flags, so an unchanged source is compiled once."""
    cc = os.environ.get("CC")
    if cc and not shutil.which(cc):
        return None, f"the C compiler $CC={cc} is not found"
    cc = cc or shutil.which("gcc") or shutil.which("cc")
    if not cc:
        return None, "no C compiler (gcc or cc on PATH, or $CC) found"
    try:
        headers = _headers(version)
    except (ImportError, FileNotFoundError) as exc:
        return None, str(exc)
    source = SOURCES[version]
    digest = hashlib.sha256(source.read_bytes() + COMMON.read_bytes() + " ".join(CFLAGS).encode()).hexdigest()[:16]
    out = Path(build_dir) / "fmubinary" / f"marine_fmi{version}_{digest}.so"
    if out.is_file():
        return out, ""
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(f".{os.getpid()}.tmp")
    r = subprocess.run([cc, *CFLAGS, f"-I{headers}", "-o", str(tmp), str(source), "-ldl", "-lpthread"],
                       capture_output=True, text=True)
    if r.returncode != 0:
        tmp.unlink(missing_ok=True)
        return None, f"{cc} failed on {source.name}: {r.stderr.strip()[:2000]}"
    os.replace(tmp, out)
    return out, ""


def library_for_build(build_dir: Path, quiet: bool = False, version: int = 2) -> Path | None:
    """The library to install, or None (PythonFMU's binary stays) after saying why once;
    raises :class:`ExportLibraryError` when MARINE_FMU_REQUIRE_C is set and it cannot be had."""
    lib, why = compile_library(build_dir, version)
    if lib is None:
        if required():
            raise ExportLibraryError(f"MARINE_FMU_REQUIRE_C is set but the export library cannot be built: {why}")
        if not quiet:
            print(f"fmus: keeping {'PythonFMU' if version == 2 else 'pythonfmu3'}'s own binary ({why}); such FMUs need libpython preloaded "
                  "in a non-Python host (docs/exchange.md)", file=sys.stderr)
    return lib


def _linux_binaries(names: list[str]) -> list[str]:
    """The archive's Linux x86-64 shared libraries (FMI 2.0 or FMI 3.0 layout)."""
    return [n for n in names if n.endswith(".so") and any(n.startswith(d) for d in BINARY_DIRS.values())]


def install(fmu: Path, lib: Path, python: str | None = None) -> None:
    """Put ``lib`` in place of the FMU's Linux binary and record ``python`` (default: this
    interpreter) in ``resources/export_python.txt``; the rest of the archive is copied as it is."""
    fmu = Path(fmu)
    data = Path(lib).read_bytes()
    python = python or sys.executable
    tmp = fmu.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
        binaries = _linux_binaries(src.namelist())
        if len(binaries) != 1:
            raise ValueError(f"{fmu}: expected one binaries/linux64/*.so (FMI 2.0) or "
                             f"binaries/x86_64-linux/*.so (FMI 3.0), found {binaries}")
        for info in src.infolist():
            if info.filename == PYTHON_FILE:
                continue
            if info.filename == binaries[0]:
                zi = zipfile.ZipInfo(info.filename, date_time=info.date_time)
                zi.external_attr = 0o755 << 16
                zi.compress_type = zipfile.ZIP_DEFLATED
                dst.writestr(zi, data)
            else:
                dst.writestr(info, src.read(info.filename))
        dst.writestr(PYTHON_FILE, python + "\n")
    os.replace(tmp, fmu)


def installed(fmu: Path, lib: Path | None) -> bool:
    """Does the FMU carry ``lib`` as its Linux binary (or, with ``lib`` None, not ours)?"""
    try:
        with zipfile.ZipFile(fmu) as z:
            binaries = _linux_binaries(z.namelist())
            if len(binaries) != 1:
                return False
            ours = PYTHON_FILE in z.namelist()
            if lib is None:
                return not ours
            return ours and z.read(binaries[0]) == Path(lib).read_bytes()
    except (OSError, zipfile.BadZipFile):
        return False
