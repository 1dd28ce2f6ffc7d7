"""The shape of the house (issues 13 and 28), checked from the source so it cannot drift back:
no import circles in orchestration/ and components/ (imports inside functions count), packages
that import only the packages below them in PACKAGE_ORDER (imports inside functions count too), no
function over MAX_FUNCTION_LINES lines, no module over MAX_MODULE_LINES lines."""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("orchestration", "components")
MAX_FUNCTION_LINES = 80
MAX_MODULE_LINES = 600
# The packages, bottom to top, one tier a line (docs/architecture.md draws the same layers). A
# module belongs to the longest entry its dotted name starts with, and may import modules of its
# own package and of the tiers below its own: never a package of its own tier, never one above.
# So each layer can be read, tested and changed knowing only what is under it, and a data flow
# (file -> scenario data -> structure -> run -> report) never climbs back up.
PACKAGE_ORDER = (
    ("components",),               # FMI-free maths: knows nothing of orchestration/
    ("orchestration.errors",       # exceptions and exit codes, used by every command
     "orchestration.toml_read",    # the one TOML reader (tomllib, or tomli on 3.10)
     "orchestration.faces",        # the face module an FMU carries, as text (build, check, SSP import)
     "orchestration.paths",        # PROJECT and FMU_DIR, where the checkout is
     "orchestration.runstatus",    # a run's status record (which call, which tick), shared with a supervisor
     "orchestration.fmubinary"),   # our export library in every FMU (compiled and installed by build)
    ("orchestration.files",),      # files written whole (temporary + rename), the output folder's lock
    ("orchestration.fmi",),        # everything that touches an FMU file or library
    ("orchestration.formats",),    # readers of other tools' files (SSP, SSD, OSP) -> scenario data
    ("orchestration.master",),     # Scenario -> SystemStructure -> Execution -> Recorder
    ("orchestration",),            # the public API (orchestration/__init__.py): names of the master
    ("orchestration.build",),      # `make fmus`: the block FMUs, their OSP model descriptions
    ("orchestration.exchange",     # writers of other formats, export-fmu (over build), --swap
     "orchestration.sweep",        # parameter sweeps over the master
     "orchestration.reports",      # the seed reports over the public API
     "orchestration.supervise"),   # `run` in a child process watched by its parent (over fmi, runstatus)
    ("orchestration.bench",),      # `make bench`: cases over the master and the reports
    ("orchestration.cli_args",),   # the command line's values (--set, --swap, --map) parsed for the API
    ("orchestration.cli",),        # `python -m orchestration ...`: every command
    ("orchestration.__main__",),
)
# Entries that stand for one module only, not for what lies under it: "orchestration" is the public
# API in orchestration/__init__.py, so a new module under orchestration/ must take its own place.
EXACT = {"orchestration"}
# Kept long on purpose, each with its reason in a comment at the function.
FUNCTION_EXCEPTIONS = {
    "components/auv/plant.py:advance",   # the AUV's hot loop: one frame per sub-step
}


def _modules() -> dict[str, Path]:
    mods = {}
    for pkg in PACKAGES:
        for p in (ROOT / pkg).rglob("*.py"):
            if "__pycache__" in p.parts or "data" in p.relative_to(ROOT).parts:
                continue
            parts = list(p.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            mods[".".join(parts)] = p
    return mods


def _imports(name: str, path: Path, mods: dict[str, Path]) -> set[str]:
    """Project modules that module ``name`` imports anywhere in its body."""
    is_pkg = path.name == "__init__.py"
    base = name.split(".") if is_pkg else name.split(".")[:-1]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                mod = ".".join(base[: len(base) - node.level + 1] + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in mods else mod for a in node.names]
        for t in targets:
            while t and t not in mods:
                t = t.rpartition(".")[0]
            if t and t != name:
                out.add(t)
    return out


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_circles():
    mods = _modules()
    graph = {name: _imports(name, path, mods) for name, path in mods.items()}
    # A package's __init__ that re-exports its submodules is not a circle with them unless a
    # submodule imports the package itself; both directions are edges here, so this is strict.
    assert _cycles(graph) == []


def _package(module: str, order=PACKAGE_ORDER, exact=EXACT) -> tuple[str, int] | None:
    """(package, tier) of a module: the longest entry of ``order`` that is the module or, unless
    the entry is in ``exact``, a parent of it."""
    best = None
    for tier, names in enumerate(order):
        for pkg in names:
            inside = module == pkg or (module.startswith(pkg + ".") and pkg not in exact)
            if inside and (best is None or len(pkg) > len(best[0])):
                best = (pkg, tier)
    return best


def _upward(graph: dict[str, set[str]], order=PACKAGE_ORDER, exact=EXACT) -> list[str]:
    """Every import of the graph that reaches a package of the importer's tier or of one above."""
    bad = []
    for mod in sorted(graph):
        here = _package(mod, order, exact)
        for target in sorted(graph[mod]):
            there = _package(target, order, exact)
            if here is None or there is None or here[0] == there[0]:
                continue
            if there[1] >= here[1]:
                where = "beside" if there[1] == here[1] else "above"
                bad.append(f"{mod} -> {target} ({there[0]} is {where} {here[0]})")
    return bad


def test_the_order_check_finds_an_upward_import():
    order = (("low",), ("mid", "side"), ("top",))
    graph = {"top.a": {"mid.b", "low"}, "mid.b": {"low.c", "mid.d"}, "mid.d": set(), "low.c": {"mid.b"},
             "low": set(), "side": {"mid.d"}}
    assert _upward(graph, order, set()) == ["low.c -> mid.b (mid is above low)", "side -> mid.d (mid is beside side)"]
    assert _package("top.a.x", order, set()) == ("top", 2)
    assert _package("lower", order, set()) is None
    assert _package("top.a", order, {"top"}) is None and _package("top", order, {"top"}) == ("top", 2)


def test_every_module_has_its_place_in_the_package_order():
    assert [m for m in _modules() if _package(m) is None] == []


def test_packages_import_only_the_packages_below_them():
    mods = _modules()
    graph = {name: _imports(name, path, mods) for name, path in mods.items()}
    assert _upward(graph) == []


def test_functions_a_reader_can_hold():
    long = []
    for path in _modules().values():
        rel = path.relative_to(ROOT).as_posix()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES and f"{rel}:{node.name}" not in FUNCTION_EXCEPTIONS:
                    long.append(f"{rel}:{node.lineno} {node.name} ({n} lines)")
    assert long == []


def test_modules_of_a_readable_size():
    big = [f"{p.relative_to(ROOT)} ({n} lines)" for p in _modules().values()
           if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES]
    assert big == []
