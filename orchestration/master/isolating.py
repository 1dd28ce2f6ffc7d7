"""Which FMUs of a run load in helper processes (``--isolate``: the whole run in one,
master/grouped.py; ``isolate="each"`` and ``isolation = "process"``: one per FMU,
master/isolated.py), what that takes from a checked structure, and the run options that cannot
follow the FMUs into a helper.

* ``isolate="each"`` puts every member of a model-exchange group (master/megroups.py) in a
  process of its own, where one CVode cannot integrate them together: the groups are formed
  again, as ``isolation = "process"`` on the members forms them (no group; their connections are
  exchanged at communication points), and ``check``'s notes say so.
* A ``loader`` (``execute``, ``Execution``) loads FMUs into this process: a helper process loads
  its FMUs its own way, so a loader with FMUs in helpers is refused rather than ignored.
* Under ``--isolate`` an observer that needs every FMU call in the master (the profiler) makes the
  run fall back to a helper per FMU (master/grouped.py), which would split a model-exchange group
  and change its results: refused, naming the group.
"""
from __future__ import annotations

from orchestration.errors import UsageError
from orchestration.master.megroups import model_exchange_groups, set_order


def isolate_all(st, how: str = "group") -> list[str]:
    """Isolate every FMU of a checked structure (``how``: "group", the whole run in one helper,
    master/grouped.py; "each", a helper per FMU, master/isolated.py); the problems, else []."""
    from orchestration.fmi.channel import unavailable

    fmus = [cs for cs in st.components if not (st.no_fmi and cs.itf.fmi_version == "python")]
    why = unavailable() if fmus else None
    if why is not None:
        return [f"--isolate: {why}"]
    st.isolate = "group" if how == "group" and fmus else "none"
    if how == "each" and fmus:
        _, before = model_exchange_groups(st.components, set_order(st.init_ops))
        for cs in fmus:
            cs.isolation = "process"
        st.me_groups, after = model_exchange_groups(st.components, set_order(st.init_ops))
        st.notes = [n for n in st.notes if n not in before] + after
    return []


def in_helpers(st) -> list[str]:
    """The components whose FMU a helper process loads (all of them under ``--isolate``)."""
    if st.isolate == "group":
        return [cs.name for cs in st.components if not (st.no_fmi and cs.itf.fmi_version == "python")]
    return [cs.name for cs in st.components if cs.isolation == "process"]


def run_refusal(st, loader, calls_here: bool) -> str | None:
    """Why the structure cannot run as asked, or None: ``loader`` (None: the process's default)
    with FMUs loaded in helper processes; ``--isolate`` with ``calls_here`` (an observer needs
    every FMU call in the master: the profiler) and a model-exchange group."""
    helpers = in_helpers(st)
    if loader is not None and helpers:
        how = "--isolate: every FMU in one helper process" if st.isolate == "group" else \
            "isolation = \"process\""
        return (f"a loader loads FMUs into this process, and {_names(helpers)} load{'s' if len(helpers) == 1 else ''} "
                f"in a helper process ({how}), which loads its FMUs its own way: run without the "
                f"loader, or without isolation")
    if st.isolate == "group" and calls_here and st.me_groups:
        group = st.me_groups[0]
        members = ", ".join(st.components[c].name for c in group.members)
        return (f"--isolate with --profile: the profiler needs every FMU call in the master, so --isolate "
                f"would put each FMU in a helper process of its own, and the model-exchange group {members} "
                f"(integrated by one CVode in one process) cannot be split; profile without --isolate, "
                f"or run --isolate without --profile")
    return None


def refuse(st, loader, calls_here: bool) -> None:
    """Raise :class:`UsageError` (exit 2) with :func:`run_refusal`'s reason, if any."""
    why = run_refusal(st, loader, calls_here)
    if why is not None:
        raise UsageError(why)


def _names(names: list[str], limit: int = 6) -> str:
    s = ", ".join(names[:limit])
    return s + (f" and {len(names) - limit} more" if len(names) > limit else "")
