"""String values in the loop: String-to-String connections and recorded String outputs.

Strings are kept out of the loop's float array (master/layout.py). Each is an extra phase-A
operation appended after the scheduled ones, so it runs when every output of the tick has been
got and nothing has stepped: a transfer gets the sources' texts (one batched ``GetString`` per
source component) and sets them on the destination (one ``SetString``, skipped when unchanged);
a record keeps (t, text) each time a recorded String output changes, for run.json. A scenario
without Strings gets no operation at all. The operations have no C plan: the C loop calls them
back as their Python closures (master/cloop.py).
"""
from __future__ import annotations

from typing import Callable, Sequence

from orchestration.fmi import typed
from orchestration.fmi.adapter import ComponentAdapter
from orchestration.master.kinds import OpKind


def make_get_strings(adapter, names: list[str]):
    """The adapter's own String get (an isolated component's), else the in-process one."""
    own = getattr(adapter, "make_get_strings", None)
    return own(names) if own is not None else typed.make_get_strings(adapter, names)


def make_set_strings(adapter, names: list[str]):
    own = getattr(adapter, "make_set_strings", None)
    return own(names) if own is not None else typed.make_set_strings(adapter, names)


def string_transfers(comps: Sequence, adapters: Sequence[ComponentAdapter]) -> list[tuple[int, OpKind, Callable[[float], None]]]:
    """String-to-String connections, moved once per tick at the end of phase A (every output of
    the tick has been got, nothing has stepped): one batched get per source and one batched set
    per destination. A String that feeds through to a String output reaches the next reader one
    tick later (Strings take no part in the ordering of phase A). [] when the scenario has none."""
    out: list[tuple[int, OpKind, Callable[[float], None]]] = []
    for di, cs in enumerate(comps):
        if not cs.string_inputs:
            continue
        by_src: dict[int, list[tuple[str, str]]] = {}
        for dname, (si, sname) in cs.string_inputs.items():
            by_src.setdefault(si, []).append((dname, sname))
        gets = [(make_get_strings(adapters[si], [s for _d, s in pairs]), [d for d, _s in pairs])
                for si, pairs in by_src.items()]
        order = [d for _get, dnames in gets for d in dnames]
        put = make_set_strings(adapters[di], order)

        def op(t: float, gets=gets, put=put) -> None:
            texts: list[str] = []
            for get, _dnames in gets:
                texts += get(t)
            put(texts, t)
        op.python_only = "String connection"  # type: ignore[attr-defined]  # an operation carries its plan
        out.append((di, "set", op))
    return out


def string_records(st, adapters: Sequence[ComponentAdapter], log: dict[str, list[tuple[float, str]]]
                    ) -> list[tuple[int, OpKind, Callable[[float], None]]]:
    """The recorded String outputs: one batched get per component at the end of phase A of every
    tick it is due, keeping (t, text) whenever a text changes (a change log, not a row per tick)."""
    by_comp: dict[int, list[str]] = {}
    for ci, var in st.strings:
        by_comp.setdefault(ci, []).append(var)
    out: list[tuple[int, OpKind, Callable[[float], None]]] = []
    for ci, names in by_comp.items():
        get = make_get_strings(adapters[ci], names)
        logs = [log[f"{st.components[ci].name}.{n}"] for n in names]

        def op(t: float, get=get, logs=logs) -> None:
            for entries, text in zip(logs, get(t)):
                if not entries or entries[-1][1] != text:
                    entries.append((t, text))
        op.python_only = "recorded String output"  # type: ignore[attr-defined]  # an operation carries its plan
        out.append((ci, "get", op))
    return out


__all__ = ["string_transfers", "string_records"]
