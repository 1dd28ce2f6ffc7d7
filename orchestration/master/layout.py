"""Where every value of the loop lives: one float array ``ext``, laid out once per run.

``ext`` holds, in this order:

1. the outputs got this tick, contiguous per get operation (``get_ranges``), in phase-A order;
2. their copies from the previous tick, for delayed edges (``prev_dst`` <- ``prev_src`` after
   every tick);
3. the fixed input values, and each delayed edge's initial value (read at tick 0 only);
4. one slot per transformed connection element (``factor``/``offset`` or ``map``), written from
   its source just before its input is set (:meth:`ValueLayout.with_transforms`); a run
   without a transformation has none, and its sets are exactly the ones it always had;
5. one slot per recorded value that is no output got anyway (a local, an input, a parameter:
   :class:`~orchestration.master.recorded.ExtraRecords`), filled at the end of phase A.

So an input set is one ``np.take`` of its source positions into a preallocated buffer, and a get
writes straight into its slice.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from orchestration.errors import SimulationError
from orchestration.fmi.calls import LINEAR, MAP, PlanCall
from orchestration.master.items import item_checks
from orchestration.master.recorded import ExtraRecords
from orchestration.master.structure import SystemStructure


class ValueLayout:
    """Positions in ``ext`` of every output, delayed copy, fixed value and recorded column."""

    def __init__(self, st: SystemStructure):
        comps = st.components
        self.comps = comps
        pos: dict[tuple[int, str], int] = {}
        self.get_ranges: list[tuple[int, int]] = []
        k = 0
        for ci, kind, names in st.phase_a:
            if kind == "get":
                self.get_ranges.append((k, k + len(names)))
                for nm in names:
                    pos[(ci, nm)] = k
                    k += 1
        self.n_out = k
        self.pos = pos
        delayed_srcs = sorted({pos[(s.comp, s.var)] for cs in comps for s in cs.inputs.values() if s.kind == "delayed"})
        prev_pos = {p: self.n_out + i for i, p in enumerate(delayed_srcs)}
        self._src_index, consts = self._sources(comps, pos, prev_pos, self.n_out + len(delayed_srcs))
        n_fixed = self.n_out + len(delayed_srcs) + len(consts)
        # (component, input) -> (its slot, its Transform) for transformed connection elements
        self._transformed = {(ci, iname): (n_fixed + i, s.transform) for i, (ci, iname, s) in enumerate(
            (ci, iname, s) for ci, cs in enumerate(comps) for iname, s in cs.inputs.items() if s.transform is not None)}
        # 5. the recorded values that are no output got each tick (master/recorded.py); none by default
        self.extras = ExtraRecords(st, pos, n_fixed + len(self._transformed))
        self.ext = np.zeros(n_fixed + len(self._transformed) + self.extras.size)
        self.ext[self.n_out + len(delayed_srcs):n_fixed] = consts
        self.prev_src = np.array(delayed_srcs, dtype=np.intp)
        self.prev_dst = np.array([prev_pos[p] for p in delayed_srcs], dtype=np.intp)
        self.rec_pos = np.array([pos[r] if r in pos else self.extras.pos[r] for r in st.recorded], dtype=np.intp)
        self.columns = ["time"] + [f"{comps[ci].name}.{v}" for ci, v in st.recorded]
        self.units = {f"{comps[ci].name}.{v}": comps[ci].itf.variables[v].unit for ci, v in st.recorded}

    @staticmethod
    def _sources(comps, pos, prev_pos, base_const):
        """Each input's source position (an output, or a fixed value's slot; for a delayed edge,
        (its initial slot, the previous copy)), and the fixed values to store."""
        consts: list[float] = []
        src_index: dict[tuple[int, str], int | tuple[int, int]] = {}
        for ci, cs in enumerate(comps):
            for iname, s in cs.inputs.items():
                if s.kind == "output":
                    src_index[(ci, iname)] = pos[(s.comp, s.var)]
                elif s.kind == "fixed":
                    src_index[(ci, iname)] = base_const + len(consts)
                    consts.append(float(s.value))
                else:
                    # A delayed edge reads its initial value at tick 0, the shared previous copy from
                    # tick 1 on. Two edges from one source with different initial values need their own slots.
                    slot = base_const + len(consts)
                    consts.append(float(s.value))
                    src_index[(ci, iname)] = (slot, prev_pos[pos[(s.comp, s.var)]])
        return src_index, consts

    @property
    def has_delayed(self) -> bool:
        return len(self.prev_src) > 0

    def _raw(self, ci: int, nm: str, first_tick: bool) -> int:
        s = self._src_index[(ci, nm)]
        if isinstance(s, tuple):
            return s[0] if first_tick else s[1]
        return s

    def _reads_transformed(self, ci: int, nm: str, first_tick: bool) -> bool:
        """The input reads its transformed slot (a delayed edge's initial value is read as given)."""
        return (ci, nm) in self._transformed and not (first_tick and isinstance(self._src_index[(ci, nm)], tuple))

    def sources(self, ci: int, names: list[str], first_tick: bool) -> np.ndarray:
        """Positions in ``ext`` that component ``ci``'s inputs ``names`` are set from."""
        return np.array([self._transformed[(ci, nm)][0] if self._reads_transformed(ci, nm, first_tick)
                         else self._raw(ci, nm, first_tick) for nm in names], dtype=np.intp)

    def with_transforms(self, ci: int, names: list[str], first_tick: bool, setter: Callable[[float], None]
                        ) -> Callable[[float], None]:
        """``setter`` (the set of component ``ci``'s inputs ``names``), preceded by the writing of
        the transformed slots it reads and the item checks of its Enumeration inputs driven by an
        integer (master/items.py); ``setter`` itself when it has neither.

        The operation of tick 0 is wrapped too where its only transformed input is a delayed edge
        (which reads its initial value as given then), so that the C loop's plan of tick 0 has the
        calls of the later ticks, the transformation marked as not done at tick 0."""
        mine = [nm for nm in names if (ci, nm) in self._transformed]
        checks = [c.operation(first_tick) for c in item_checks(self, ci, names)]   # master/items.py
        if not mine and not checks:
            return setter
        todo = [(self._raw(ci, nm, first_tick), *self._transformed[(ci, nm)]) for nm in names
                if self._reads_transformed(ci, nm, first_tick)]
        ext = self.ext
        linear = [(r, d, tr) for r, d, tr in todo if tr.kind == "linear"]
        mapped = [(r, d, tr) for r, d, tr in todo if tr.kind != "linear"]
        raw, dst = (np.array([x[i] for x in linear], dtype=np.intp) for i in (0, 1))
        factor, offset = np.array([tr.factor for *_, tr in linear]), np.array([tr.offset for *_, tr in linear])

        def op(t: float) -> None:
            if len(raw):
                ext[dst] = ext[raw] * factor + offset
            for r, d, tr in mapped:
                ext[d] = tr.apply(ext[r:r + 1])[0]
            for check, _call in checks:
                check(t)
            setter(t)
        if hasattr(setter, "plan"):
            op.plan = ([self._transform_call(ci, nm, first_tick) for nm in mine] + [call for _check, call in checks]  # type: ignore[attr-defined]  # an operation carries its plan
                       + setter.plan)
        return op

    def _transform_call(self, ci: int, nm: str, first_tick: bool) -> PlanCall:
        """The C loop's call (master/cloop.py) that writes input ``nm``'s transformed slot, as the
        closure of :meth:`with_transforms` does (no source where it reads none at this tick)."""
        slot, tr = self._transformed[(ci, nm)]
        src = (np.array([self._raw(ci, nm, first_tick)], dtype=np.intp)
               if self._reads_transformed(ci, nm, first_tick) else None)
        dst = np.array([slot], dtype=np.intp)
        name = f"{self.comps[ci].name}.{nm}"
        return self.transform_call(tr, src, dst, f"the factor/offset of {name}" if tr.kind == "linear"
                                   else f"the map of {name}")

    @staticmethod
    def transform_call(tr, src: np.ndarray | None, dst: np.ndarray, call: str) -> PlanCall:
        """The C loop's call of Transform ``tr`` from ``ext[src]`` into ``ext[dst]``."""
        # computed in C without the GIL: a plan of native FMUs still releases it once per chunk
        if tr.kind == "linear":
            return PlanCall(LINEAR, 0, "Float64", 0, 0, n=1, src=src, dst=dst, buf=np.array([tr.factor, tr.offset]),
                            hold_gil=False, call=call)
        keys = np.array([a for a, _b in tr.pairs], dtype=np.float64)
        targets = np.array([b for _a, b in tr.pairs], dtype=np.float64)
        return PlanCall(MAP, 0, "Float64", 0, 0, n=len(tr.pairs), src=src, dst=dst, buf=keys, values=targets,
                        hold_gil=False, call=call)

    def raw_source(self, ci: int, nm: str, first_tick: bool) -> int:
        """The position in ``ext`` input ``nm`` of component ``ci`` is set from, before any
        transformation (its source output, fixed value, initial value or previous copy)."""
        return self._raw(ci, nm, first_tick)

    def transform_of(self, ci: int, nm: str, first_tick: bool):
        """The Transform the input's set applies at that tick, or None."""
        return self._transformed[(ci, nm)][1] if self._reads_transformed(ci, nm, first_tick) else None

    def nonfinite_error(self, t: float) -> SimulationError | None:
        """The error naming the first output got this tick that is NaN or Inf, or None (a finite
        overflow of the loop's sum check)."""
        vals = self.ext[:self.n_out]
        bad = np.flatnonzero(~np.isfinite(vals))
        if len(bad) == 0:
            return None
        inv = {p: key for key, p in self.pos.items()}
        ci, var = inv[int(bad[0])]
        return SimulationError(self.comps[ci].name, t, f"output is {vals[bad[0]]} (NaN/Inf)", var)
