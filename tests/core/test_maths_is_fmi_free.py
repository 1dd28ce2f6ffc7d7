"""STYLE rule 1: the maths knows nothing about FMI. Only components/fmu may import pythonfmu/fmpy,
and nothing in components imports orchestration."""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2] / "components"
FORBIDDEN = ("pythonfmu", "fmpy", "orchestration")


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module.split(".")[0])
    return out


def test_no_fmi_imports_outside_the_faces():
    offenders = []
    for path in ROOT.rglob("*.py"):
        rel = path.relative_to(ROOT)
        if rel.parts[0] == "fmu":
            continue
        bad = _imports(path) & set(FORBIDDEN)
        if bad:
            offenders.append(f"{rel}: {sorted(bad)}")
    assert not offenders, "maths modules import FMI/orchestration code:\n" + "\n".join(offenders)


def test_faces_do_not_import_orchestration():
    for path in (ROOT / "fmu").rglob("*.py"):
        assert "orchestration" not in _imports(path), path
