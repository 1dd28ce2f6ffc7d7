"""What the README and docs/ point at exists: links (and their #anchors), repository paths and
file names in backticks, `make` targets and `python -m` modules.

A page that names a moved or split module (``exchange/swap.py`` after ``swap_diff.py`` left it), a
renamed heading or a dropped make target fails here, naming the page and the reference. Paths of
files that are built or unpacked (``fmus/lag.fmu``, ``resources/``, ``results/``) are not checked:
only references whose first folder is a folder of the repository, or of one of its packages.

The dependency tables (the README's and docs/dependencies.md's) list exactly pyproject.toml's
dependencies, each with its extra and a reason.
"""
from __future__ import annotations

import re
from pathlib import Path

PROJECT = Path(__file__).resolve().parents[2]
BASES = ("", "orchestration", "components", "scenarios", "tests")
SUFFIXES = (".py", ".c", ".h", ".toml", ".md", ".txt", ".cfg")
SKIP_DIRS = {".git", "results", "fmus", "build", "__pycache__"}
# Bare file names in backticks that name something outside this repository, and what.
FOREIGN_NAMES = {
    "script.py": "the placeholder of `pythonfmu build -f script.py`",
    "model.c": "the Reference FMUs' C source, which is not shipped here",
}


def pages(root: Path) -> list[Path]:
    return [root / "README.md", *sorted((root / "docs").rglob("*.md"))]


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"`|\*\*|\[([^\]]*)\]\([^)]*\)", r"\1", heading.strip().lower())
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def anchors(page: Path) -> set[str]:
    body = re.sub(r"^```.*?^```", "", page.read_text(), flags=re.M | re.S)
    return {slug(h) for h in re.findall(r"^#+ (.*)$", body, re.M)}


def repo_files(root: Path) -> tuple[set[str], set[str]]:
    """The names of the repository's files and of its folders (one level into the packages)."""
    files, dirs = set(), set()
    for p in root.rglob("*"):
        rel = p.relative_to(root).parts
        if any(part in SKIP_DIRS or part.startswith(".venv") for part in rel):
            continue
        (dirs if p.is_dir() else files).add(p.name)
    return files, dirs


def plain_blocks(text: str) -> list[str]:
    """The fenced blocks without a language: the package trees and pictures of a loop."""
    blocks, lang, lines = [], None, []
    for line in text.splitlines():
        if line.startswith("```"):
            if lang is None:
                lang, lines = line[3:].strip(), []
            else:
                if not lang:
                    blocks.append("\n".join(lines))
                lang = None
        elif lang is not None:
            lines.append(line)
    return blocks


def tree_problems(text: str, files: set[str]) -> list[str]:
    """Every file a package tree names exists (``swap.py + swap_diff.py`` after a split)."""
    return [f"package tree: no file named {name} in the repository"
            for block in plain_blocks(text)
            for name in re.findall(r"(?<![\w./<*-])([\w-]+\.(?:py|c|h))(?![\w/*])", block)
            if name not in files and name not in FOREIGN_NAMES]


def link_problems(root: Path, page: Path, text: str) -> list[str]:
    out = []
    for link in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"[a-z]+:", link):
            continue
        path, _, anchor = link.partition("#")
        target = (page.parent / path) if path else page
        if not target.exists():
            out.append(f"link ({link}): {target.relative_to(root) if target.is_relative_to(root) else target} does not exist")
        elif anchor and target.suffix == ".md" and anchor not in anchors(target):
            out.append(f"link ({link}): {target.name} has no heading #{anchor}")
    return out


def code_problems(root: Path, page: Path, text: str, targets: set[str], names: tuple[set, set]) -> list[str]:
    files, dirs = names
    out = []
    for code in re.findall(r"`([^`\n]+)`", text):
        out += [f"`{code}`: no make target {t!r}" for t in re.findall(r"\bmake ([a-z][\w-]*)", code)
                if t not in targets]
        for mod in re.findall(r"python -m ([\w.]+)", code):
            if mod.split(".")[0] in ("orchestration", "components"):
                p = root.joinpath(*mod.split("."))
                if not (p.with_suffix(".py").is_file() or (p / "__main__.py").is_file()):
                    out.append(f"`{code}`: no module {mod}")
        for ref in re.findall(r"(?<![\w.$/<-])((?:[\w.-]+/)+[\w.-]+)", code):
            ref = ref.split(":")[0]
            if not ref.endswith(SUFFIXES) or ref.split("/")[0] not in dirs:
                continue
            if not any((root / base / ref).exists() for base in BASES) and not (page.parent / ref).exists():
                out.append(f"`{code}`: {ref} does not exist")
        for name in re.findall(r"(?<![\w./<-])([\w-]+\.(?:py|c|h))(?![\w/])", code):
            if name not in files and name not in FOREIGN_NAMES:
                out.append(f"`{code}`: no file named {name} in the repository")
    return out


def problems(root: Path) -> list[str]:
    targets = set(re.findall(r"^([\w.-]+):", (root / "Makefile").read_text(), re.M))
    names = repo_files(root)
    out = []
    for page in pages(root):
        text = page.read_text()
        where = page.relative_to(root)
        out += [f"{where}: {p}" for p in link_problems(root, page, text)]
        out += [f"{where}: {p}" for p in code_problems(root, page, text, targets, names)]
        out += [f"{where}: {p}" for p in tree_problems(text, names[0])]
    return out


