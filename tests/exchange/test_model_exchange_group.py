"""Model-exchange FMUs coupled without delay, integrated as one system by one CVode (issue 25).

The dual mass oscillator of OMSimulator's tests, split into two C model-exchange FMUs
(tests/exchange/dualmass_fmus.py: m1 = m2 = 1 kg, k1 = 10 N/m, k2 = 100 N/m, d2 = 1 N s/m,
x1(0) = 0.1 m), against the matrix exponential of the linear system: x1(10 s) = -0.0469454.
Integrated one by one (each FMU's CVode restarted at every changed input, the inputs held over the
step) the master gave -0.0392 at h = 1e-3; as one system it is within 2e-6 at the default
tolerance 1e-6, at h = 1e-3 and h = 1e-4 alike. A wall on mass 1 (a state event that
reinitialises v1) is compared with an independent event-located matrix-exponential solution, a
pulse train on mass 2 (time events, inside communication steps and on their points) with the
matrix exponential over each interval between its switches.
"""
from __future__ import annotations

import shutil

import numpy as np
import pytest

from orchestration import run_scenario
from orchestration.master.api import check_scenario
from tests.core.helpers import scenario, write

from .dualmass_fmus import PULSE, build_mass1, build_mass2, exact_x1, pulse_x1, wall_x1

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc to build the C test FMUs")
ME = {"interface": "model-exchange"}
LINKS = [("mass1.x1", "mass2.x1"), ("mass1.v1", "mass2.v1"), ("mass2.F", "mass1.F")]


def _scenario(tmp_path, h: float, stop: float = 10.0, wall: bool = False, links=LINKS, m1: dict | None = None,
              **sim):
    build_mass1(tmp_path, wall=wall)
    build_mass2(tmp_path)
    comps = {"mass1": {"fmu": "mass1wall.fmu" if wall else "mass1.fmu", **ME, **(m1 or {})},
             "mass2": {"fmu": "mass2.fmu", **ME}}
    return write(tmp_path, scenario(comps, links, stop=stop, step=h,
                                    output={"variables": ["mass1.x1", "mass1.v1", "mass2.F"]}, **sim))


def _x1_end(res) -> float:
    assert res.ok, res.error
    return float(res.table[-1, res.columns.index("mass1.x1")])


def test_check_names_the_group_and_its_links(tmp_path):
    st = check_scenario(_scenario(tmp_path, 1e-3), strict=True)     # the test FMUs conform
    assert [(g.members, len(g.links)) for g in st.me_groups] == [([0, 1], 3)]
    # the schedule's order: mass2's feedthrough inputs before its output F is read into mass1
    assert [lk[1] for lk in st.me_groups[0].links] == ["x1", "v1", "F"]
    note = [n for n in st.notes if n.startswith("model-exchange group")]
    assert note == ["model-exchange group mass1, mass2: integrated as one system by one CVode instance (their "
                    "states together; inside: mass1.x1 -> mass2.x1, mass1.v1 -> mass2.v1, mass2.F -> mass1.F)"]


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_dual_mass_reaches_the_exact_value_at_h_1e_3(tmp_path, algorithm):
    """Before: -0.0392 (an error of 7.8e-3); the group has no exchange delay in either algorithm."""
    x1 = _x1_end(run_scenario(_scenario(tmp_path, 1e-3, algorithm=algorithm)))
    assert abs(x1 - exact_x1(10.0)) < 1e-5


@pytest.mark.slow
def test_dual_mass_reaches_the_exact_value_at_h_1e_4(tmp_path):
    """The issue's case: 100 000 communication steps (about 90 s on a shared machine)."""
    x1 = _x1_end(run_scenario(_scenario(tmp_path, 1e-4)))
    assert abs(x1 - exact_x1(10.0)) < 1e-4
    assert abs(x1 - exact_x1(10.0)) < 1e-5          # measured 1.1e-6


def test_a_state_event_in_the_group_bounces_where_the_exact_solution_does(tmp_path):
    res = run_scenario(_scenario(tmp_path, 1e-3, wall=True))
    x1_exact, bounces = wall_x1(10.0)
    assert len(bounces) == 3
    t, v1 = res.table[:, 0], res.table[:, res.columns.index("mass1.v1")]
    # a bounce: v1 jumps from below -5 mm/s to above 0 within one output step (the natural turns
    # near the wall, at 3.59 s and 9.08 s, pass through 0 at under 0.3 mm/s)
    turned = [t[i] for i in range(1, len(v1)) if v1[i - 1] < -0.005 and v1[i] > 0]
    # within 3 output steps: the second bounce comes in at 13 mm/s, where 1e-5 m of x1 (CVode's
    # absolute tolerance is 1e-6 m) moves it by a millisecond (measured: 0.1, 2.4 and 0.2 ms)
    assert turned == pytest.approx(bounces, abs=3e-3)
    assert abs(_x1_end(res) - x1_exact) < 1e-4        # measured 3.8e-5


def test_a_delayed_link_or_an_euler_member_is_exchanged_at_communication_points(tmp_path):
    delayed = [LINKS[0], LINKS[1], ("mass2.F", "mass1.F", {"delay": 1, "initial": 0.0})]
    st = check_scenario(_scenario(tmp_path, 1e-3, links=delayed))
    assert [lk[1] for lk in st.me_groups[0].links] == ["x1", "v1"]      # the delayed edge is no link
    st = check_scenario(_scenario(tmp_path, 1e-3, m1={"solver": "euler", "max_step": 1e-4}))
    assert st.me_groups == []
    assert ("model exchange: mass2.F -> mass1.F is exchanged at communication points, not integrated in one "
            "system (its solver is euler)") in st.notes


