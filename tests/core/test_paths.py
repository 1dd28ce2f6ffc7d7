"""PROJECT and FMU_DIR are defined once (orchestration/paths.py) and point at this checkout."""
import ast
from pathlib import Path

from orchestration.paths import FMU_DIR, PROJECT

HERE = Path(__file__).resolve().parents[2]


def test_project_is_the_checkout_and_fmus_are_under_it():
    assert PROJECT == HERE
    assert (PROJECT / "pyproject.toml").is_file() and (PROJECT / "orchestration" / "paths.py").is_file()
    assert FMU_DIR == PROJECT / "fmus"


def test_no_other_module_defines_them():
    defs = []
    for root in ("orchestration", "components"):
        for p in (HERE / root).rglob("*.py"):
            for node in ast.walk(ast.parse(p.read_text())):
                targets = node.targets if isinstance(node, ast.Assign) else [node.target] if isinstance(node, ast.AnnAssign) else []
                defs += [f"{p.relative_to(HERE)} {t.id}" for t in targets
                         if isinstance(t, ast.Name) and t.id in ("PROJECT", "FMU_DIR")]
    assert sorted(defs) == ["orchestration/paths.py FMU_DIR", "orchestration/paths.py PROJECT"]
