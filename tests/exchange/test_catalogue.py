"""fmus/README.md, the interface catalogue, is generated from the built FMUs and must not be stale."""
from __future__ import annotations

import pytest

from orchestration.exchange.catalogue import main, render

from .conftest import PROJECT

pytestmark = pytest.mark.fmu
CATALOGUE = PROJECT / "fmus" / "README.md"


def test_committed_catalogue_matches_the_built_fmus(fmus_built):
    assert CATALOGUE.is_file(), "fmus/README.md is missing: run `make catalogue` and commit it"
    fresh = render(fmus_built)
    assert CATALOGUE.read_text(encoding="utf-8") == fresh, (
        "fmus/README.md is stale (a block's interface changed): run `make catalogue` and commit it")


def test_catalogue_lists_every_registered_block_with_its_ports(fmus_built):
    from components.registry import block_paths

    text = render(fmus_built)
    for name in block_paths():
        assert f"\n## {name}\n" in text, name
    lag = text.split("\n## lag\n", 1)[1].split("\n## ", 1)[0]
    assert "| `T` | 1 | s | 1 | time constant T > 0 | fixed |" in lag
    assert "| `y` | 1 |  |  | lag output (state x) | - |" in lag          # state only: no feedthrough
    sat = text.split("\n## saturation_3\n", 1)[1].split("\n## ", 1)[0]
    assert "| `u` | 3 |" in sat and "| `y` | 3 |" in sat and "| u |" in sat   # a 3-vector, feedthrough from u


def test_check_flags_a_stale_catalogue(fmus_built, tmp_path, capsys):
    stale = tmp_path / "README.md"
    stale.write_text(render(fmus_built).replace("time constant T > 0", "time constant"), encoding="utf-8")
    assert main(["--check", str(stale), "--fmus", str(fmus_built)]) == 1
    assert "is stale: run `make catalogue`" in capsys.readouterr().err
    stale.write_text(render(fmus_built), encoding="utf-8")
    assert main(["--check", str(stale), "--fmus", str(fmus_built)]) == 0
