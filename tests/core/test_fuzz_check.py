"""Fuzzing `check`: a shipped scenario or sweep file, mutated at random, gives exit 0 or 2, never a traceback.

Each example takes one shipped file, applies one to three mutations and runs the CLI's ``check`` on
the result in-process. A mutation either edits the file's data (a value of another type or out of
range, a key removed, added or renamed, a table replaced by a scalar) and writes it back with the
tests' scenario builder, or edits its text (truncated, random bytes put in). Any exception that
escapes ``main`` fails the test, as does an exit code other than 0 (accepted) or 2 (refused).

``make test`` runs a short, derandomised pass (the same examples each time, a few seconds);
``make test-all`` runs the long pass (``slow``), with fresh random examples each time.
"""
from __future__ import annotations

import contextlib
import io
import shutil
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from orchestration import toml_read
from orchestration.cli import main

from .helpers import toml_text

PROJECT = Path(__file__).resolve().parents[2]
SHIPPED = sorted(p.relative_to(PROJECT / "scenarios") for p in (PROJECT / "scenarios").rglob("*.toml"))

#: Keys the formats know, so that mutations often hit a rule rather than "unknown key" only.
KNOWN_KEYS = ("simulation", "components", "connections", "output", "title", "start", "stop", "step",
              "algorithm", "needs_state", "fmu", "step_multiple", "parameters", "inputs", "from", "to",
              "delay", "initial", "variables", "interval", "plot", "sweep", "scenario", "samples", "seed",
              "combine", "metrics", "fn", "signal", "reference", "window", "values", "uniform", "normal",
              "linspace", "no_fmi", "T", "K", "u", "y", "value", "lower", "upper")
#: Values that mean something somewhere in the formats. Immutable only: sampled_from returns the
#: same object each time, so a shared [] or {} that one example's mutation edited would be drawn
#: edited by the next (empty containers are built fresh in ``scalars``).
KNOWN_VALUES = ("lag", "gain", "saturation_3", "nosuch", "plant.y", "plant.u", "src.y", "x.y[2]", "gauss-seidel",
                "jacobi", "grid", "final", "rms", "../demo/lag_loop.toml", "/etc/passwd.fmu", "lag.fmu",
                "../../fmus/lag.fmu", "", 0, 1, 2, -1, 0.5, 1e-300, 1e12, 1e308, 2**63, 10**30,
                float("inf"), float("-inf"), float("nan"), True, False)

keys = st.one_of(st.sampled_from(KNOWN_KEYS), st.text(min_size=0, max_size=8))
scalars = st.one_of(st.sampled_from(KNOWN_VALUES), st.builds(list), st.builds(dict), st.booleans(),
                    st.integers(-2**70, 2**70), st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(keys, inner, max_size=3)), max_leaves=6)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    """A copy of scenarios/ (mutated files are written beside their originals there); sweep files
    name their scenario by its absolute path in the project, where a sweep's scenario must be."""
    root = tmp_path_factory.mktemp("fuzz") / "scenarios"
    shutil.copytree(PROJECT / "scenarios", root)
    for rel in SHIPPED:
        p = root / rel
        data = toml_read.loads(p.read_text(encoding="utf-8"))
        if isinstance(data.get("sweep"), dict) and isinstance(data["sweep"].get("scenario"), str):
            data["sweep"]["scenario"] = str(((PROJECT / "scenarios" / rel).parent / data["sweep"]["scenario"]).resolve())
            p.write_text(toml_text(data), encoding="utf-8")
    return root


def _paths(node, prefix=()):
    """Every (path, value) in nested dicts and lists, the root excluded."""
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for k, v in items:
        yield prefix + (k,), v
        yield from _paths(v, prefix + (k,))


def _mutate(data: dict, draw) -> None:
    """One edit of ``data`` in place: replace, delete, add or rename at a drawn place."""
    paths = [p for p, _ in _paths(data)]
    op = draw(st.sampled_from(("replace", "delete", "add", "rename")))
    if not paths or op == "add":
        tables = [data] + [v for _, v in _paths(data) if isinstance(v, dict)]
        draw(st.sampled_from(tables))[draw(keys)] = draw(values)
        return
    path = draw(st.sampled_from(paths))
    parent = data
    for k in path[:-1]:
        parent = parent[k]
    last = path[-1]
    if op == "replace":
        parent[last] = draw(values)
    elif op == "delete":
        del parent[last]
    elif isinstance(parent, dict):
        parent[draw(keys)] = parent.pop(last)
    else:
        parent[last] = draw(values)


def _text_edit(raw: bytes, draw) -> bytes:
    """Truncated, or a few random bytes written over or into the file."""
    if draw(st.booleans()):
        return raw[:draw(st.integers(0, len(raw)))]
    at = draw(st.integers(0, len(raw)))
    junk = draw(st.binary(min_size=1, max_size=6))
    return raw[:at] + junk + raw[at + draw(st.integers(0, len(junk))):]


def _check_mutated(workdir: Path, data_st) -> None:
    rel = data_st.draw(st.sampled_from(SHIPPED), label="file")
    original = workdir / rel
    data = toml_read.loads(original.read_text(encoding="utf-8"))
    for _ in range(data_st.draw(st.integers(1, 3), label="edits")):
        _mutate(data, data_st.draw)
    raw = toml_text(data).encode("utf-8")
    if data_st.draw(st.integers(0, 3), label="text edit?") == 0:
        raw = _text_edit(raw, data_st.draw)
    target = original.with_name(f"fuzz_{original.name}")
    target.write_bytes(raw)
    argv = ["check", str(target)] + (["--no-fmi"] if data_st.draw(st.booleans(), label="no-fmi") else [])
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    assert code in (0, 2), (code, err.getvalue())
    assert "Traceback" not in err.getvalue()
    if code == 2:
        assert err.getvalue().startswith("error: "), err.getvalue()


def test_the_values_mutations_draw_from_are_immutable():
    """A mutation edits the tables of the file's data, and a drawn value becomes part of that data:
    a shared [] or {} among the sampled values was edited by one example and drawn edited by later
    ones, so one choice sequence gave two different files and the long pass failed at random with
    hypothesis's FlakyStrategyDefinition ("Inconsistent data generation")."""
    assert [v for v in KNOWN_VALUES if isinstance(v, (list, dict, set, bytearray))] == []


FAST = settings(max_examples=40, derandomize=True, database=None, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
LONG = settings(max_examples=1500, database=None, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


@FAST
@given(data=st.data())
def test_mutated_files_give_a_message_never_a_traceback(fmus_built, workdir, data):
    _check_mutated(workdir, data)


@pytest.mark.slow
@LONG
@given(data=st.data())
def test_mutated_files_give_a_message_never_a_traceback_long(fmus_built, workdir, data):
    _check_mutated(workdir, data)
