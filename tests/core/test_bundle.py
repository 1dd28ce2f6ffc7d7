"""What an FMU bundles (PythonFMU defect B, docs/fmi-notes.md): every FMU of one build carries the
same copy of the components code, stamped with the build's bundle hash, and only the data files
its block declares (Block.DATA_FILES); a host that meets FMUs of two builds refuses the second."""
from __future__ import annotations

import fcntl
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

import components
from components.provenance import BUNDLE_STAMP, bundle_hash
from components.core.block import BlockError
from components.registry import block_class, shipped_paths
from orchestration.build import build

BLOCKS = ["lag", "saturation_1", "waves"]


def _bundle(fmu: Path) -> dict[str, bytes]:
    """resources/components of an FMU: relative path -> bytes."""
    with zipfile.ZipFile(fmu) as z:
        pre = "resources/components/"
        return {n[len(pre):]: z.read(n) for n in z.namelist() if n.startswith(pre) and not n.endswith("/")}


def _locked_build(fmus_built: Path, *args, **kwargs):
    """build() under the fixture's lock: the build stages under the project's build/ folder."""
    with open(fmus_built / ".build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            return build(*args, quiet=True, **kwargs)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _source_copy(tmp_path: Path, name: str = "src") -> Path:
    src = tmp_path / name / "components"
    shutil.copytree(components._ROOT, src, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return src


def test_an_incremental_build_after_an_edit_gives_every_fmu_the_edited_bundle(fmus_built, tmp_path):
    src = _source_copy(tmp_path)
    out = tmp_path / "fmus"
    assert len(_locked_build(fmus_built, out, only=BLOCKS, source=src)) == 3
    with zipfile.ZipFile(out / "lag.fmu") as z:
        lag_md = z.read("modelDescription.xml")
    # an edit to the code of one block only (saturation_1's), in the copy
    sat = src / "generic" / "saturation.py"
    sat.write_text(sat.read_text() + "\n# an edit\n")
    again = _locked_build(fmus_built, out, only=BLOCKS, source=src)
    assert sorted(p.name for p in again) == ["lag.fmu", "saturation_1.fmu", "waves.fmu"]
    bundles = {name: _bundle(out / f"{name}.fmu") for name in BLOCKS}
    expected = bundle_hash(src)
    for name, files in bundles.items():
        assert files["generic/saturation.py"] == sat.read_bytes(), name
        assert files[BUNDLE_STAMP].decode() == f'{{"bundle": "{expected}", "fmu": "{name}"}}'
        code = {k: v for k, v in files.items() if k.endswith(".py")}
        assert code == {k: v for k, v in bundles["lag"].items() if k.endswith(".py")}, name
    with zipfile.ZipFile(out / "lag.fmu") as z:    # rebundled, not rebuilt: the same model description
        assert z.read("modelDescription.xml") == lag_md
        assert f'BUNDLE_HASH = "{expected}"' in z.read("resources/mfmu_lag.py").decode()
    assert _locked_build(fmus_built, out, only=BLOCKS, source=src) == []     # and then up to date


def test_each_fmu_carries_the_data_files_of_its_block_and_no_others(fmus_built):
    mat = "helideck/data/supply.mat"
    needs = set()
    for name, path in shipped_paths().items():
        files = _bundle(fmus_built / f"{name}.fmu")
        declared = block_class(name).DATA_FILES
        if declared:
            needs.add(name)
        assert (mat in files) == ("helideck/data" in declared), name
        assert ("helideck/data/LICENSE" in files) == (mat in files), name       # the licence travels with it
        assert all(k.endswith(".py") or k in ("py.typed", BUNDLE_STAMP) or k.startswith("helideck/data/")
                   for k in files), name
    assert needs == {"waves", "helideck_ship_motion"}
    assert (fmus_built / "lag.fmu").stat().st_size < 400_000


def test_every_block_opens_only_the_data_files_it_declares(monkeypatch):
    opened: list[str] = []
    real = components.data_path

    def recording(relative: str) -> Path:
        opened.append(relative)
        return real(relative)

    monkeypatch.setattr(components, "data_path", recording)
    for name in shipped_paths():
        cls = block_class(name)
        opened.clear()
        block, u = cls(), cls.default_inputs()
        block.outputs(0.0, u)
        try:
            block.step(0.0, 0.001, u)
        except BlockError:      # a block with its own sample time: what it opens, it opened by now
            pass
        for rel in opened:
            assert any(rel == d or rel.startswith(d + "/") for d in cls.DATA_FILES), (name, rel)
    assert components.data_path is recording


# ---- a host without the checkout: the first FMU's copy of components serves all ----------------

HOST = """
import sys
import fmpy
assert "components" not in sys.modules
for fmu, name in zip(sys.argv[1::2], sys.argv[2::2]):
    d = fmpy.extract(fmu)   # kept: the components copy this process runs lives in the first one
    try:
        r = fmpy.simulate_fmu(d, stop_time=0.2, step_size=0.1, output_interval=0.1, validate=False)
        print("ran", fmu, name, float(r[name][-1]))
    except Exception as exc:
        print("failed", fmu, exc)
"""


def _host(tmp_path: Path, *fmus_and_outputs) -> subprocess.CompletedProcess:
    """A Python process that has fmpy and numpy but not this checkout (-S: no .pth, so no editable install)."""
    script = tmp_path / "host.py"
    script.write_text(HOST)
    env = {"PATH": "/usr/bin:/bin", "PYTHONPATH": sysconfig.get_paths()["purelib"]}
    return subprocess.run([sys.executable, "-S", str(script), *map(str, fmus_and_outputs)], capture_output=True,
                          text=True, env=env, cwd=tmp_path, timeout=300)


def _verdicts(r: subprocess.CompletedProcess) -> list[str]:
    """The host's lines per FMU (the FMUs' log messages go to stdout too)."""
    return [ln for ln in r.stdout.splitlines() if ln.startswith(("ran ", "failed "))]


def test_a_host_finds_a_blocks_data_in_its_own_fmu_when_the_first_fmu_loaded_has_none(fmus_built, tmp_path):
    r = _host(tmp_path, fmus_built / "lag.fmu", "y", fmus_built / "helideck_ship_motion.fmu", "rao_source",
              fmus_built / "waves.fmu", "zeta")
    lines = _verdicts(r)
    assert [ln.split()[0] for ln in lines] == ["ran"] * 3, r.stdout + r.stderr
    assert lines[1].endswith(" 1.0")           # the MSS RAOs of supply.mat (2: the parametric fallback)


def test_a_host_refuses_an_fmu_of_another_build_and_names_both_and_the_fix(fmus_built, tmp_path):
    src = _source_copy(tmp_path, "other")
    (src / "generic" / "linear.py").write_text((src / "generic" / "linear.py").read_text() + "\n# other\n")
    other = tmp_path / "other_fmus"
    _locked_build(fmus_built, other, only=["gain"], source=src)
    r = _host(tmp_path, fmus_built / "lag.fmu", "y", other / "gain.fmu", "y")
    assert [ln.split()[0] for ln in _verdicts(r)] == ["ran", "failed"], r.stdout + r.stderr
    assert ("gain: this FMU's copy of the components package is from build " + bundle_hash(src)) in r.stderr + r.stdout
    assert "already runs the copy of FMU 'lag'" in r.stderr + r.stdout
    assert "rebuild them all from one checkout (make fmus" in r.stderr + r.stdout


@pytest.mark.parametrize("name", ["waves"])
def test_an_fmu_that_lacks_its_data_says_which_file(name, fmus_built, tmp_path):
    """Without the bundled data the block's own check names the missing file (no silent fallback)."""
    stripped = tmp_path / f"{name}.fmu"
    with zipfile.ZipFile(fmus_built / f"{name}.fmu") as zin, zipfile.ZipFile(stripped, "w") as zout:
        for item in zin.infolist():
            if "helideck/data/" not in item.filename:
                zout.writestr(item, zin.read(item))
    r = _host(tmp_path, stripped, "zeta")
    assert [ln.split()[0] for ln in _verdicts(r)] == ["failed"], r.stdout + r.stderr
    assert "supply.mat" in r.stdout + r.stderr
