"""Per-block source hashes: the files a block runs, found statically, and what an edit invalidates."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from components.provenance import FMI2_FACE, FMI3_FACE, block_files, block_source_hash
from components.registry import block_paths

ROOT = Path(__file__).resolve().parents[2] / "components"


def _rel(files):
    return {f.relative_to(ROOT).as_posix() for f in files}


@pytest.fixture()
def pkg(tmp_path):
    """A private copy of the components package (edited by the tests)."""
    dst = tmp_path / "components"
    shutil.copytree(ROOT, dst, ignore=shutil.ignore_patterns("__pycache__"))
    return dst


def _hashes(root):
    return {n: block_source_hash(p.split(":")[0], FMI2_FACE, root, fresh=True) for n, p in block_paths().items()}


def test_a_block_runs_its_module_its_imports_the_packages_on_the_way_and_the_face():
    files = _rel(block_files("components.auv.plant"))
    # from .model import ... (relative), components.core.block (absolute), the face and its imports
    assert {"auv/plant.py", "auv/model.py", "auv/__init__.py", "__init__.py", "core/block.py",
            "fmu/face.py", "fmu/core.py", "fmu/units.py", "provenance.py"} <= files
    assert not any(f.startswith(("helideck/", "mpc/", "generic/")) for f in files)
    assert "auv/controller.py" not in files and "registry.py" not in files
    fmi3 = _rel(block_files("components.auv.plant", FMI3_FACE))
    assert "fmu/face3.py" in fmi3 and "fmu/face.py" not in fmi3


def test_data_files_of_an_imported_package_count():
    assert "helideck/data/supply.mat" in _rel(block_files("components.helideck.waves"))


def test_an_edit_to_the_helideck_controller_changes_only_the_blocks_that_run_it(pkg):
    before = _hashes(pkg)
    path = pkg / "helideck" / "controller.py"
    path.write_text(path.read_text() + "\n# an edit\n")
    after = _hashes(pkg)
    changed = {n for n in before if before[n] != after[n]}
    assert changed == {"helideck_stb_ppc", "helideck_conventional_ppc"}


def test_an_edit_to_the_block_contract_changes_every_block(pkg):
    before = _hashes(pkg)
    path = pkg / "core" / "block.py"
    path.write_text(path.read_text() + "\n# an edit\n")
    after = _hashes(pkg)
    assert all(before[n] != after[n] for n in before)


def test_the_hash_is_memoised_per_process_unless_fresh(pkg):
    module = "components.generic.linear"
    first = block_source_hash(module, FMI2_FACE, pkg, fresh=True)
    path = pkg / "generic" / "linear.py"
    path.write_text(path.read_text() + "\n# an edit\n")
    assert block_source_hash(module, FMI2_FACE, pkg) == first
    assert block_source_hash(module, FMI2_FACE, pkg, fresh=True) != first


def test_a_module_outside_the_package_is_refused():
    with pytest.raises(ValueError, match=r"expected a module of the components package under .*, got 'numpy'"):
        block_files("numpy")


def test_the_bundle_stamp_is_not_part_of_a_blocks_hash(tmp_path):
    """An FMU's copy carries components/_bundle.json (which build it is); the block hash covers
    the code the block runs, so a stamped copy and the checkout give the same hash."""
    import shutil

    from components.provenance import BUNDLE_STAMP, FMI3_FACE, PACKAGE_ROOT, block_source_hash

    copy = tmp_path / "components"
    shutil.copytree(PACKAGE_ROOT, copy, ignore=shutil.ignore_patterns("__pycache__"))
    plain = block_source_hash("components.generic.saturation", FMI3_FACE, copy, fresh=True)
    (copy / BUNDLE_STAMP).write_text('{"bundle": "0123", "fmu": "lag"}')
    assert block_source_hash("components.generic.saturation", FMI3_FACE, copy, fresh=True) == plain
    assert plain == block_source_hash("components.generic.saturation", FMI3_FACE, fresh=True)
