"""The one "did you mean" (orchestration.errors.closest) and the guard that keeps it the only one."""
from pathlib import Path

from orchestration.errors import closest

PROJECT = Path(__file__).resolve().parents[2]


def test_the_nearest_names_come_best_first_and_at_most_n():
    names = ["plant", "planet", "plan", "pilot", "observer"]
    assert closest("plnt", names) == ["plant", "planet", "plan"]   # ratios 0.89, 0.8, 0.75
    assert closest("plnt", names, n=1) == ["plant"]


def test_a_name_like_none_of_the_choices_gets_no_suggestion_unless_the_cutoff_is_0():
    ports = ["u_in", "y_out", "reset"]
    assert closest("u", ports) == []                     # "u" vs "u_in" scores 0.4 < 0.6
    assert closest("u", ports, cutoff=0.0)[0] == "u_in"   # the useful hint of swap's messages


def test_any_iterable_of_names_is_accepted():
    table = {"step": 1, "stop": 2, "start": 3}
    assert closest("stpo", table) == closest("stpo", tuple(table)) == closest("stpo", iter(table))
    assert closest("stpo", table)[0] == "stop"
    assert closest("x", []) == []


def test_no_other_module_computes_its_own_suggestions():
    own = [str(p.relative_to(PROJECT)) for root in ("orchestration", "components") for p in (PROJECT / root).rglob("*.py")
           if "get_close_matches" in p.read_text() and p.name != "errors.py"]
    assert own == []
