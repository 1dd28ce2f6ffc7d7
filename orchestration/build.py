"""Build every registered block as an FMI 2.0 co-simulation FMU with PythonFMU (``make fmus``).

For each block in :mod:`components.registry` this writes a three-line face module
``mfmu_<name>.py`` (unique module name, PythonFMU defect B (docs/fmi-notes.md)) and packs it with the
code of the ``components`` package, the data files its block declares (``Block.DATA_FILES``) and the
bundle stamp (``components/_bundle.json``) into ``fmus/<name>.fmu``. The face carries the block's
source hash (the files its module and the face import from ``components``,
:mod:`components.provenance`) and the bundle hash (the whole tree). An FMU whose face already
matches is left alone; one whose block's code changed is rebuilt; one that runs the same block code
but carries another build's copy is rebundled (its resources rewritten, model description and
binaries kept). So after an edit every FMU carries the same bundle (a host loads the package once for
all of them), and after no change nothing is written.
Beside every FMU goes its ``<name>_OspModelDescription.xml`` (the Open Simulation Platform's
typed variable groups of its vector ports: a wrench is a Force and a Torque).

Usage: ``python -m orchestration.build [--out fmus] [--only NAME ...] [--force]``; ``... FILE.py ...``
builds the user's block files (docs/user-blocks.md);
``--fmi3 NAME ...`` builds those blocks as FMI 3.0 FMUs instead (pythonfmu3, ``components/fmu/face3.py``).
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
import time
from pathlib import Path

from components.registry import UserBlockError
from orchestration import fmubinary
from orchestration.errors import EXIT_OK, EXIT_USAGE, UsageError, closest
from orchestration.faces import FACE3_TEMPLATE, face_bundle, face_source, read_face, write_bundle
from orchestration.files import replacing
from orchestration.paths import FMU_DIR, PROJECT



def _ignore(_dir, names):
    return [n for n in names if n == "__pycache__" or n.endswith((".pyc", ".pyo"))]


def stage_components(build_dir: Path, source: Path | None = None) -> Path:
    """A clean copy of the components package ``source`` (default: the checkout's; no caches) under
    ``build_dir/stage``."""
    stage = build_dir / "stage"
    if stage.exists():
        shutil.rmtree(stage)
    stage.mkdir(parents=True)
    shutil.copytree(Path(source) if source else PROJECT / "components", stage / "components", ignore=_ignore)
    return stage


def _built_face(fmu: Path, name: str) -> str | None:
    """The text of block ``name``'s face module in ``fmu`` (None if it has none or another's)."""
    found = read_face(fmu)
    return found[2] if found is not None and found[:2] == ("mfmu", name) else None


def _out_folder(out_dir: Path | None) -> Path:
    """The folder the FMUs go to (default fmus/), created; one that cannot take them is a UsageError."""
    from orchestration.master.checks import output_dir_problems

    out_dir = Path(out_dir) if out_dir else FMU_DIR
    problems = output_dir_problems(out_dir, "--out")
    if problems:
        raise UsageError(problems[0])
    return out_dir


def _known(names: list[str], paths: dict[str, str]) -> None:
    """Refuses names that are not registered blocks, with the closest ones and the list."""
    unknown = [n for n in names if n not in paths]
    if unknown:
        close = sorted({c for n in unknown for c in closest(n, paths)})
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise UsageError(f"unknown block(s) {', '.join(unknown)}{hint}; available: {', '.join(sorted(paths))}")


def _refuse_name_clashes(paths: dict[str, str]) -> None:
    """A UsageError naming every block (of ``paths``) two of whose variables share a name, before
    anything is built: its FMU's model description would declare that name twice."""
    import importlib

    from components.core.block import name_clashes

    found = []
    for name, path in sorted(paths.items()):
        module, cls = path.split(":")
        found += [f"{name} ({path}): {clash}" for clash in name_clashes(getattr(importlib.import_module(module), cls))]
    if found:
        raise UsageError(f"cannot build: an FMU variable name would be declared twice in {'; '.join(found)}; rename "
                         f"the parameter or the port (a port's name is its FMU variables' name, x or x[1], x[2]...)")


def data_files(path: str) -> tuple[str, ...]:
    """The data files (Block.DATA_FILES) of the block ``"module:Class"``, which its FMU bundles."""
    import importlib

    module, cls = path.split(":")
    return tuple(getattr(importlib.import_module(module), cls).DATA_FILES)


def _plan(out_dir: Path, paths: dict[str, str], faces: dict[str, str], hashes: dict[str, str],
          force: bool, lib) -> tuple[list[str], list[str]]:
    """(to build, to rebundle): an FMU is rebuilt when its block's code changed (or its binary is not
    ``lib``), and only rebundled (its resources rewritten) when it runs the same block code as now
    but carries another build's copy of components: every FMU then carries the same bundle."""
    full, rebundle = [], []
    for name in sorted(paths):
        fmu = out_dir / f"{name}.fmu"
        built = None if force or not fmubinary.installed(fmu, lib) else _built_face(fmu, name)
        if built == faces[name]:
            continue
        old = face_bundle(built) if built is not None else None
        if old is not None and built == face_source(name, paths[name], hashes[name], old):
            rebundle.append(name)
        else:
            full.append(name)
    return full, rebundle


