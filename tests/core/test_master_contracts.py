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


# --------------------------------------------------------------------------------------------
# the component adapters' contract (orchestration/fmi/adapter.py)
# --------------------------------------------------------------------------------------------
ADAPTER_METHODS = ("make_set", "make_get", "make_step", "exit_initialization", "close")


def _adapter_classes():
    from orchestration.fmi.instance import Fmu1Instance, Fmu2Instance, Fmu3Instance, ModelExchangeInstance
    from orchestration.fmi.me_slot import ModelExchangeSlot
    from orchestration.master.execution import _PyComponent

    return [Fmu1Instance, Fmu2Instance, Fmu3Instance, ModelExchangeSlot, ModelExchangeInstance, _PyComponent]


@pytest.mark.parametrize("cls", _adapter_classes(), ids=lambda c: c.__name__)
def test_every_adapter_declares_the_contract_with_its_signatures(cls):
    import inspect

    from orchestration.fmi.adapter import ComponentAdapter

    assert ComponentAdapter in cls.__mro__          # declared, not only duck-typed
    for m in ADAPTER_METHODS:
        ours, theirs = inspect.signature(getattr(cls, m)), inspect.signature(getattr(ComponentAdapter, m))
        assert list(ours.parameters) == list(theirs.parameters), (cls.__name__, m)
        assert getattr(cls, m) is not getattr(ComponentAdapter, m), f"{cls.__name__}.{m} is the protocol's stub"


def test_the_no_fmi_twin_is_an_adapter_and_an_object_without_a_step_is_not():
    from orchestration.fmi.adapter import ComponentAdapter
    from orchestration.master.api import check_scenario
    from orchestration.master.execution import _PyComponent

    st = check_scenario(Path(__file__).resolve().parents[2] / "scenarios" / "demo" / "lag_loop.toml", no_fmi=True)
    twin = _PyComponent(st.components[0], st.scenario.start, st.scenario.stop)
    assert isinstance(twin, ComponentAdapter)

    class NoStep:
        name, cs = "x", None

        def make_set(self, names, ext, src): ...
        def make_get(self, names, ext, lo, hi): ...
        def exit_initialization(self, t0): ...
        def close(self, failed): ...
    assert not isinstance(NoStep(), ComponentAdapter)


# --------------------------------------------------------------------------------------------
# string-tagged kinds (master/kinds.py and their peers) and the plan's entries
# --------------------------------------------------------------------------------------------
def test_the_allowed_values_are_read_off_the_literal_types():
    from typing import get_args

    from orchestration.exchange.fmu_export.subsystem import CONTAINERS, Container
    from orchestration.fmi.describe import INTERFACES, InterfaceKind
    from orchestration.master import kinds, scenario
    from orchestration.master.profiling import _OPS
    from orchestration.sweep.spec import AXIS_KINDS, GRID_KINDS, RANDOM_KINDS, STATUSES

    assert scenario.ALGORITHMS is kinds.ALGORITHMS == ("gauss-seidel", "jacobi") == get_args(kinds.Algorithm)
    assert INTERFACES == ("co-simulation", "model-exchange") == get_args(InterfaceKind)
    assert CONTAINERS == ("auto", "fmpy", "master") == get_args(Container)
    assert _OPS == ("set", "get", "step")
    assert AXIS_KINDS == GRID_KINDS + RANDOM_KINDS == ("values", "linspace", "range", "uniform", "normal", "integers")
    assert STATUSES == ("ok", "failed", "crashed", "timeout")


def test_the_plan_is_made_of_named_entries_that_still_read_as_tuples():
    from orchestration.master.api import check_scenario
    from orchestration.master.kinds import PlanOp, StepEntry

    st = check_scenario(Path(__file__).resolve().parents[2] / "scenarios" / "demo" / "lag_loop.toml", no_fmi=True)
    assert st.phase_a and all(isinstance(op, PlanOp) and op.kind in ("set", "get") for op in st.phase_a + st.init_ops)
    assert all(isinstance(e, StepEntry) for e in st.phase_b)
    ci, kind, names = st.phase_a[0]
    assert (ci, kind, names) == (st.phase_a[0].comp, st.phase_a[0].kind, st.phase_a[0].names)
    assert PlanOp(0, "get", ["y"]) == (0, "get", ["y"])
