"""What the tools in pyproject.toml assume and no tool checks by itself (issue 28): every
``# noqa`` names its codes and says why; one version; a deliberate public API."""
from __future__ import annotations

import io
import re
import tokenize
from pathlib import Path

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
