"""Model exchange in helper processes, and what cannot follow FMUs into one (issue 25;
orchestration/master/isolating.py).

* A model-exchange component with ``isolation = "process"`` runs, bit-identical to in-process
  (its release failed: the helper's marking of fmi2Terminate replaced a ctypes function of FMPy's
  own table, whose calls read its ``restype``).
* A model-exchange group (one CVode for the dual mass of tests/exchange/dualmass_fmus.py, with
  the time events of mass 2's pulse train) under ``--isolate``: bit-identical to in-process, and
  as close to the matrix exponential.
* ``isolate="each"`` puts each member in a process of its own: no group, as ``isolation =
  "process"`` in the file gives, and ``check`` says so.
* ``--isolate`` with ``--profile`` (a helper per FMU) and a group, and a ``loader`` with FMUs in
  helper processes: refused with the reason (exit 2 on the command line).
"""
from __future__ import annotations

import shutil

import pytest

from orchestration import check_scenario, run_scenario
from orchestration.cli import main
from orchestration.errors import UsageError
from orchestration.fmi.channel import unavailable
from orchestration.fmi.loader import FmuLoader
from orchestration.master.execution import Execution, execute, horizon

from tests.core.helpers import scenario, write
from tests.exchange.dualmass_fmus import build_mass1, build_mass2, pulse_x1
from tests.exchange.test_isolation import REFMUS, assert_identical

pytestmark = [pytest.mark.skipif(unavailable() is not None, reason=str(unavailable())),
              pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc to build the C test FMUs")]
ME = {"interface": "model-exchange"}
LINKS = [("mass1.x1", "mass2.x1"), ("mass1.v1", "mass2.v1"), ("mass2.F", "mass1.F")]
STOP = 3.0


def _dual_mass(tmp_path, **extra):
    build_mass1(tmp_path)
    build_mass2(tmp_path, pulse=True)
    comps = {"mass1": {"fmu": "mass1.fmu", **ME, **extra}, "mass2": {"fmu": "mass2pulse.fmu", **ME, **extra}}
    return write(tmp_path, scenario(comps, LINKS, stop=STOP, step=1e-2,
                                    output={"variables": ["mass1.x1", "mass2.Fpulse"]}),
                 "dual_isolated.toml" if extra else "dual.toml")


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_a_model_exchange_component_in_a_helper_process_is_bit_identical(tmp_path, version):
    shutil.copy(REFMUS / version / "VanDerPol.fmu", tmp_path / "vdp.fmu")
    comp = {"fmu": "vdp.fmu", **ME}
    a = run_scenario(write(tmp_path, scenario({"vdp": comp}, stop=2.0, step=0.01), "in.toml"))
    b = run_scenario(write(tmp_path, scenario({"vdp": comp | {"isolation": "process"}}, stop=2.0, step=0.01),
                           "iso.toml"))
    assert_identical(a, b)


def test_a_model_exchange_group_under_isolate_is_bit_identical_and_exact(tmp_path):
    path = _dual_mass(tmp_path)
    st = check_scenario(path, isolate=True)
    assert [g.members for g in st.me_groups] == [[0, 1]]
    a, b = run_scenario(path), run_scenario(path, isolate=True)
    assert_identical(a, b)
    assert abs(b.signal("mass1.x1")[-1] - pulse_x1(STOP)) < 2e-5
    assert b.loop == "c" and b.signal("mass2.Fpulse").max() == 0.5    # the pulses switched in the helper


def test_isolate_each_splits_a_group_as_isolation_in_the_file_does(tmp_path):
    path = _dual_mass(tmp_path)
    st = check_scenario(path, isolate="each")
    assert st.me_groups == []
    assert not any(n.startswith("model-exchange group") for n in st.notes)
    assert ("model exchange: mass2.F -> mass1.F is exchanged at communication points, not integrated in one "
            "system (it runs in a helper process)") in st.notes
    assert_identical(run_scenario(path, isolate="each"), run_scenario(_dual_mass(tmp_path, isolation="process")))


def test_isolate_with_profile_and_a_group_is_refused(tmp_path, capsys):
    path = _dual_mass(tmp_path)
    why = (r"--isolate with --profile: the profiler needs every FMU call in the master, so --isolate would put "
           r"each FMU in a helper process of its own, and the model-exchange group mass1, mass2 \(integrated by "
           r"one CVode in one process\) cannot be split; profile without --isolate, or run --isolate without")
    with pytest.raises(UsageError, match=why):
        run_scenario(path, isolate=True, profile=True)
    out = tmp_path / "out"
    assert main(["run", str(path), "--isolate", "--profile", "--out", str(out)]) == 2
    assert "error: --isolate with --profile" in capsys.readouterr().err
    assert not (out / "dual.csv").exists()
    assert run_scenario(path, profile=True).ok                   # each alone runs
    assert run_scenario(path, isolate=True).ok


@pytest.mark.parametrize("how", ["group", "each", "one"])
def test_a_loader_with_fmus_in_helper_processes_is_refused(tmp_path, how):
    path = _dual_mass(tmp_path)
    st = check_scenario(path, isolate=how) if how != "one" else check_scenario(path)
    if how == "one":
        st.components[1].isolation = "process"
    t_stop, n = horizon(st, None)
    names = "mass2 loads" if how == "one" else "mass1, mass2 load"
    where = r"--isolate: every FMU in one helper process" if how == "group" else r"isolation = \"process\""
    why = (rf"a loader loads FMUs into this process, and {names} in a helper process \({where}\), which loads "
           r"its FMUs its own way: run without the loader, or without isolation")
    with pytest.raises(UsageError, match=why):
        execute(st, loader=FmuLoader())
    with pytest.raises(UsageError, match=why):
        Execution(st, n, t_stop, loader=FmuLoader())


def test_a_loader_without_isolation_loads_the_fmus(tmp_path):
    loader = FmuLoader()
    res = execute(check_scenario(_dual_mass(tmp_path)), loader=loader)
    assert res.ok, res.error
    assert len(loader._extracted) == 2                           # both FMUs went through it
