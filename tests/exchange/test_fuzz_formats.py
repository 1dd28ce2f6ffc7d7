"""Fuzzing the SSP and OSP readers (issue 29): an export of the demo whose SSD, SSV or OSP
configuration has one to three attribute values (or element texts) replaced by drawn text gives
exit 0 or 2 from ``check``, never a traceback.

The SSD's XSD validation catches most bad values of the SSD's own attributes; what it does not see
(our annotations, an ``.ssv`` file, another tool's annotations, OSP configurations, which have no
schema check here) is what gave ValueErrors. ``make test`` runs a short derandomised pass.
"""
from __future__ import annotations

import contextlib
import io
import re
import zipfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from orchestration.cli import main
from orchestration.exchange.ssp_write import export_ssp

from tests.exchange.test_ssp import OMS_SSD, ROOT_SSV, write_ssp

from .conftest import DEMO

pytestmark = pytest.mark.fmu

#: Text that means something to a reader somewhere: numbers of every kind, booleans, names, paths.
NASTY = ("fast", "", " ", "1e999", "-1", "0", "1.5", "nan", "inf", "-0", "true", "yes", "2", "10000000000000000000000",
         "plant", "plant.y", "sat.nosuch", "resources/none.fmu", "../x.fmu", "file:///etc/passwd", "Real", "\u00e9")
texts = st.one_of(st.sampled_from(NASTY), st.text(max_size=8))
ATTR = re.compile(r'(?<=[\s])[A-Za-z:]+="([^"]*)"')
TEXT = re.compile(r">([^<>\s][^<>]*)<")


class _Sources(dict):
    """name -> {file name: bytes}; a short repr, for hypothesis's report of a failing example."""

    def __repr__(self) -> str:
        return f"<the files of {', '.join(self)}>"


@pytest.fixture(scope="module")
def sources(fmus_built, tmp_path_factory) -> dict[str, dict[str, bytes]]:
    """name -> the files of an archive or folder: our SSP export, another tool's SSP, an OSP export."""
    root = tmp_path_factory.mktemp("fuzz-formats")
    out = _Sources()
    ours = export_ssp(DEMO, root / "ours.ssp")
    oms = write_ssp(root / "oms.ssp", OMS_SSD, fmus_built, {"resources/root.ssv": ROOT_SSV})
    for name, path in (("ours", ours), ("oms", oms)):
        with zipfile.ZipFile(path) as z:
            out[name] = {n: z.read(n) for n in z.namelist()}
    assert main(["export-osp", str(DEMO), str(root / "osp")]) == 0
    out["osp"] = {p.name: p.read_bytes() for p in (root / "osp").iterdir()}
    return out


def _edit(text: str, draw) -> str:
    spots = [(m.start(1), m.end(1)) for m in ATTR.finditer(text)] + [(m.start(1), m.end(1)) for m in TEXT.finditer(text)]
    a, b = draw(st.sampled_from(spots))
    return text[:a] + draw(texts).replace('"', "'").replace("<", "").replace("&", "") + text[b:]


def _check_mutated(sources, tmp_path: Path, data) -> None:
    name = data.draw(st.sampled_from(sorted(sources)), label="source")
    files = dict(sources[name])
    editable = sorted(n for n in files if n.endswith((".ssd", ".ssv", ".xml")))
    for _ in range(data.draw(st.integers(1, 3), label="edits")):
        target = data.draw(st.sampled_from(editable), label="file")
        files[target] = _edit(files[target].decode("utf-8"), data.draw).encode("utf-8")
    if name == "osp":
        folder = tmp_path / "osp"
        folder.mkdir(exist_ok=True)
        for n, b in files.items():
            (folder / n).write_bytes(b)
        argv = ["check", str(folder / "OspSystemStructure.xml")]
    else:
        path = tmp_path / f"{name}.ssp"
        with zipfile.ZipFile(path, "w") as z:
            for n, b in files.items():
                z.writestr(n, b)
        argv = ["check", str(path)]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    assert code in (0, 2), (code, err.getvalue())
    assert "Traceback" not in err.getvalue()
    if code == 2:
        assert err.getvalue().startswith("error: "), err.getvalue()


FAST = settings(max_examples=40, derandomize=True, database=None, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
LONG = settings(max_examples=1000, database=None, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


@FAST
@given(data=st.data())
def test_mutated_ssp_and_osp_files_give_a_message_never_a_traceback(sources, tmp_path, data):
    _check_mutated(sources, tmp_path, data)


@pytest.mark.slow
@LONG
@given(data=st.data())
def test_mutated_ssp_and_osp_files_give_a_message_never_a_traceback_long(sources, tmp_path, data):
    _check_mutated(sources, tmp_path, data)
