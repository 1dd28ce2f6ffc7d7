"""What the structure accepts as a value of a variable, and which connections move values unchanged.

The rules of ``fmi/vartypes.py`` applied to the variables of an interface: a parameter's value
(type, range, a constant cannot be set), a value the loop holds (a fixed input, a delayed edge's
initial value: within 2^53 for a 64-bit integer type, exact in the loop's float array), and the
connections between types the execution moves at each tick.
"""
from __future__ import annotations

from typing import Any

from orchestration.fmi.describe import Interface, Variable
from orchestration.fmi.vartypes import FLOATS, INT_RANGES, NOT_EXCHANGED, convert, widening_problem

#: Machine types whose values the execution sets and gets at every tick (connections, fixed
#: inputs, recorded outputs: every number, held exactly in the loop's float array; see
#: fmi/typed.py), and those it sets once before initialisation (parameters; a String input's
#: fixed value).
EXCHANGED = frozenset(FLOATS) | frozenset(INT_RANGES) | {"Boolean", "Enumeration"}
PARAMETER_TYPES = EXCHANGED | {"String"}
_EXACT = 2 ** 53   # integers beyond it are not exact in the loop's float array


def parameter_value(itf: Interface, var: Variable, v: Any) -> tuple[Any, str | None]:
    """Value ``v`` as parameter ``var`` takes it (an enumeration item's value), or why it cannot."""
    value, problem = convert(var.name, var.fmi_type or var.type, var.machine_type, v, itf.items(var), var.min, var.max)
    if problem:
        return None, problem
    if var.machine_type not in PARAMETER_TYPES:
        return None, f"{var.name} is of type {var.fmi_type or var.type}, which this master does not set"
    if var.parent and var.machine_type == "String":
        return None, f"{var.parent} is an array of Strings, which this master does not set"
    if var.variability == "constant":
        return None, f"{var.name} is a constant and cannot be set"
    return value, None


def type_name(v: Variable) -> str:
    return v.fmi_type or v.type


def connection_type_problem(src: Interface, sv: Variable, dst: Interface, dv: Variable) -> str | None:
    """Refuses a connection that would change values (narrowing, float -> integer, String ->
    number) and one between types the execution does not move, naming both types. An integer
    into an Enumeration is accepted: its values are checked against the items as the run goes."""
    why = widening_problem(sv.machine_type, src.items(sv), dv.machine_type, dst.items(dv))
    if why and sv.machine_type in INT_RANGES and dv.machine_type == "Enumeration":
        why = None     # an integer into an Enumeration: each value is checked against the items (master/items.py)
    if why:
        return f"type mismatch {sv.name} ({type_name(sv)}) -> {dv.name} ({type_name(dv)}): {why}"
    for v in (sv, dv):
        if v.machine_type not in EXCHANGED:
            return f"{v.name} is {type_name(v)}: {not_exchanged(v)}"
    return None


def not_exchanged(v: Variable) -> str:
    """Why the execution cannot move values of ``v``'s type at each tick."""
    if v.machine_type == "String":
        return ("String values are moved only by a String-to-String connection (once per tick) or set once from "
                "[components.NAME.inputs], before initialisation; they are not held in the numbers of the loop")
    return NOT_EXCHANGED.get(v.machine_type, "this master exchanges numbers only")


def model_exchange_strings(component: str) -> str:
    """Why a String input or output of a model-exchange component is not exchanged."""
    return f"{component} runs as model exchange, whose String values this master does not exchange"


def loop_value(itf: Interface, var: Variable, v: Any) -> tuple[Any, str | None]:
    """A value the loop holds for ``var`` (a fixed input, a delayed edge's initial value): of its
    type, and for a 64-bit integer type within 2^53, which the loop's float array holds exactly."""
    x, problem = convert(var.name, type_name(var), var.machine_type, v, itf.items(var), var.min, var.max)
    if problem is None and var.machine_type in INT_RANGES and abs(x) > _EXACT:
        problem = f"{var.name} is {type_name(var)}, got {v!r}; expected a value within +-2^53 (exact in the master's value array)"
    return (float(x) if problem is None and var.machine_type in FLOATS else x), problem


def show(value: Any) -> str:
    """A start value as a scenario would write it."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return repr(value)
    return f"{value:g}" if isinstance(value, float) else str(value)
