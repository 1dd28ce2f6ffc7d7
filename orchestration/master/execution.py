"""Execution: the only code that calls FMI (or, with ``--no-fmi``, the blocks' Python classes).

One loop for both modes. Per base tick k (t = t0 + k*h, never accumulated):

1. phase A: the SystemStructure's set/get operations in dependency order (batched per component);
2. a NaN/Inf check of every value got, and the recorder row;
3. phase B: late (non-feedthrough) input sets and ``doStep`` of every component that is due
   (component with step multiple m: every m-th tick, step m*h; inputs held in between).

Every value lives in one float array ``ext``: the outputs got this tick, their copies from the
previous tick (delayed edges) and the fixed input values, so an input set is one ``np.take`` into a
preallocated buffer plus one FMI call on cached ctypes arrays. Every FMI status is checked (a
Discard is a failure: ``FMU2Slave.doStep`` would hide it, FMPy #534), every Error-status log
message of an FMU fails the run, and every instance is released in ``finally`` except one that
returned Fatal (PythonFMU defect A: calling into it again can crash the process).
"""
from __future__ import annotations

import gc
import math
import sys
import time as _time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from orchestration.errors import SimulationError
from orchestration.fmi.instance import open_fmu
from orchestration.fmi.loader import FmuLoader, default_loader, exit_main, exit_process, fmu_libraries_loaded
from orchestration.master.recorder import Recorder, write_json
from orchestration.master.result import RunResult
from orchestration.master.structure import CompStructure, SystemStructure

# Imported from here by the commands and scripts (``from orchestration.master.execution import exit_main``).
__all__ = ["RunResult", "execute", "horizon", "exit_main", "exit_process", "fmu_libraries_loaded"]


# ============================================================================================
# the no-FMI adapter: a block's Python class
# ============================================================================================
class _PyComponent:
    """A block's Python class driven directly (the no-FMI mode)."""

    def __init__(self, cs: CompStructure, t0: float, stop: float):
        from components.core.block import ParamValues
        from components.registry import block_class

        self.name = cs.name
        self.cs = cs
        cls = block_class(cs.registry_name)
        values = ParamValues(cls.Params)   # the same assembly as the FMU face's
        for var, v in cs.params:
            values.set(var.name, v)
        self.t = t0
        try:
            self.block = cls(values.params())
        except Exception as exc:  # noqa: BLE001
            raise SimulationError(cs.name, t0, f"invalid parameters: {type(exc).__name__}: {exc}") from exc
        in_pos = {n: i for i, n in enumerate(v.name for v in cs.itf.of("input"))}
        out_pos = {n: i for i, n in enumerate(v.name for v in cs.itf.of("output"))}
        self.u = cls.default_inputs()
        self._in_pos, self._out_pos = in_pos, out_pos
        self._y = None

    def make_set(self, names: list[str], ext: np.ndarray, src: np.ndarray) -> Callable[[float], None]:
        pos = np.array([self._in_pos[n] for n in names], dtype=np.intp)
        u = self.u

        def op(t: float) -> None:
            u[pos] = ext[src]
            self._y = None
        return op

    def make_get(self, names: list[str], ext: np.ndarray, lo: int, hi: int) -> Callable[[float], None]:
        pos = np.array([self._out_pos[n] for n in names], dtype=np.intp)
        contiguous = bool(len(pos) and np.all(np.diff(pos) == 1))
        a, b = (int(pos[0]), int(pos[-1]) + 1) if contiguous else (0, 0)
        name = self.name

        def op(t: float) -> None:
            y = self._y
            if y is None:
                try:
                    # The block's own clock, as an FMU keeps it (previous point + step size): it
                    # can differ from t0 + k*h by an ulp, and FMU and no-FMI runs must agree.
                    y = self.block.outputs(self.t, self.u)
                except Exception as exc:  # noqa: BLE001
                    raise SimulationError(name, t, f"{type(exc).__name__}: {exc}") from exc
                self._y = y
            ext[lo:hi] = y[a:b] if contiguous else y[pos]
        return op

    def make_step(self) -> Callable[[float, float], None]:
        name, block, u = self.name, self.block, self.u

        def op(t: float, dt: float) -> None:
            try:
                block.advance(t, dt, u)
            except Exception as exc:  # noqa: BLE001
                raise SimulationError(name, t, f"{type(exc).__name__}: {exc}") from exc
            self.t = t + dt
            self._y = None
        return op

    def close(self, failed: bool) -> None:
        pass


