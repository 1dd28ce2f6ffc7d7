"""ParamValues: scalar settings (FMI variable names) -> a block's Params, as the faces and no-FMI use it."""
from __future__ import annotations

import re

import pytest

from components.core.block import ParamValues, ParameterError, check_count, check_finite_number, time_slack
from components.generic.linear import Lag
from components.generic.saturation import Saturation3
from components.helideck.controller import HelideckStbPpc


def test_scalars_and_vector_elements_are_converted_to_their_kind():
    pv = ParamValues(HelideckStbPpc.Params)
    pv.set("k2[2]", 7)                 # a vector element: float
    pv.set("n_sub", 2.0)               # an integer
    pv.set("funnel_guard", 0.0)        # a boolean
    p = pv.params()
    assert p.k2 == (3000.0, 7.0, 1500.0) and type(p.k2[1]) is float
    assert p.n_sub == 2 and type(p.n_sub) is int and p.funnel_guard is False
    assert pv.params() == HelideckStbPpc.Params(k2=(3000.0, 7.0, 1500.0), n_sub=2, funnel_guard=False)


def test_defaults_give_the_default_params_and_a_snapshot_restores():
    pv = ParamValues(Saturation3.Params)
    assert pv.params() == Saturation3.Params()
    snap = pv.snapshot()
    pv.set("upper[3]", 1.0)
    assert pv.params().upper[2] == 1.0
    pv.restore(snap)
    assert pv.params() == Saturation3.Params()


def test_an_unknown_name_lists_the_available_ones_and_bad_values_fail_in_params():
    pv = ParamValues(Lag.Params)
    with pytest.raises(KeyError, match=r"no parameter 'tau'; available: T, K, x0"):
        pv.set("tau", 1.0)
    pv.set("T", -1.0)
    with pytest.raises(ParameterError, match=r"T: expected a finite time constant > 0 s, got -1.0"):
        pv.params()


@pytest.mark.parametrize("value, minimum, ok", [
    (1, 1, True), (7, 1, True), (0, 0, True), (0, 1, False), (-1, 0, False),
    (True, 1, False), (False, 0, False),          # a bool is not a count
    (2.0, 1, False), ("3", 1, False), (None, 1, False)])
def test_a_count_is_an_int_at_least_its_minimum(value, minimum, ok):
    if ok:
        check_count("n", value, minimum)
    else:
        with pytest.raises(ParameterError, match=rf"n: expected an integer >= {minimum}, got {value!r}"):
            check_count("n", value, minimum)


def test_every_block_refuses_a_bool_for_its_sub_steps():
    """The AUV blocks refused n_sub = true and the helideck ones took it as 1: one check now."""
    from components.auv.plant import AuvPlant
    from components.helideck.plant import HelideckPlant

    for cls in (AuvPlant, HelideckPlant):
        with pytest.raises(ParameterError, match=r"n_sub: expected an integer >= 1, got True"):
            cls.Params(n_sub=True)


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf"), "1.0", None, [1.0]])
def test_a_scalar_parameter_must_be_one_finite_number(value):
    with pytest.raises(ParameterError, match=rf"a: expected a finite number, got {re.escape(repr(value))}"):
        check_finite_number("a", value)


def test_a_source_refuses_a_parameter_that_is_not_a_number_with_a_parameter_error():
    from components.generic.sources import SineParams
    from components.mpc.sources import PulseParams

    with pytest.raises(ParameterError, match=r"frequency: expected a finite number, got 'fast'"):
        SineParams(frequency="fast")          # was a TypeError out of math.isfinite
    with pytest.raises(ParameterError, match=r"t_start: expected a finite number, got nan"):
        PulseParams(t_start=float("nan"))


def test_an_event_at_k_h_is_reached_despite_the_rounding_of_t0_plus_k_h():
    from components.generic.sources import Step, StepParams

    below = 0.3 - 5.551115123125783e-17   # the double just below 0.3: a clock one rounding short
    assert below < 0.3 and time_slack(below) == 1e-12
    step = Step(StepParams(t_step=0.3, y0=0.0, y1=1.0))
    assert step.outputs(below, None)[0] == 1.0 and step.outputs(3 * 0.1, None)[0] == 1.0
    assert step.outputs(0.3 - 1e-9, None)[0] == 0.0   # well before the event: not reached
