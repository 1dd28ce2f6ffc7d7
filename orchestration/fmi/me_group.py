"""Several model-exchange FMUs integrated as one system by one CVode instance (issue 25).

The members' continuous states are concatenated into one vector. Every right-hand-side and root
function evaluation sets each member's time and states, then every *link* (an output of one
member feeding an input of another, master/megroups.py), in the schedule's dependency order, so a
member's input always equals its source's output at the solver's own time and states; then the
derivatives (or event indicators) of all members are read. The solver is not restarted at the
communication points: the members' group inputs never jump there. It is restarted after an
event and where an input from outside the group changed (a co-simulation component's output,
held over the step, as for a single model-exchange component).

Events: the integration stops at the earliest next time event of any member, at a zero crossing
of any member's event indicators (CVode's root finding on all of them), and where a member's
``completedIntegratorStep`` asks for one. Each member concerned runs its FMI event iteration
(event mode, discrete updates until none is asked for, continuous-time mode); then the links are
set again, each member whose inputs may take part in a relation (it has event indicators, or the
input is discrete) in event mode with an event iteration of its own, and the solver restarts.

Failures name the member whose call failed and the time, as a single component's do.
"""
from __future__ import annotations

import ctypes
import math
from typing import Any, Callable

import numpy as np

from orchestration.errors import ModelTerminated, SimulationError
from orchestration.fmi.model_exchange import (CVODE_MAX_NUM_STEPS, NonFinite, SolverSettings, _cvode_class,
                                              _HeldInputs, _same_instant)

_PTR = ctypes.POINTER(ctypes.c_double)


class _Member:
    """One member's buffers and its slices of the group's state and indicator vectors."""

    def __init__(self, me, x_lo: int, z_lo: int) -> None:
        self.me, self.fmu = me, me.fmu
        self.nx, self.nz = me.nx, me.nz
        self.x_lo, self.x_hi, self.z_lo, self.z_hi = x_lo, x_lo + me.nx, z_lo, z_lo + me.nz
        self.x, self.z = np.zeros(max(1, self.nx)), np.zeros(max(1, self.nz))
        self.px, self.pz = self.x.ctypes.data_as(_PTR), self.z.ctypes.data_as(_PTR)
        self.get_dx = me.fmu.getContinuousStateDerivatives if me.fmi3 else me.fmu.getDerivatives


class _Guard:
    """The NaN/Inf check of each member's derivatives and indicators (its own _Finite)."""

    def __init__(self, group: "ModelExchangeGroup") -> None:
        self.group = group

    def derivatives(self, t: float, values) -> None:
        for m in self.group.members:
            if m.nx:
                self.group.current = m
                m.me._finite.derivatives(t, values[m.x_lo:m.x_hi])

    def indicators(self, t: float, values) -> None:
        for m in self.group.members:
            if m.nz:
                self.group.current = m
                m.me._finite.indicators(t, values[m.z_lo:m.z_hi])


def _settings(all_settings: list[SolverSettings]) -> SolverSettings:
    """The strictest of the members' settings: the smallest tolerance, max_step and max_events."""
    steps = [s.max_step for s in all_settings if s.max_step is not None]
    return SolverSettings("cvode", min(s.tolerance for s in all_settings), min(steps) if steps else None,
                          min(s.max_events for s in all_settings))


