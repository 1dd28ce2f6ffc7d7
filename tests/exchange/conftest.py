"""Fixtures of the exchange tests: C stand-in FMUs and FMI 3.0 builds of our blocks, once per session."""
from __future__ import annotations

from pathlib import Path

import pytest

from .cfmu import build_lag, build_saturation_1

PROJECT = Path(__file__).resolve().parents[2]
DEMO = PROJECT / "scenarios" / "demo" / "lag_loop.toml"


@pytest.fixture(scope="session")
def c_fmu_dir(tmp_path_factory) -> Path:
    """A folder with lag_c.fmu and saturation_1_c.fmu (native FMI 2.0, compiled with gcc)."""
    d = tmp_path_factory.mktemp("c_fmus")
    build_lag(d)
    build_saturation_1(d)
    return d


@pytest.fixture(scope="session")
def fmi3_dir(tmp_path_factory, fmus_built) -> Path:
    """A folder with lag_fmi3.fmu and saturation_1_fmi3.fmu (our blocks through pythonfmu3)."""
    pytest.importorskip("pythonfmu3", reason="FMI 3.0 export needs pythonfmu3 (pip install .[exchange])")
    from orchestration.build import build_fmi3

    d = tmp_path_factory.mktemp("fmi3")
    build_fmi3(["lag", "saturation_1"], d, quiet=True)
    return d


def swap_line(text: str, old: str, new: str) -> str:
    """Replace exactly one line of a scenario (the `fmu = ...` line a user edits)."""
    lines = text.splitlines(keepends=True)
    hits = [i for i, ln in enumerate(lines) if ln.strip() == old]
    assert len(hits) == 1, f"expected one line {old!r}, got {len(hits)}"
    lines[hits[0]] = lines[hits[0]].replace(old, new)
    return "".join(lines)


def heading_loop(folder: Path, interval: int = 1) -> Path:
    """The demo's P loop as a heading loop: the set-point in degrees (a step to 30 deg at 1 s), the
    loop in radians, the connection from the set-point converting (factor pi/180); ``interval``:
    every how many steps a row is recorded. Settles at 4/5 of 30 deg = 0.4189 rad."""
    text = DEMO.read_text().replace("y1 = 1.0", "y1 = 30.0   # deg", 1)
    text = text.replace('from = "ref.y"\nto = "err.u1"\n',
                        'from = "ref.y"\nto = "err.u1"\nfactor = 0.017453292519943295   # deg -> rad\n', 1)
    text = text.replace("interval = 10", f"interval = {interval}")
    assert "factor" in text and "30.0" in text
    p = folder / "heading_loop.toml"
    p.write_text(text)
    return p
