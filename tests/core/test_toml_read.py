"""One TOML reader (orchestration/toml_read.py): every module and test reads TOML through it, so
the Python 3.10 fallback (tomli) is in one place. A direct ``import tomllib`` passed on 3.11+ and
broke four test modules on 3.10, which nothing ran (issue 28)."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

from orchestration import toml_read

ROOT = Path(__file__).resolve().parents[2]
READER = ROOT / "orchestration" / "toml_read.py"
TOML_MODULES = {"tomllib", "tomli"}
SOURCES = ("orchestration", "components", "tests")


def direct_toml_imports(root: Path) -> list[str]:
    """``file:line`` of every import of tomllib or tomli outside toml_read.py, function-local ones
    included."""
    found = []
    for p in sorted(q for top in SOURCES for q in (root / top).rglob("*.py")):
        rel = p.relative_to(root)
        if p == READER or "__pycache__" in rel.parts:
            continue
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else [])
            if any(n.split(".")[0] in TOML_MODULES for n in names):
                found.append(f"{rel.as_posix()}:{node.lineno}")
    return found


def test_nothing_but_toml_read_imports_tomllib_or_tomli():
    assert direct_toml_imports(ROOT) == []


def test_the_check_finds_a_direct_import_even_inside_a_function(tmp_path):
    for top in SOURCES:
        (tmp_path / top).mkdir()
    (tmp_path / "orchestration" / "a.py").write_text("import tomllib\n")
    (tmp_path / "tests" / "b.py").write_text("def f():\n    from tomli import loads\n")
    (tmp_path / "components" / "c.py").write_text("from orchestration import toml_read\n")
    assert direct_toml_imports(tmp_path) == ["orchestration/a.py:1", "tests/b.py:2"]


def test_toml_read_reads_toml_and_names_a_broken_line():
    assert toml_read.loads('a = 1\n[t]\nb = "x"\n') == {"a": 1, "t": {"b": "x"}}
    with pytest.raises(toml_read.TOMLDecodeError, match=r"line 2"):
        toml_read.loads("a = 1\nb = \n")