def test_a_co_simulation_source_outside_the_group_is_held_over_the_step(tmp_path):
    """An external force on mass 2 from a co-simulation FMU (a constant, 0.5 N), exchanged at the
    communication points; exact by the matrix exponential of the system with the force."""
    build_mass1(tmp_path)
    build_mass2(tmp_path)
    data = scenario({"mass1": {"fmu": "mass1.fmu", **ME}, "mass2": {"fmu": "mass2.fmu", **ME},
                     "force": {"fmu": "constant", "parameters": {"value": 0.5}}},
                    LINKS + [("force.y", "mass2.Fext")], stop=10.0, step=1e-3, output={"variables": ["mass1.x1"]})
    path = write(tmp_path, data)
    st = check_scenario(path)
    assert [g.members for g in st.me_groups] == [[0, 1]]          # the constant is no member
    x1 = _x1_end(run_scenario(path))
    assert abs(exact_x1(10.0, 0.5) - exact_x1(10.0)) > 1e-2          # the force matters
    assert abs(x1 - exact_x1(10.0, 0.5)) < 1e-5


def test_a_nan_derivative_in_the_group_names_its_member(tmp_path):
    res = run_scenario(_scenario(tmp_path, 1e-3, stop=0.01, m1={"parameters": {"m1": 0.0}}))
    assert not res.ok and res.error.component == "mass1"
    assert res.error.message.startswith("the derivative der(v1) (of the state v1) is -inf (NaN/Inf) at t = 0 s, "
                                        "where the CVode solver of the model-exchange group mass1, mass2")


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_a_group_without_states_passes_values_through(tmp_path, version):
    """Two Reference FMU Feedthroughs as model exchange (no continuous states: CVode integrates
    nothing), fed by a co-simulation constant: the continuous link is the group's, the discrete
    one (a discrete input changes at events only) stays exchanged at communication points."""
    from .test_model_exchange import REFMUS, model_exchange_only

    model_exchange_only(REFMUS / version / "Feedthrough.fmu", tmp_path / "ft.fmu")
    comps = {"src": {"fmu": "constant", "parameters": {"value": 0.75}},
             "a": {"fmu": "ft.fmu", **ME, "inputs": {"Float64_discrete_input": 2.5}},
             "b": {"fmu": "ft.fmu", **ME}}
    links = [("src.y", "a.Float64_continuous_input"), ("a.Float64_continuous_output", "b.Float64_continuous_input"),
             ("a.Float64_discrete_output", "b.Float64_discrete_input")]
    path = write(tmp_path, scenario(comps, links, stop=0.1, step=0.01,
                                    output={"variables": ["b.Float64_continuous_output", "b.Float64_discrete_output"]}))
    st = check_scenario(path)
    assert [(g.members, [lk[1] for lk in g.links]) for g in st.me_groups] == [([1, 2], ["Float64_continuous_input"])]
    res = run_scenario(path)
    assert res.ok, res.error
    assert (res.table[:, 1] == 0.75).all() and (res.table[:, 2] == 2.5).all()


@pytest.mark.parametrize("h, pulse", [(1e-3, PULSE), (0.1, (0.5, 0.25, 0.5)), (0.1, (0.5, 0.25, 0.5, "jacobi"))],
                         ids=["inside-steps", "on-and-between-points", "on-and-between-points-jacobi"])
def test_time_events_in_the_group_switch_where_the_exact_solution_does(tmp_path, h, pulse):
    """A member with time events (mass 2 with a pulse train: a force toggled at t_first + k
    period, announced by each event iteration): the integration stops at each switch, inside a
    communication step or on its point, and the group matches the matrix exponential over each
    interval between two switches. At h = 1e-3 the switches (0.3037 s + k 0.7071 s) fall inside
    steps; at h = 0.1 with 0.5 s + k 0.25 s they alternate between a point and a step's middle."""
    t_first, period, amp = pulse[:3]
    build_mass1(tmp_path)
    build_mass2(tmp_path, pulse=True)
    comps = {"mass1": {"fmu": "mass1.fmu", **ME},
             "mass2": {"fmu": "mass2pulse.fmu", **ME,
                       "parameters": {"t_first": t_first, "period": period, "amplitude": amp}}}
    algorithm = pulse[3] if len(pulse) > 3 else "gauss-seidel"
    path = write(tmp_path, scenario(comps, LINKS, stop=10.0, step=h, algorithm=algorithm,
                                    output={"variables": ["mass1.x1", "mass2.Fpulse"]}))
    assert [g.members for g in check_scenario(path).me_groups] == [[0, 1]]
    res = run_scenario(path)
    assert res.ok, res.error
    t, x1, f = res.table[:, 0], res.signal("mass1.x1"), res.signal("mass2.Fpulse")
    switches = np.floor((t - t_first) / period + 1e-9) + 1          # switches done by each row
    np.testing.assert_array_equal(f, np.where(np.maximum(switches, 0) % 2 == 1, amp, 0.0))
    assert abs(pulse_x1(10.0, t_first, period, amp) - exact_x1(10.0)) > 1e-2       # the pulses matter
    # measured: 4.4e-6 (h = 1e-3) and 5.5e-6 (h = 0.1); each switch handled at the next
    # communication point instead gives 3.6e-5 and 2.7e-3
    for i in np.linspace(0, len(t) - 1, 11).astype(int)[1:]:
        assert abs(x1[i] - pulse_x1(float(t[i]), t_first, period, amp)) < 2e-5, t[i]