def horizon(st: SystemStructure, stop: float | None = None) -> tuple[float, int]:
    """(stop time, number of base ticks) of a run of ``st`` to ``stop`` (default and upper bound:
    the scenario's stop): where a run's tick count comes from, computed once and passed on."""
    scen = st.scenario
    if stop is None or float(stop) >= scen.stop:
        return scen.stop, scen.n_steps
    return float(stop), int(round((float(stop) - scen.start) / scen.step))


def execute(st: SystemStructure, out_dir: Path | None = None, progress: bool | None = None,
            stop: float | None = None, profile: bool = False, *, ticks: int | None = None,
            loader: FmuLoader | None = None) -> RunResult:
    """Run the structure; never raises for a simulation failure (see ``RunResult.ok``).

    ``ticks``: the number of base ticks when the caller has derived it already (:func:`horizon`);
    ``loader``: where FMUs are extracted and wrapped (default: the process's loader)."""
    scen = st.scenario
    t0, h = scen.start, scen.step
    t_stop, n_steps = horizon(st, stop)
    n_steps = n_steps if ticks is None else int(ticks)
    loader = loader if loader is not None else default_loader()
    comps = st.components
    n = len(comps)

    # -- value layout: outputs got (contiguous per get op), previous copies, fixed values ------
    pos: dict[tuple[int, str], int] = {}
    get_ranges = []
    k = 0
    for ci, kind, names in st.phase_a:
        if kind == "get":
            get_ranges.append((k, k + len(names)))
            for nm in names:
                pos[(ci, nm)] = k
                k += 1
    n_out = k
    delayed_srcs = sorted({pos[(s.comp, s.var)] for cs in comps for s in cs.inputs.values() if s.kind == "delayed"})
    prev_pos = {p: n_out + i for i, p in enumerate(delayed_srcs)}
    consts: list[float] = []
    src_index: dict[tuple[int, str], int] = {}
    base_const = n_out + len(delayed_srcs)
    ext_init_delayed: dict[int, float] = {}
    for ci, cs in enumerate(comps):
        for iname, s in cs.inputs.items():
            if s.kind == "output":
                src_index[(ci, iname)] = pos[(s.comp, s.var)]
            elif s.kind == "fixed":
                src_index[(ci, iname)] = base_const + len(consts)
                consts.append(float(s.value))
            else:
                # A delayed edge reads the previous tick's copy; before the first tick, its initial value.
                # Two edges from one source with different initial values need their own slots.
                slot = base_const + len(consts)
                consts.append(float(s.value))
                src_index[(ci, iname)] = ("delayed", slot, prev_pos[pos[(s.comp, s.var)]])  # type: ignore[assignment]
    # Delayed edges: at tick 0 read their initial slot; from tick 1 on the shared previous copy.
    ext = np.zeros(base_const + len(consts))
    ext[base_const:] = consts
    prev_src = np.array(delayed_srcs, dtype=np.intp)
    prev_dst = np.array([prev_pos[p] for p in delayed_srcs], dtype=np.intp)

    def source_positions(ci: int, names: list[str], first_tick: bool) -> np.ndarray:
        out = []
        for nm in names:
            s = src_index[(ci, nm)]
            if isinstance(s, tuple):
                out.append(s[1] if first_tick else s[2])
            else:
                out.append(s)
        return np.array(out, dtype=np.intp)

    rec_pos = np.array([pos[r] for r in st.recorded], dtype=np.intp)
    columns = ["time"] + [f"{comps[ci].name}.{v}" for ci, v in st.recorded]
    units = {f"{comps[ci].name}.{v}": comps[ci].itf.variables[v].unit for ci, v in st.recorded}
    interval = scen.output_interval
    n_rows = n_steps // interval + 2
    csv_path = npz_path = None
    if out_dir is not None:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        csv_path = out_dir / f"{scen.source.stem}.csv"
        npz_path = out_dir / f"{scen.source.stem}.npz"
    rec = Recorder(st.column_names(), n_rows, csv_path)

    adapters: list[Any] = []
    error: SimulationError | None = None
    wall0 = _time.perf_counter()
    k = 0
    prof = None
    try:
        if st.no_fmi:
            for cs in comps:
                adapters.append(_PyComponent(cs, t0, t_stop))
        else:
            for cs in comps:
                open_fmu(cs, loader, t0, t_stop, adapters)   # registered in adapters before it initialises

        def build_ops(first_tick: bool):
            ops_a = []
            gi = 0
            for ci, kind, names in st.phase_a:
                m = comps[ci].step_multiple
                if kind == "set":
                    ops_a.append((ci, m, adapters[ci].make_set(names, ext, source_positions(ci, names, first_tick))))
                else:
                    lo, hi = get_ranges[gi]
                    gi += 1
                    ops_a.append((ci, m, adapters[ci].make_get(names, ext, lo, hi)))
            ops_b = []
            for ci, names in st.phase_b:
                setter = adapters[ci].make_set(names, ext, source_positions(ci, names, first_tick)) if names else None
                ops_b.append((ci, comps[ci].step_multiple, setter, adapters[ci].make_step()))
            return ops_a, ops_b

        first_a, first_b = build_ops(True)
        ops_a, ops_b = build_ops(False) if len(prev_src) else (first_a, first_b)
        multirate = any(c.step_multiple > 1 for c in comps)
        if profile:
            prof = {c.name: {"set": 0.0, "get": 0.0, "step": 0.0} for c in comps}
            prof["(master)"] = {"total": 0.0}
            ops_a, ops_b, first_a, first_b = (_profiled_a(ops_a, comps, prof), _profiled_b(ops_b, comps, prof),
                                              _profiled_a(first_a, comps, prof), _profiled_b(first_b, comps, prof))
        # A bar appears once a run has taken PROGRESS_AFTER_S of wall time, on a terminal only.
        show_progress = sys.stderr.isatty() if progress is None else bool(progress)
        bar = None
        # The loop makes no reference cycles; the FMI calls make many short-lived lists, which
        # trigger collections that cost more than the blocks themselves on light models.
        gc_was_enabled = gc.isenabled()
        gc.disable()
        update_every = max(1, n_steps // 200)
        pa, pb = first_a, first_b
        loop0 = _time.perf_counter()   # the profile's master share is the loop's, not the set-up's
        for k in range(n_steps + 1):
            t = t0 + k * h
            if k == 1:
                pa, pb = ops_a, ops_b
            if multirate:
                for ci, m, op in pa:
                    if k % m == 0:
                        op(t)
            else:
                for _, _, op in pa:
                    op(t)
            if n_out:
                s = ext[:n_out].sum()
                if not math.isfinite(s):
                    _raise_nonfinite(ext[:n_out], pos, comps, t)
            if k % interval == 0 or k == n_steps:
                rec.append(t, ext[rec_pos])
            if k == n_steps:
                break
            if multirate:
                for ci, m, setter, step in pb:
                    if k % m == 0:
                        if setter is not None:
                            setter(t)
                        step(t, min(m, n_steps - k) * h)
            else:
                for _, _, setter, step in pb:
                    if setter is not None:
                        setter(t)
                    step(t, h)
            if len(prev_src):
                ext[prev_dst] = ext[prev_src]
            if k % update_every == 0 and show_progress:
                if bar is None and _time.perf_counter() - wall0 > PROGRESS_AFTER_S:
                    bar = _progress(n_steps, t_stop - t0, k)
                elif bar is not None:
                    bar.update(update_every)
        if bar is not None:
            bar.close()
    except SimulationError as exc:
        error = exc
    except KeyboardInterrupt:
        error = SimulationError("(master)", t0 + k * h, "interrupted by the user")
    finally:
        if "gc_was_enabled" in locals() and gc_was_enabled:
            gc.enable()
        wall = _time.perf_counter() - wall0
        loop_wall = _time.perf_counter() - loop0 if "loop0" in locals() else 0.0
        for a in adapters:
            try:
                a.close(error is not None)
            except Exception:  # noqa: BLE001 - releasing must not hide the run's own error
                pass
        rec.close()
    res = RunResult(columns, rec.table.copy(), units, error is None, error, str(scen.source), csv_path, None,
                    wall, k, (k * h), None, (loop0 - wall0) if "loop0" in locals() else wall, st)
    if prof is not None:
        # Per base step: each component's set/get/doStep time, and the master's own share (the
        # loop's wall time minus all of those: scheduling, NaN check, recording, delayed copies).
        total = sum(v for c in comps for v in prof[c.name].values())
        prof["(master)"]["total"] = max(0.0, loop_wall - total)
        res.profile = {name: {kk: vv / max(1, k) for kk, vv in d.items()} for name, d in prof.items()}
    if out_dir is not None:
        rec.write_npz(npz_path)
        res.npz_path = npz_path
        info = {"scenario": str(scen.source), "mode": "no-fmi" if st.no_fmi else "fmu", "ok": res.ok,
                "error": None if error is None else {"component": error.component, "time": error.time,
                                                     "variable": error.variable, "message": error.message},
                "start": t0, "stop": t_stop, "step": h, "steps_done": k, "wall_time_s": wall, "setup_time_s": res.setup_time,
                "real_time_factor": res.real_time_factor, "csv": csv_path.name, "npz": npz_path.name,
                "algorithm": st.algorithm}
        if res.profile:
            info["profile_s_per_step"] = res.profile
        write_json(out_dir / "run.json", info)
    return res


def _raise_nonfinite(vals: np.ndarray, pos: dict, comps, t: float) -> None:
    bad = np.flatnonzero(~np.isfinite(vals))
    if len(bad) == 0:
        return  # a finite overflow of the sum, not a NaN
    inv = {p: key for key, p in pos.items()}
    ci, var = inv[int(bad[0])]
    raise SimulationError(comps[ci].name, t, f"output is {vals[bad[0]]} (NaN/Inf)", var)


def _profiled_a(ops, comps, prof):
    pc = _time.perf_counter
    out = []
    for ci, m, op in ops:
        d = prof[comps[ci].name]
        key = "get" if "make_get" in op.__qualname__ else "set"

        def wrapped(t, op=op, d=d, key=key):
            a = pc()
            op(t)
            d[key] += pc() - a
        out.append((ci, m, wrapped))
    return out


def _profiled_b(ops, comps, prof):
    pc = _time.perf_counter
    out = []
    for ci, m, setter, step in ops:
        d = prof[comps[ci].name]

        def wset(t, setter=setter, d=d):
            a = pc()
            setter(t)
            d["set"] += pc() - a

        def wstep(t, dt, step=step, d=d):
            a = pc()
            step(t, dt)
            d["step"] += pc() - a
        out.append((ci, m, wset if setter is not None else None, wstep))
    return out


PROGRESS_AFTER_S = 2.0


def _progress(n_steps: int, horizon: float, done: int):
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return None
    return tqdm(total=n_steps, initial=done, unit="step", unit_scale=True, desc=f"simulating {horizon:g} s",
                leave=False, file=sys.stderr)
