"""docs/python-api.md's notebook runs as written (issue 27): its ```python blocks, in order, in one
namespace, from a folder laid out as the checkout's root (the demo scenario at its path; the FMUs
are the checkout's), with matplotlib's Agg backend. What the page says the blocks show is checked
against what they computed."""
from __future__ import annotations

import re
import shutil

import numpy as np
import pytest

from orchestration.paths import PROJECT

PAGE = PROJECT / "docs" / "python-api.md"
BLOCK = re.compile(r"^```python\n(.*?)^```$", re.S | re.M)


def test_the_page_s_blocks_run_in_order_and_show_what_it_says(fmus_built, tmp_path, monkeypatch):
    pytest.importorskip("pandas", reason="the page's DataFrame block needs the pandas extra (pip install .[pandas])")
    import matplotlib
    matplotlib.use("Agg")
    blocks = BLOCK.findall(PAGE.read_text(encoding="utf-8"))
    assert len(blocks) >= 6, "the page lost its examples"
    (tmp_path / "scenarios" / "demo").mkdir(parents=True)
    shutil.copy(PROJECT / "scenarios" / "demo" / "lag_loop.toml", tmp_path / "scenarios" / "demo")
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    for i, code in enumerate(blocks):
        try:
            exec(compile(code, f"{PAGE.name}, block {i + 1}", "exec"), ns)
        except Exception as exc:  # noqa: BLE001 - any failure of a block is the page's failure, named
            pytest.fail(f"{PAGE.name}: block {i + 1} failed: {type(exc).__name__}: {exc}\n{code}")
    res = ns["res"]
    assert res.ok and res.columns == ["time", "ref.y", "plant.y", "ctrl.y", "sat.y", "sat.delta"]
    assert sorted(res.files) == ["csv", "mat", "npz"]
    assert (tmp_path / "results" / "api-demo" / "gains.png").stat().st_size > 10_000
    for k, y in ns["finals"].items():       # "settles at k/(1 + k)": 0.667, 0.8, 0.889
        assert y == pytest.approx(k / (1 + k), abs=1e-3), k
    assert ns["names"][:3] == ["time", "ref_y", "plant_y"]
    assert np.array_equal(ns["m"]["plant_y"].ravel(), res.signal("plant.y"))


def test_the_page_documents_every_field_of_runresult():
    import dataclasses

    from orchestration import RunResult

    section = PAGE.read_text(encoding="utf-8").split("\n## `RunResult`\n", 1)[1].split("\n## ", 1)[0]
    listed = {n for row in re.findall(r"^\| (`.+?`) \|", section, re.M) for n in re.findall(r"`([a-z_]+)", row)}
    fields = {f.name for f in dataclasses.fields(RunResult)}
    public = {n for n, v in vars(RunResult).items() if not n.startswith("_") and (callable(v) or isinstance(v, property))}
    assert fields - listed == set() and public - listed == set()
