"""What the tools in pyproject.toml assume and no tool checks by itself (issue 28): every
noqa comment names its codes and says why; one version; a deliberate public API."""
from __future__ import annotations

import importlib.metadata
import io
import re
import tokenize
from pathlib import Path

import pytest

import components
import orchestration
from orchestration import toml_read
from orchestration.cli import main

ROOT = Path(__file__).resolve().parents[2]
SOURCES = ("orchestration", "components", "tests")
# A noqa comment reads "noqa: CODE, CODE - reason": the reason lets a reader judge the exception.
NOQA = re.compile(r"#\s*noqa\b(?P<rest>.*)$")
JUSTIFIED = re.compile(r"^:\s*[A-Z]+[0-9]+(\s*,\s*[A-Z]+[0-9]+)*\s+-\s+\S")


def unjustified_noqa(root: Path) -> list[str]:
    """``file:line`` of every noqa comment that names no code or gives no reason after " - "
    (comments only: a string that mentions noqa is no directive)."""
    found = []
    for p in sorted(q for top in SOURCES for q in (root / top).rglob("*.py")):
        for tok in tokenize.generate_tokens(io.StringIO(p.read_text(encoding="utf-8")).readline):
            m = NOQA.search(tok.string) if tok.type == tokenize.COMMENT else None
            if m and not JUSTIFIED.match(m.group("rest")):
                found.append(f"{p.relative_to(root).as_posix()}:{tok.start[0]}")
    return found


def test_every_noqa_names_its_code_and_says_why():
    assert unjustified_noqa(ROOT) == []


def test_the_noqa_check_refuses_a_bare_or_unexplained_noqa(tmp_path):
    for top in SOURCES:
        (tmp_path / top).mkdir()
    (tmp_path / "orchestration" / "a.py").write_text(
        "x = 1  # noqa\n"                               # no code
        "y = 1  # noqa: F401\n"                         # no reason
        "z = 1  # noqa: F401, E402 - re-exported\n"     # fine
        "w = 1  # noqa: BLE001 -\n")                    # an empty reason
    assert unjustified_noqa(tmp_path) == ["orchestration/a.py:1", "orchestration/a.py:2", "orchestration/a.py:4"]


# -- one version -----------------------------------------------------------------------------------
def test_the_version_is_pyprojects_read_from_the_installed_metadata(capsys):
    written = toml_read.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["version"]
    assert importlib.metadata.version(components.DISTRIBUTION) == written
    assert orchestration.__version__ == components.__version__ == written
    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"marine-fmu {written}\n"


def test_no_module_writes_a_version_of_its_own():
    literal = re.compile(r"^\s*__version__\s*=\s*['\"][0-9]+\.[0-9]", re.M)   # a release number, not the fallback
    found = [p.relative_to(ROOT).as_posix() for top in SOURCES for p in (ROOT / top).rglob("*.py")
             if literal.search(p.read_text(encoding="utf-8"))]
    assert found == []


# -- the public API ----------------------------------------------------------------------------------
def test_all_names_exist_and_none_is_private():
    assert len(set(orchestration.__all__)) == len(orchestration.__all__)
    missing = [n for n in orchestration.__all__ if not hasattr(orchestration, n)]
    assert missing == []
    assert [n for n in orchestration.__all__ if n.startswith("_") and n != "__version__"] == []


@pytest.mark.parametrize("name", ["check_scenario", "run_scenario", "load_scenario", "RunResult", "ScenarioError",
                                  "SimulationError", "exit_process"])
def test_what_a_script_needs_is_public(name):
    assert name in orchestration.__all__


def test_the_api_page_lists_exactly_all():
    page = (ROOT / "docs" / "python-api.md").read_text(encoding="utf-8")
    names = page.split("\n## Names\n", 1)[1].split("\n## ", 1)[0]   # the table of public names (not RunResult's fields)
    rows = re.findall(r"^\| (`.+?`) \|", names, re.M)
    listed = {n for row in rows for n in re.findall(r"`([A-Za-z_][A-Za-z0-9_]*)", row)}
    assert listed == set(orchestration.__all__)


def test_both_packages_are_marked_typed():
    assert (ROOT / "orchestration" / "py.typed").is_file() and (ROOT / "components" / "py.typed").is_file()
