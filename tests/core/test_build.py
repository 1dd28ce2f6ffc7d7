"""make fmus rebuilds only the FMUs whose block's source hash changed."""
from __future__ import annotations

import fcntl
import zipfile

import components.provenance as provenance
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
                                                                          cls="Lag", hash="0123abcd"))):
        fmu = tmp_path / "x.fmu"
        with zipfile.ZipFile(fmu, "w") as z:
            z.writestr(member, text)
        face = "components.fmu.face3" if "mfmu3" in member else "components.fmu.face"
        assert built_face(fmu) == (face, "components.generic.linear", "0123abcd")
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("resources/model.py", "x = 1\n")
    assert built_face(fmu) is None