def test_every_reference_of_the_docs_exists():
    found = problems(PROJECT)
    assert not found, "references to nothing:\n" + "\n".join(found)


def test_the_check_finds_each_kind_of_broken_reference(tmp_path):
    (tmp_path / "Makefile").write_text("test: fmus\n\tpytest\nfmus:\n")
    (tmp_path / "orchestration" / "master").mkdir(parents=True)
    (tmp_path / "orchestration" / "master" / "api.py").write_text("")
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "a.md").write_text("# A page\n\n## The `loop` in C\n")
    (tmp_path / "README.md").write_text(
        "[ok](docs/a.md#the-loop-in-c) `master/api.py` `make test` `api.py`\n"
        "[gone](docs/b.md) [no anchor](docs/a.md#the-loop) `orchestration/master/swap.py`\n"
        "`make bench` `python -m orchestration.nothing` `swap_diff.py` `resources/x.py`\n"
        "```sh\nmake run\n```\n```\nmaster/   api.py, cloop.py\n```\n")
    found = problems(tmp_path)
    assert len(found) == 7, found
    for expected in ("docs/b.md does not exist", "no heading #the-loop", "master/swap.py does not exist",
                     "no make target 'bench'", "no module orchestration.nothing", "no file named swap_diff.py",
                     "package tree: no file named cloop.py"):
        assert any(expected in f for f in found), (expected, found)


def declared_dependencies(root: Path) -> dict[str, str]:
    """pyproject.toml's dependencies: name -> "" (core) or the extra that holds it."""
    from orchestration import toml_read
    project = toml_read.loads((root / "pyproject.toml").read_text())["project"]

    def name(spec: str) -> str:
        return re.match(r"[A-Za-z0-9_.-]+", spec).group(0).lower()

    out = {name(spec): "" for spec in project["dependencies"]}
    for extra, specs in project.get("optional-dependencies", {}).items():
        out.update({name(spec): extra for spec in specs})
    return out


def table_rows(page: Path, section: str) -> list[list[str]]:
    """The cells of the table rows in a page's section (from its heading to the next)."""
    text = page.read_text().split(f"## {section}\n", 1)[1]
    text = re.split(r"^## ", text, maxsplit=1, flags=re.M)[0]
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in text.splitlines()
            if line.startswith("| ") and not line.startswith("| package")]
    return [r for r in rows if not set("".join(r)) <= set("-| ")]


def table_problems(declared: dict[str, str], rows: list[list[str]], where_cell: int) -> list[str]:
    """Each declared package has a row with a reason and the extra it is in; no row names anything else."""
    out, seen = [], set()
    for row in rows:
        names = [n.strip().lower() for n in re.sub(r"\[.*?\]|\(.*?\)", "", row[0]).split(",")]
        for name in names:
            seen.add(name)
            if name not in declared:
                out.append(f"row {row[0]!r}: {name} is not a dependency in pyproject.toml")
            elif declared[name] and not re.search(rf"\b{declared[name]}\b", row[where_cell]):
                out.append(f"row {row[0]!r}: expected the extra {declared[name]!r} named, got {row[where_cell]!r}")
        if len(row[-1]) < 10:
            out.append(f"row {row[0]!r}: expected a reason, got {row[-1]!r}")
    out += [f"{name} ({declared[name] or 'core'}): no row" for name in declared if name not in seen]
    return out


def test_every_dependency_has_a_row_with_its_reason():
    declared = declared_dependencies(PROJECT)
    found = [f"README.md: {p}" for p in table_problems(declared, table_rows(PROJECT / "README.md", "Dependencies and why"), 0)]
    found += [f"docs/dependencies.md: {p}" for p in table_problems(
        declared, table_rows(PROJECT / "docs" / "dependencies.md", "Python versions and pinned releases"), 1)]
    assert not found, "\n".join(found)


def test_the_dependency_check_finds_a_missing_row_and_a_stray_one():
    declared = {"numpy": "", "pytest": "test"}
    rows = [["numpy", "the maths of every block"], ["pytest", "the test suite"], ["lxml (test extra)", "XML parsing"]]
    found = table_problems(declared, rows, 0)
    assert any("lxml is not a dependency" in f for f in found), found
    assert any("expected the extra 'test' named" in f for f in found), found
    assert table_problems({"numpy": "", "scipy": ""}, [["numpy", "x"]], 0) == [
        "row 'numpy': expected a reason, got 'x'", "scipy (core): no row"]


def test_make_help_names_every_target_the_readme_names():
    """`make` alone prints the help: a newcomer who types it sees every target the README lists."""
    import subprocess

    readme = (PROJECT / "README.md").read_text(encoding="utf-8")
    named = set(re.findall(r"`make ([a-z][\w-]*)", readme))
    assert {"run", "test", "catalogue", "test-all"} <= named
    out = subprocess.run(["make", "-s", "--no-print-directory", "-C", str(PROJECT)], capture_output=True, text=True,
                         check=True).stdout
    words = set(re.findall(r"[a-z][\w-]*", out))
    assert not named - words, f"make help does not name: {sorted(named - words)}"
