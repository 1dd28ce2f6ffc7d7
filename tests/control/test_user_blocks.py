"""Blocks from the user's folder: docs/user-blocks.md's code run from its text (so the page
cannot rot), and the errors for a file that is no block."""
from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from components.registry import UserBlockError, load_user_block
from orchestration import ScenarioError, check_scenario, run_scenario
from orchestration.build import main as build_main
from orchestration.paths import PROJECT

DOC = PROJECT / "docs" / "user-blocks.md"


@pytest.fixture(autouse=True)
def _own_registry(monkeypatch):
    """The user blocks a test loads stay in it (the registry's table is per process)."""
    import components.registry as registry

    monkeypatch.setattr(registry, "_USER", {})


def _tutorial(folder: Path, fmus: Path | None = None) -> Path:
    """The page's block file and scenario, written to ``folder`` as the page names them; the
    shipped FMUs it uses copied to ``fmus`` (so the user's FMU is built there, not in fmus/)."""
    text = DOC.read_text(encoding="utf-8")
    blocks = dict(re.findall(r"```(?:python|toml)\n# my_blocks/(\S+)\n(.*?)```", text, re.S))
    assert set(blocks) == {"heading_filter.py", "autopilot.toml"}
    for name, body in blocks.items():
        (folder / name).write_text(body, encoding="utf-8")
    if fmus is not None:
        fmus.mkdir()
        for shipped in ("step", "pid", "transfer_function_sp"):
            shutil.copy(PROJECT / "fmus" / f"{shipped}.fmu", fmus / f"{shipped}.fmu")
    return folder / "autopilot.toml"


def test_the_tutorial_loop_runs_with_fmus_and_without_the_same(fmus_built, tmp_path):
    scen = _tutorial(tmp_path, tmp_path / "fmus")
    fmu = run_scenario(scen, fmu_dir=tmp_path / "fmus", out_dir=tmp_path / "out")
    assert (tmp_path / "fmus" / "heading_filter.fmu").is_file()
    twin = run_scenario(scen, no_fmi=True, out_dir=tmp_path / "out2")
    assert fmu.ok and twin.ok, (fmu.error, twin.error)
    for name in ("ship.y", "filter.y", "pid.u"):
        assert np.array_equal(fmu.signal(name), twin.signal(name)), name
    heading = fmu.signal("ship.y")
    assert abs(heading[-1] - 0.5) < 0.02 and heading.max() < 0.7      # the autopilot reaches 0.5 rad
    assert fmu.units["filter.y"] == "rad"


def test_the_tutorial_refuses_deg_into_the_pid(fmus_built, tmp_path):
    scen = _tutorial(tmp_path)
    scen.write_text(scen.read_text().replace('unit_in = "rad", unit = "rad"}\n\n[components.ship]',
                                             'unit_in = "deg", unit = "rad"}\n\n[components.ship]'))
    with pytest.raises(ScenarioError, match=r"unit mismatch filter\.y \[rad\] -> pid\.y \[deg\]"):
        check_scenario(scen, no_fmi=True)


def test_build_command_builds_the_file_and_refuses_non_blocks(fmus_built, tmp_path, capsys):
    _tutorial(tmp_path)
    assert build_main([str(tmp_path / "heading_filter.py"), "--out", str(tmp_path / "o"), "-q"]) == 0
    assert (tmp_path / "o" / "heading_filter.fmu").is_file()
    (tmp_path / "empty.py").write_text("X = 1\n")
    assert build_main([str(tmp_path / "empty.py"), "--out", str(tmp_path / "o")]) == 2
    assert "no block class in it" in capsys.readouterr().err


_BROKEN = '''
from dataclasses import dataclass, field
import numpy as np
from components.core.block import Block, Port, param

@dataclass(frozen=True)
class P:
    a: float = field(default=1.0)

class Broken(Block):
    Params = P
    OUTPUTS = (Port("y", "output", "", "y", 0.0, 1, ()),)
    def outputs(self, t, u):
        return np.zeros(2)
'''


def test_a_class_that_breaks_the_conventions_is_refused_naming_each_rule(tmp_path):
    f = tmp_path / "broken.py"
    f.write_text(_BROKEN)
    with pytest.raises(UserBlockError, match=r"Broken breaks the block conventions") as info:
        load_user_block(f)
    msg = str(info.value)
    assert "reset(): not implemented" in msg and "advance(): not implemented" in msg
    assert "DESCRIPTION: expected a one-line description" in msg
    assert "declare the field with param(default, unit, description)" in msg


def test_a_name_clash_with_a_shipped_block_is_refused(tmp_path):
    _tutorial(tmp_path)
    clash = tmp_path / "pid.py"
    clash.write_text((tmp_path / "heading_filter.py").read_text())
    with pytest.raises(UserBlockError, match=r"block name 'pid' is already the shipped block components\.control\.pid:Pid"):
        load_user_block(clash)


def test_a_scenario_names_its_bad_block_file(tmp_path):
    scen = _tutorial(tmp_path)
    (tmp_path / "heading_filter.py").write_text("X = 1\n")
    with pytest.raises(ScenarioError, match=r"blocks: .*heading_filter\.py: no block class in it"):
        check_scenario(scen, no_fmi=True)


def _distribution(tmp_path: Path, monkeypatch, entry: str) -> None:
    """An installed distribution (a .dist-info on sys.path) whose entry points offer ``entry``."""
    pkg = tmp_path / "site"
    (pkg / "myblocks").mkdir(parents=True)
    (pkg / "myblocks" / "__init__.py").write_text("")
    _tutorial(tmp_path)
    shutil.copy(tmp_path / "heading_filter.py", pkg / "myblocks" / "filters.py")
    info = pkg / "myblocks-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: myblocks\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(f"[marine_fmu.blocks]\n{entry}\n")
    monkeypatch.syspath_prepend(str(pkg))


def test_an_entry_point_block_is_in_the_registry(tmp_path, monkeypatch):
    from components.registry import block_class, block_paths

    _distribution(tmp_path, monkeypatch, "smoother = myblocks.filters:HeadingFilter")
    assert block_paths()["smoother"] == "myblocks.filters:HeadingFilter"
    assert block_class("smoother").__name__ == "HeadingFilter"


def test_an_entry_point_may_not_take_a_shipped_name(tmp_path, monkeypatch):
    from components.registry import block_paths

    _distribution(tmp_path, monkeypatch, "lag = myblocks.filters:HeadingFilter")
    with pytest.raises(ValueError, match=r"block name 'lag' of the entry point myblocks\.filters:HeadingFilter "
                                         r"\(marine_fmu\.blocks\) is already the shipped block"):
        block_paths()


def test_a_parameter_named_like_a_port_is_refused_by_the_build_command(tmp_path, capsys):
    _tutorial(tmp_path)
    f = tmp_path / "clashing_filter.py"
    f.write_text((tmp_path / "heading_filter.py").read_text().replace(
        'a: float = param(0.5, "1", "smoothing factor per step, 0 < a <= 1")',
        'a: float = param(0.5, "1", "smoothing factor per step, 0 < a <= 1")\n'
        '    y: float = param(0.0, "rad", "a parameter named like the output")'))
    with pytest.raises(UserBlockError, match=r"'y' names the output port and the parameter: rename one of them"):
        load_user_block(f)
    assert build_main([str(f), "--out", str(tmp_path / "o"), "-q"]) == 2
    assert "'y' names the output port and the parameter" in capsys.readouterr().err
    assert not (tmp_path / "o" / "clashing_filter.fmu").exists()