def build(out_dir: Path | None = None, only: list[str] | None = None, force: bool = False,
          quiet: bool = False, source: Path | None = None) -> list[Path]:
    """Build, rebundle or skip (when up to date) the FMUs; returns the paths of the FMUs written.

    ``source`` is the components folder to bundle (default: the checkout's; the block classes, their
    ports and data files, are always this process's)."""
    from pythonfmu.builder import FmuBuilder

    from components.provenance import FMI2_FACE, block_source_hash, bundle_hash
    from components.registry import shipped_paths

    out_dir = _out_folder(out_dir)
    build_dir = PROJECT / "build"
    paths = shipped_paths()     # the user's blocks are built by build_user_fmu (docs/user-blocks.md)
    if only:
        _known(only, paths)
        paths = {n: paths[n] for n in only}
    _refuse_name_clashes(paths)
    # our export library in place of PythonFMU's binary (None: no compiler, PythonFMU's stays)
    lib = fmubinary.library_for_build(build_dir, quiet)
    # The hashes of exactly what is bundled, read from the staged copy.
    stage = stage_components(build_dir, source)
    bundle = bundle_hash(stage / "components")
    hashes = {n: block_source_hash(p.split(":")[0], FMI2_FACE, stage / "components", fresh=True)
              for n, p in paths.items()}
    faces = {n: face_source(n, p, hashes[n], bundle) for n, p in paths.items()}
    full, rebundle = _plan(out_dir, paths, faces, hashes, force, lib)
    written: list[Path] = []
    t0 = time.perf_counter()
    if full:
        written += _build_fmus(FmuBuilder, full, paths, faces, stage, out_dir, lib, bundle, quiet)
    for name in rebundle:
        fmu = out_dir / f"{name}.fmu"
        with replacing(fmu) as tmp:
            write_bundle(fmu, tmp, f"mfmu_{name}.py", faces[name], stage / "components", data_files(paths[name]),
                         {"bundle": bundle, "fmu": name})
        written.append(fmu)
    write_osp_model_descriptions(out_dir, paths)
    if not quiet:
        if written:
            print(f"fmus: built {len(full)} and rebundled {len(rebundle)} of {len(paths)} FMUs "
                  f"(bundle {bundle}) in {time.perf_counter() - t0:.1f} s")
        else:
            print(f"fmus: {len(paths)} FMUs up to date in {out_dir} (bundle {bundle})")
    return written


def _build_fmus(builder, names: list[str], paths: dict[str, str], faces: dict[str, str], stage: Path,
                out_dir: Path, lib, bundle: str, quiet: bool) -> list[Path]:
    """Build the FMUs of ``names`` with PythonFMU, then give each its bundle (code, its data, the stamp)."""
    face_dir = PROJECT / "build" / "faces"
    face_dir.mkdir(parents=True, exist_ok=True)
    written = []
    sys.path.insert(0, str(stage))
    try:
        for name in names:
            face = face_dir / f"mfmu_{name}.py"
            face.write_text(faces[name])
            fmu = out_dir / f"{name}.fmu"
            with replacing(fmu) as tmp:   # a build stopped half-way (a full disk) leaves the old FMU or none
                built = Path(builder.build_FMU(face, dest=tmp, project_files=[stage / "components"],
                                               canGetAndSetFMUstate=True, needsExecutionTool=True))
                if lib is not None:
                    fmubinary.install(built, lib)
                packed = built.with_name(built.name + ".bundle")
                write_bundle(built, packed, face.name, faces[name], stage / "components", data_files(paths[name]),
                             {"bundle": bundle, "fmu": name})
                os.replace(packed, built)
            # PythonFMU's builder imported the face to write the model description and left it in
            # sys.modules: a run of this FMU later in this process would find that module (defect B),
            # which holds the hashes of what was just bundled, perhaps another tree than the one loaded
            sys.modules.pop(face.stem, None)
            written.append(fmu)
            if not quiet:
                print(f"  built {Path(fmu).relative_to(PROJECT) if Path(fmu).is_relative_to(PROJECT) else fmu}")
    finally:
        sys.path.remove(str(stage))
    return written


def write_osp_model_descriptions(out_dir: Path, names) -> list[Path]:
    """``<name>_OspModelDescription.xml`` beside every built FMU (its vector ports as the Open
    Simulation Platform's typed variable groups), read from the FMU itself so the two agree."""
    from orchestration.formats.osp_md import write_model_description
    from orchestration.fmi.describe import read_fmu

    out = []
    for name in sorted(names):
        fmu = Path(out_dir) / f"{name}.fmu"
        if fmu.is_file():
            out.append(write_model_description(read_fmu(fmu), Path(out_dir)))
    return out




