"""make fmus rebuilds only the FMUs whose block's source hash changed."""
from __future__ import annotations

import fcntl
import zipfile
from dataclasses import dataclass
from pathlib import Path

import components.provenance as provenance
from components.core.block import Block, Port, param
from orchestration.build import build

BLOCKS = ["lag", "saturation_1"]


def _face(fmu, name):
    with zipfile.ZipFile(fmu) as z:
        return z.read(f"resources/mfmu_{name}.py").decode()


def test_only_the_fmu_whose_block_hash_changed_is_rebuilt(fmus_built, tmp_path, monkeypatch):
    out = tmp_path / "fmus"
    # The build stages under the project's build/ folder: take the fixture's lock, as its build does.
    with open(fmus_built / ".build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            first = build(out, only=BLOCKS, quiet=True)
            assert sorted(p.name for p in first) == ["lag.fmu", "saturation_1.fmu"]
            assert build(out, only=BLOCKS, quiet=True) == []          # nothing changed
            real = provenance.block_source_hash

            def edited(module, *args, **kwargs):   # as if generic/saturation.py had been edited
                h = real(module, *args, **kwargs)
                return h[::-1] if module == "components.generic.saturation" else h

            monkeypatch.setattr(provenance, "block_source_hash", edited)
            again = build(out, only=BLOCKS, quiet=True)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
    assert [p.name for p in again] == ["saturation_1.fmu"]
    expected = edited("components.generic.saturation", provenance.FMI2_FACE)
    assert f'BUILD_HASH = "{expected}"' in _face(out / "saturation_1.fmu", "saturation_1")


def test_a_face_module_written_from_either_template_is_read_back_by_built_face(tmp_path):
    from orchestration.faces import FACE3_TEMPLATE, built_face, face_source

    for member, text in (("resources/mfmu_lag.py", face_source("lag", "components.generic.linear:Lag", "0123abcd")),
                         ("resources/mfmu3_lag.py", FACE3_TEMPLATE.format(name="lag", module="components.generic.linear",
                                                                          cls="Lag", hash="0123abcd", bundle=""))):
        fmu = tmp_path / "x.fmu"
        with zipfile.ZipFile(fmu, "w") as z:
            z.writestr(member, text)
        face = "components.fmu.face3" if "mfmu3" in member else "components.fmu.face"
        assert built_face(fmu) == (face, "components.generic.linear", "0123abcd")
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("resources/model.py", "x = 1\n")
    assert built_face(fmu) is None


# ---- our export library in place of PythonFMU's binary (orchestration/fmubinary, issue 23) ----

def test_every_built_fmu_runs_on_our_export_library_with_the_building_interpreter_recorded(fmus_built):
    import os
    import sys

    from components.registry import block_paths
    from orchestration import fmubinary
    from orchestration.build import PROJECT

    lib, why = fmubinary.compile_library(PROJECT / "build")
    if lib is None:
        assert os.environ.get("MARINE_FMU_REQUIRE_C") != "1", why
        import pytest
        pytest.skip(f"no export library here: {why}")
    for name in block_paths():
        fmu = fmus_built / f"{name}.fmu"
        assert fmubinary.installed(fmu, lib), name
        with zipfile.ZipFile(fmu) as z:
            recorded = Path(z.read(fmubinary.PYTHON_FILE).decode().strip())
            # the interpreter that built fmus/: this one, or another venv of this checkout whose
            # build the FMUs are shared from (`make test-oldest` and `make test-matrix` share fmus/)
            assert recorded == Path(sys.executable) or recorded.parent.parent.parent == PROJECT, recorded
            assert os.access(recorded, os.X_OK), recorded
            assert z.getinfo(f"binaries/linux64/{name}.so").external_attr >> 16 == 0o755


def test_without_a_compiler_the_build_keeps_pythonfmus_binary_and_says_so_once(tmp_path, monkeypatch, capsys):
    import pytest

    from orchestration import fmubinary

    monkeypatch.setenv("CC", str(tmp_path / "no-cc"))
    monkeypatch.delenv("MARINE_FMU_REQUIRE_C", raising=False)
    assert fmubinary.library_for_build(tmp_path) is None
    err = capsys.readouterr().err
    assert err.count("keeping PythonFMU's own binary") == 1 and f"$CC={tmp_path / 'no-cc'} is not found" in err
    monkeypatch.setenv("MARINE_FMU_REQUIRE_C", "1")
    with pytest.raises(fmubinary.ExportLibraryError, match=r"MARINE_FMU_REQUIRE_C is set but the export library "
                                                           r"cannot be built: the C compiler \$CC=.* is not found"):
        fmubinary.library_for_build(tmp_path)


def test_a_required_export_library_that_cannot_be_built_is_a_usage_error_before_anything_is_built(
        tmp_path, monkeypatch, capsys):
    from orchestration.build import main

    monkeypatch.setenv("CC", str(tmp_path / "no-cc"))
    monkeypatch.setenv("MARINE_FMU_REQUIRE_C", "1")
    assert main(["--out", str(tmp_path / "out"), "--only", "lag", "--force", "-q"]) == 2
    assert "error: MARINE_FMU_REQUIRE_C is set but the export library cannot be built" in capsys.readouterr().err
    assert not (tmp_path / "out" / "lag.fmu").exists()


# a block whose parameter ``u`` has the name of its input port: its FMU would declare "u" twice
@dataclass(frozen=True)
class _ClashParams:
    u: float = param(1.0, "1", "a parameter named like the input")


class Clashing(Block):
    DESCRIPTION = "a block whose parameter shares its input's name"
    Params = _ClashParams
    INPUTS = (Port("u", "input", "1", "input", 0.0),)
    OUTPUTS = (Port("y", "output", "1", "output", 0.0, 1, ()),)


def test_a_parameter_named_like_a_port_is_refused_before_anything_is_built(tmp_path, monkeypatch, capsys):
    import components.registry as registry
    from orchestration.build import main

    real = registry.shipped_paths
    monkeypatch.setattr(registry, "shipped_paths", lambda: {**real(), "clashing": f"{__name__}:Clashing"})
    out = tmp_path / "out"
    assert main(["--out", str(out), "--only", "lag", "clashing", "-q"]) == 2
    err = capsys.readouterr().err
    assert "error: cannot build: an FMU variable name would be declared twice in clashing" in err
    assert "'u' names the input port and the parameter; rename the parameter or the port" in err
    assert not list(out.glob("*.fmu"))     # lag neither: the check comes before the build
    assert main(["--fmi3", "clashing", "--out", str(out), "-q"]) == 2
    assert "'u' names the input port and the parameter" in capsys.readouterr().err
