"""Blocks from the user's own folder (docs/user-blocks.md): a Python file with one block class,
built into an FMU with the same face as the project's blocks, without a fork.

:func:`build_user_fmu` loads the file (``components.registry.load_user_block``: one class, the
block conventions, no clash with a shipped name), bundles it beside the ``components`` package as
the module ``userblock_<stem>`` and builds ``<name>.fmu`` with the project's face (parameters
validated, units, the build hash over the file and the ``components`` files it imports), unless
the FMU there already carries that face. A scenario's ``blocks = ["path"]`` registers its files
when it is read and, run with FMUs, builds them into the FMU folder first (:func:`build_scenario_blocks`).
"""
from __future__ import annotations

import os
import shutil
import sys
import tempfile
from pathlib import Path

from orchestration import fmubinary
from orchestration.faces import face_source, read_face, write_bundle
from orchestration.files import replacing
from orchestration.paths import PROJECT


def _stage(build_dir: Path, file: Path, module: str) -> Path:
    stage = build_dir / "stage"
    shutil.copytree(PROJECT / "components", stage / "components",
                    ignore=lambda _d, names: [n for n in names if n == "__pycache__" or n.endswith((".pyc", ".pyo"))])
    shutil.copyfile(file, stage / f"{module}.py")
    return stage


def build_user_fmu(file: str | Path, out_dir: Path, quiet: bool = True, force: bool = False) -> tuple[str, Path]:
    """(registry name, FMU path) of the user's block file ``file``, built into ``out_dir`` when
    missing or out of date. Raises ``components.registry.UserBlockError`` for a file that is no block."""
    from pythonfmu.builder import FmuBuilder

    from components.provenance import FMI2_FACE, bundle_hash, user_block_hash
    from components.registry import block_class, block_paths, load_user_block

    name = load_user_block(file)
    module, _cls = block_paths()[name].split(":")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    fmu = out_dir / f"{name}.fmu"
    (PROJECT / "build").mkdir(exist_ok=True)
    lib = fmubinary.library_for_build(PROJECT / "build", quiet)
    build_dir = Path(tempfile.mkdtemp(prefix="user-", dir=PROJECT / "build"))
    try:
        stage = _stage(build_dir, Path(file).resolve(), module)
        bundle = bundle_hash(stage / "components")
        face_text = face_source(name, block_paths()[name], user_block_hash(stage / f"{module}.py", FMI2_FACE,
                                                                            stage / "components"), bundle)
        found = read_face(fmu)
        if not force and found == ("mfmu", name, face_text) and fmubinary.installed(fmu, lib):
            return name, fmu
        face = build_dir / f"mfmu_{name}.py"
        face.write_text(face_text)
        with replacing(fmu) as tmp:
            built = FmuBuilder.build_FMU(face, dest=tmp, project_files=[stage / "components", stage / f"{module}.py"],
                                         canGetAndSetFMUstate=True, needsExecutionTool=True)
            if lib is not None:
                fmubinary.install(Path(built), lib)
            # the same bundle as make fmus's FMUs of this checkout: code, the block's data, the stamp
            packed = Path(built).with_name(Path(built).name + ".bundle")
            write_bundle(Path(built), packed, face.name, face_text, stage / "components",
                         tuple(getattr(block_class(name), "DATA_FILES", ())), {"bundle": bundle, "fmu": name})
            os.replace(packed, built)
        sys.modules.pop(face.stem, None)   # imported by PythonFMU's builder (orchestration/build.py's _build_fmus)
        if not quiet:
            print(f"  built {fmu} (user block {name!r} from {file})")
        return name, fmu
    finally:
        shutil.rmtree(build_dir, ignore_errors=True)


def build_scenario_blocks(scen, problems: list[str]) -> None:
    """Build the user blocks (a scenario's ``blocks``, registered when it was read) that its
    components use, each into the folder its component's FMU is looked for in."""
    from components.registry import UserBlockError, user_block_file

    done = set()
    for c in scen.components.values():
        file = user_block_file(c.registry_name) if c.registry_name else None
        if file is None or file not in scen.blocks or c.path is None or (file, c.path) in done:
            continue
        done.add((file, c.path))
        try:
            build_user_fmu(file, c.path.parent)
        except (UserBlockError, OSError) as exc:
            problems.append(f"blocks: {exc}")