def build_fmi3(names: list[str], out_dir: Path | None = None, quiet: bool = False) -> list[Path]:
    """Build blocks as FMI 3.0 co-simulation FMUs ``<name>_fmi3.fmu`` with pythonfmu3 (optional extra).

    Same interface as the FMI 2.0 FMU of each block (``components/fmu/face3.py``). Always rebuilt:
    these are test and exchange artefacts, not part of ``make fmus``. Like ``make fmus`` it puts our
    FMI 3.0 export library (orchestration/fmubinary/fmi3_export.c) in the place of pythonfmu3's
    binary when a C compiler is at hand.
    """
    try:
        from pythonfmu3.builder import FmuBuilder
    except ImportError:
        raise UsageError("--fmi3 needs pythonfmu3: pip install .[exchange]") from None
    import json
    import tempfile

    from components.provenance import BUNDLE_STAMP, FMI3_FACE, block_source_hash, bundle_hash
    from components.registry import shipped_paths

    out_dir = _out_folder(out_dir)
    paths = shipped_paths()
    _known(names, paths)
    _refuse_name_clashes({n: paths[n] for n in names})

    lib = fmubinary.library_for_build(PROJECT / "build", quiet, version=3)

    # A private staging folder: several processes (pytest-xdist workers) may build at once.
    build_dir = Path(tempfile.mkdtemp(prefix="fmi3-", dir=PROJECT / "build" if (PROJECT / "build").is_dir() else None))
    stage = stage_components(build_dir)
    bundle = bundle_hash(stage / "components")   # the whole package and its data, as make fmus's FMUs' stamp
    faces = build_dir / "faces"
    faces.mkdir(parents=True, exist_ok=True)
    written = []
    sys.path.insert(0, str(stage))
    try:
        for name in names:
            module, cls = paths[name].split(":")
            face = faces / f"mfmu3_{name}.py"     # unique module name (PythonFMU defect B)
            src_hash = block_source_hash(module, FMI3_FACE, stage / "components", fresh=True)
            face.write_text(FACE3_TEMPLATE.format(name=name, module=module, cls=cls, hash=src_hash, bundle=bundle))
            (stage / "components" / BUNDLE_STAMP).write_text(json.dumps({"bundle": bundle, "fmu": f"{name}_fmi3"}))
            # pythonfmu3 names the file itself: built in a private folder beside, then renamed into place
            inner = Path(tempfile.mkdtemp(prefix=".fmi3-", dir=out_dir))
            try:
                built = Path(FmuBuilder.build_FMU(face, dest=inner, project_files=[stage / "components"],
                                                  canGetAndSetFMUState=True, needsExecutionTool=True,
                                                  # pythonfmu3 0.3.4 writes "false" unless told (it reuses
                                                  # the last common option's value for this one)
                                                  canHandleVariableCommunicationStepSize=True))
                if lib is not None:
                    fmubinary.install(built, lib)   # our FMI 3.0 export library, before the rename
                fmu = out_dir / built.name
                os.replace(built, fmu)
                sys.modules.pop(face.stem, None)   # imported by the builder (see _build_fmus)
            finally:
                shutil.rmtree(inner, ignore_errors=True)
            written.append(fmu)
            if not quiet:
                print(f"  built {fmu} (FMI 3.0)")
    finally:
        sys.path.remove(str(stage))
        shutil.rmtree(build_dir, ignore_errors=True)
    return written


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m orchestration.build", description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="*", type=Path, metavar="FILE.py",
                    help="build these user block files instead (docs/user-blocks.md)")
    ap.add_argument("--out", type=Path, default=None, help="output folder (default: fmus/)")
    ap.add_argument("--only", nargs="*", help="registry names to build (default: all)")
    ap.add_argument("--force", action="store_true", help="rebuild even when up to date")
    ap.add_argument("--fmi3", nargs="+", metavar="NAME",
                    help="build these blocks as FMI 3.0 FMUs <name>_fmi3.fmu instead (needs pythonfmu3)")
    ap.add_argument("-q", "--quiet", action="store_true")
    args = ap.parse_args(argv)
    try:
        if args.files:
            from orchestration.master.userblocks import build_user_fmu
            for file in args.files:
                name, fmu = build_user_fmu(file, _out_folder(args.out), quiet=True, force=args.force)
                if not args.quiet:
                    print(f"user block {name!r} ({file}): {fmu}")
        elif args.fmi3:
            build_fmi3(args.fmi3, args.out, args.quiet)
        else:
            build(args.out, args.only, args.force, args.quiet)
    except (UsageError, UserBlockError, fmubinary.ExportLibraryError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    return EXIT_OK


if __name__ == "__main__":
    raise SystemExit(main())