class ModelExchangeGroup:
    """The group of model-exchange slots ``slots`` (master/megroups.py's members, as slots) with
    ``links`` ``(dst slot, dst input, src slot, src output)`` in dependency order. Each member's
    step operation calls :meth:`request`; the group integrates once every member asked for the
    same step."""

    def __init__(self, slots: list, links: list[tuple[int, str, int, str]], settings: list[SolverSettings]) -> None:
        self.slots = slots
        self.names = ", ".join(s.name for s in slots)
        self.link_spec = links
        self.settings = _settings(settings)
        self.members: list[_Member] = []
        self.current: _Member | None = None
        self.time = math.nan
        self._solver: Any = None
        self._due: set[int] = set()
        self._batches: list[tuple[int, Any, Callable, list[int], Callable, list[int]]] = []
        for i, s in enumerate(slots):
            s.group, s.group_index = self, i
            s.group_inputs = {name for d, name, _s, _o in links if d == i}

    # -- set-up ----------------------------------------------------------------------------------
    def _build(self) -> None:
        """The members' buffers, the link batches and the solver, at the first step (every member
        has left initialisation mode then)."""
        x_lo = z_lo = 0
        for s in self.slots:
            self.members.append(_Member(s.me, x_lo, z_lo))
            x_lo, z_lo = x_lo + s.me.nx, z_lo + s.me.nz
        for d, name, src, out in self.link_spec:
            dme, sme = self.slots[d].me, self.slots[src].me
            dvr, svr = dme.variables[name].valueReference, sme.variables[out].valueReference
            last = self._batches[-1] if self._batches else None
            if last is not None and last[0] == d and last[1] is sme.fmu:
                last[3].append(svr)
                last[5].append(dvr)
            else:
                self._batches.append((d, sme.fmu, getattr(sme.fmu, f"get{sme._real}"), [svr],
                                      getattr(dme.fmu, f"set{dme._real}"), [dvr]))
        first = self.slots[0].me
        self.time = first.time
        self.propagate()
        st = self.settings
        self._solver = _cvode_class()(
            nx=x_lo, nz=z_lo, get_x=self._get_x, set_x=self._set_x, get_dx=self._get_dx, get_z=self._get_z,
            get_nominals=self._get_nominals, set_time=self._set_time, input=_HeldInputs(), startTime=self.time,
            maxStep=st.max_step if st.max_step is not None else math.inf, relativeTolerance=st.tolerance,
            maxNumSteps=CVODE_MAX_NUM_STEPS)
        self._solver.guard = _Guard(self)

    # -- the solver's callbacks (ctypes pointers into CVode's vectors) ---------------------------
    def propagate(self) -> None:
        """Every link: the destination input takes its source output as it is now."""
        for _d, _fmu, get, svrs, put, dvrs in self._batches:
            put(dvrs, get(svrs))

    def _get_x(self, ptr, n: int) -> None:
        arr = np.ctypeslib.as_array(ptr, (n,))
        for m in self.members:
            if m.nx:
                self.current = m
                m.fmu.getContinuousStates(m.px, m.nx)
                arr[m.x_lo:m.x_hi] = m.x[:m.nx]

    def _get_nominals(self, ptr, n: int) -> None:
        arr = np.ctypeslib.as_array(ptr, (n,))
        for m in self.members:
            if m.nx:
                self.current = m
                m.fmu.getNominalsOfContinuousStates(m.px, m.nx)
                arr[m.x_lo:m.x_hi] = m.x[:m.nx]

    def _set_x(self, ptr, n: int) -> None:
        arr = np.ctypeslib.as_array(ptr, (n,))
        for m in self.members:
            if m.nx:
                self.current = m
                m.x[:m.nx] = arr[m.x_lo:m.x_hi]
                m.fmu.setContinuousStates(m.px, m.nx)

    def _set_time(self, t: float) -> None:
        for m in self.members:
            self.current = m
            m.fmu.setTime(t)

    def _get_dx(self, ptr, n: int) -> None:
        self.current = None
        self.propagate()
        arr = np.ctypeslib.as_array(ptr, (n,))
        for m in self.members:
            if m.nx:
                self.current = m
                m.get_dx(m.px, m.nx)
                arr[m.x_lo:m.x_hi] = m.x[:m.nx]

    def _get_z(self, ptr, n: int) -> None:
        self.current = None
        self.propagate()
        arr = np.ctypeslib.as_array(ptr, (n,))
        for m in self.members:
            if m.nz:
                self.current = m
                m.fmu.getEventIndicators(m.pz, m.nz)
                arr[m.z_lo:m.z_hi] = m.z[:m.nz]

    # -- stepping --------------------------------------------------------------------------------
    def request(self, slot_index: int, t: float, h: float) -> None:
        """Member ``slot_index`` asks for the step from t to t + h; the last one to ask integrates."""
        self._due.add(slot_index)
        if len(self._due) < len(self.slots):
            return
        self._due.clear()
        if self._solver is None:
            self._build()
        try:
            self._step(t, h)
        finally:
            for s in self.slots:
                s.fatal = s.me.fatal
        for s in self.slots:
            if s.log.error_count:
                s._check(t + h)

    def _step(self, t: float, h: float) -> None:
        if not _same_instant(t, self.time):
            raise SimulationError(self.slots[0].name, t, f"the model-exchange group {self.names} is at "
                                  f"{self.time!r} s, asked to step from {t!r} s")
        solver, time, t_end = self._solver, self.time, t + h
        if any(m.me._restart for m in self.members):
            solver.reset(time)
            for m in self.members:
                m.me._restart = False
        events = 0
        while not _same_instant(time, t_end):
            if events > self.settings.max_events:
                raise SimulationError(self.slots[0].name, time, f"a state-event storm in the model-exchange group "
                                      f"{self.names}: more than {self.settings.max_events} events in the "
                                      f"communication step from t = {t:.6g} s (chattering?)")
            target, due = self._target(time, t_end)
            roots: np.ndarray | None = None
            if not _same_instant(target, time):
                found, roots, reached = self._integrate(time, target, t)
                if found and not _same_instant(reached, target):
                    due = []         # stopped at a root before the time event
                time = reached
            hit = [m for m in self.members
                   if m in due or (roots is not None and m.nz and np.any(roots[m.z_lo:m.z_hi]))
                   or self._step_event(m, time)]
            if hit:
                events += 1
                self._events(hit, time)
                solver.reset(time)
                for m in self.members:
                    m.me._restart = False
        for m in self.members:
            m.me.time = t_end
        self.time = t_end

    def _target(self, time: float, t_end: float) -> tuple[float, list[_Member]]:
        """Where to integrate to next, and the members whose time event is there."""
        evs = [(m.me._next_event, m) for m in self.members if m.me._next_event is not None]
        ev = min((e for e, _m in evs), default=None)
        if ev is None or not (ev <= t_end or _same_instant(ev, t_end)):
            return t_end, []
        target = t_end if _same_instant(ev, t_end) else max(ev, time)
        return target, [m for e, m in evs if _same_instant(e, ev)]

    def _step_event(self, m: _Member, time: float) -> bool:
        if not m.me.needs_completed_step:
            return False
        with m.me._calls("completedIntegratorStep", time):
            enter, terminate = m.fmu.completedIntegratorStep()
        if terminate:
            raise ModelTerminated(m.me.name, time, "the model asked to end the simulation (terminateSimulation)")
        return bool(enter)

    def _integrate(self, time: float, target: float, t: float) -> tuple[bool, np.ndarray, float]:
        """One CVode call from time towards target: (a root was found, the roots, where it stopped);
        the members' time, states and links are then those of where it stopped."""
        solver = self._solver
        try:
            try:
                root, roots, reached = solver.step(time, target)
            except (RuntimeError, TypeError) as exc:
                raise (getattr(solver, "failure", None) or exc) from None
            if solver.failure is not None:
                raise solver.failure
            self._set_time(reached)
            self.propagate()
        except NonFinite as exc:
            raise SimulationError(exc.component, t, f"{exc.message} at t = {exc.time:.6g} s, where the CVode solver "
                                  f"of the model-exchange group {self.names} evaluated it integrating from "
                                  f"t = {time:.6g} s", exc.variable) from None
        except SimulationError:
            raise
        except Exception as exc:   # an FMI call of the member named by self.current (its _calls says which)
            m = self.current or self.members[0]
            with m.me._calls(f"cvode integration of the model-exchange group {self.names}", time):
                raise exc from None
        return bool(root), np.asarray(roots), float(reached)

    def _events(self, hit: list[_Member], time: float) -> None:
        """The event iteration of each member in ``hit``, then the links set again (in event mode
        where the destination has event indicators or the input is discrete)."""
        for m in self.members:
            m.me.time = time
        for m in hit:
            with m.me._calls("event update", time):
                m.fmu.enterEventMode()
                m.me._event_iteration(time)
                m.fmu.enterContinuousTimeMode()
        for d, _fmu, get, svrs, put, dvrs in self._batches:
            dme = self.slots[d].me
            with dme._calls("setting the group's inputs after an event", time):
                values = get(svrs)
            discrete = bool(dme._discrete_inputs.intersection(dvrs))
            dme.set_inputs(lambda put=put, dvrs=dvrs, values=values: put(dvrs, values), discrete)


def attach_groups(groups, adapters: list, components: list) -> list[ModelExchangeGroup]:
    """A :class:`ModelExchangeGroup` over the slots of each of the structure's groups
    (master/megroups.py's ``members`` and ``links``, by component index), attached to its slots
    before any of their operations is made. A member that is not a model-exchange slot (a block's
    Python class with --no-fmi) leaves its group unintegrated."""
    out = []
    for g in groups:
        # a model-exchange slot (fmi/me_slot.py, which imports this module) has group_inputs
        if not all(isinstance(getattr(adapters[c], "group_inputs", None), set) for c in g.members):
            continue
        pos = {c: i for i, c in enumerate(g.members)}
        out.append(ModelExchangeGroup([adapters[c] for c in g.members],
                                      [(pos[d], i, pos[s], o) for d, i, s, o in g.links],
                                      [components[c].solver or SolverSettings() for c in g.members]))
    return out
