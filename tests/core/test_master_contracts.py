"""The master's classes declare what they hold: RunResult is built by keyword, and no attribute of
a class in orchestration/master/ is first created outside ``__init__`` (or a dataclass's fields)."""
from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from orchestration.master.result import RunResult

MASTER = Path(__file__).resolve().parents[2] / "orchestration" / "master"


def test_a_run_result_is_built_by_keyword_only():
    with pytest.raises(TypeError, match="positional"):
        RunResult(["time"], np.zeros((1, 1)), {}, True, None, "s.toml")   # type: ignore[misc]
    res = RunResult(columns=["time"], table=np.zeros((1, 1)), units={}, ok=True, error=None, scenario="s.toml")
    assert (res.steps, res.loop, res.csv_path) == (0, "", None)


def _declared(cls: ast.ClassDef) -> set[str]:
    """Names a class body declares: annotated fields, class attributes, ``__slots__`` entries."""
    out: set[str] = set()
    for st in cls.body:
        if isinstance(st, ast.AnnAssign) and isinstance(st.target, ast.Name):
            out.add(st.target.id)
        elif isinstance(st, ast.Assign):
            names = [t.id for t in st.targets if isinstance(t, ast.Name)]
            out.update(names)
            if "__slots__" in names:
                out.update(e.value for e in ast.walk(st.value) if isinstance(e, ast.Constant))
    return out


def _self_attributes(fn: ast.AST):
    """(attribute, line) of every ``self.x = / self.x: T = / self.x += / a, self.x = ...`` in ``fn``."""
    for node in ast.walk(fn):
        targets = node.targets if isinstance(node, ast.Assign) else \
            [node.target] if isinstance(node, (ast.AnnAssign, ast.AugAssign)) else []
        for t in targets:
            for e in ast.walk(t):
                if isinstance(e, ast.Attribute) and isinstance(e.value, ast.Name) and e.value.id == "self":
                    yield e.attr, node.lineno


def attributes_created_outside_init(path: Path) -> list[str]:
    found = []
    for cls in (n for n in ast.walk(ast.parse(path.read_text())) if isinstance(n, ast.ClassDef)):
        methods = [m for m in cls.body if isinstance(m, (ast.FunctionDef, ast.AsyncFunctionDef))]
        init = {a for m in methods if m.name in ("__init__", "__post_init__") for a, _ in _self_attributes(m)}
        known = init | _declared(cls)
        for m in methods:
            if m.name not in ("__init__", "__post_init__"):
                found += [f"{path.name}:{line} {cls.name}.{a} (in {m.name})" for a, line in _self_attributes(m)
                          if a not in known]
    return found


def test_the_scan_sees_an_attribute_created_in_a_method(tmp_path):
    src = tmp_path / "m.py"
    src.write_text("class A:\n    x: int = 0\n    def __init__(self):\n        self.y = 1\n"
                   "    def go(self):\n        self.x, self.y = 2, 3\n        self.z = 4\n")
    assert attributes_created_outside_init(src) == ["m.py:7 A.z (in go)"]


def test_no_master_class_creates_an_attribute_outside_init():
    assert [f for p in sorted(MASTER.glob("*.py")) for f in attributes_created_outside_init(p)] == []
