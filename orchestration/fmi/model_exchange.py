"""A Model Exchange FMU stepped like a co-simulation slave: ``do_step(t, h)`` integrates it from
t to t + h with a solver of the master's own.

FMI 2.0 and 3.0 Model Exchange hand the integration to the importer: the FMU gives derivatives,
event indicators and the time of its next time event; the importer integrates the continuous
states and, at every event, stops, lets the FMU update its discrete states (event iteration) and
restarts the solver from the new states. Between two communication points :class:`ModelExchangeFmu`
does that with one of two solvers (:data:`SOLVERS`):

``"cvode"``
    SUNDIALS CVode (BDF, variable step and order) through FMPy's bindings ``fmpy.sundials``;
    ``tolerance`` is its relative tolerance (the absolute one is ``tolerance`` times each state's
    nominal value) and ``max_step`` caps its internal step. CVode's root finding locates the
    state events (zero crossings of the event indicators) to its own accuracy.
``"euler"``
    explicit (forward) Euler with a fixed step: the largest step not above ``max_step`` that
    divides the communication step evenly (one step per communication step without
    ``max_step``). A state event is detected by a change of sign of an event indicator over
    one Euler step and handled at the end of that step.

Events, as the FMI standard orders them (FMI 2.0 section 3.1, FMI 3.0 section 3.1):

* *time events*: the integration stops at the FMU's ``nextEventTime`` (an event within
  :data:`TIME_RESOLUTION` of the communication point is handled at the communication point);
* *state events*: a zero crossing of an event indicator, found by the solver;
* *step events*: ``completedIntegratorStep`` asks for event mode (only where the model
  description says the FMU needs that call);
* *input events*: inputs are held constant over a communication step; a changed discrete input,
  or any changed input of an FMU with event indicators, is set in event mode followed by an
  event iteration, because a relation on an input must not miss its jump. The solver restarts
  after every changed input (the right-hand side is discontinuous there).

After each event the FMU's event iteration runs until it asks for no further discrete update,
and the solver is re-initialised at the event time with the (possibly re-initialised) states.

Every FMI failure (an Error/Discard/Fatal status, a solver failure, a model that asks to end the
simulation) raises :class:`~orchestration.errors.SimulationError` naming the instance and the
simulation time; an instance that returned Fatal is never called again.
"""
from __future__ import annotations

import contextlib
import ctypes
import math
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Sequence

import numpy as np

from orchestration.errors import ModelTerminated, SimulationError
from orchestration.fmi.me_finite import NonFinite, _Finite
from orchestration.fmi.loader import load_library

#: Solver names a scenario may give (``solver = ...`` of a component).
SOLVERS = ("cvode", "euler")
SOLVER_NAMES = {"cvode": "CVode", "euler": "Euler"}
DEFAULT_SOLVER = "cvode"
#: Relative tolerance of CVode when the scenario names none.
DEFAULT_TOLERANCE = 1e-6
#: Two times closer than this (relative to max(1 s, |t|)) are the same instant: a time event
#: that falls this close to a communication point is handled at the communication point.
TIME_RESOLUTION = 1e-12
#: Event iterations (newDiscreteStates/updateDiscreteStates calls) allowed at one instant.
MAX_EVENT_ITERATIONS = 1000
#: Events allowed within one communication step before the FMU is declared chattering (a
#: state-event storm); a component's ``max_events`` replaces it.
MAX_EVENTS_PER_STEP = 1000
#: CVode's limit on internal steps per communication step (its own default is 500).
CVODE_MAX_NUM_STEPS = 100_000

_STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")


# ModelTerminated (the FMU asked to end the simulation) lives in orchestration.errors, shared with
# the co-simulation path; it is imported here for the callers that named it from this module.


class SolverSettingsError(ValueError):
    """A solver setting of a Model Exchange component is wrong."""


@dataclass(frozen=True)
class SolverSettings:
    """How a Model Exchange FMU is integrated between communication points.

    solver : "cvode" or "euler" (see the module docstring)
    tolerance : relative tolerance of CVode [-]; not used by Euler
    max_step : largest internal step [s]; None = CVode's choice, or one Euler step per
        communication step
    max_events : more events than this in one communication step stop the run (a state-event
        storm, chattering) instead of running for ever
    """

    solver: str = DEFAULT_SOLVER
    tolerance: float = DEFAULT_TOLERANCE
    max_step: float | None = None
    max_events: int = MAX_EVENTS_PER_STEP

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise SolverSettingsError(f"solver: expected one of {', '.join(map(repr, SOLVERS))}, got {self.solver!r}")
        tol = self.tolerance
        if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not math.isfinite(tol) or not 0 < tol < 1:
            raise SolverSettingsError(f"tolerance: expected a relative tolerance in (0, 1), got {tol!r}")
        ms = self.max_step
        if ms is not None and (isinstance(ms, bool) or not isinstance(ms, (int, float))
                               or not math.isfinite(ms) or ms <= 0):
            raise SolverSettingsError(f"max_step: expected a finite step > 0 s, got {ms!r}")
        me = self.max_events
        if isinstance(me, bool) or not isinstance(me, int) or me < 1:
            raise SolverSettingsError(f"max_events: expected a whole number of events >= 1, got {me!r}")


def _same_instant(a: float, b: float) -> bool:
    return abs(a - b) <= TIME_RESOLUTION * max(1.0, abs(a), abs(b))


class _HeldInputs:
    """What FMPy's CVode wrapper calls to refresh the inputs at every root-function evaluation:
    here nothing, because the master holds each input constant over the communication step."""

    def apply(self, time: float, continuous: bool = True, discrete: bool = True, after_event: bool = False) -> None:
        return None


def _cvode_class():
    from fmpy.sundials import CVodeSolver
    from fmpy.sundials.nvector_serial import NV_DATA_S

    class _CVode(CVodeSolver):
        """FMPy's CVode wrapper, with a failing FMI call inside a callback reported to CVode
        (FMPy's callbacks return 0 whatever happens, and ctypes swallows the exception) and kept
        for the error message."""

        failure: BaseException | None = None
        guard: "_Finite | None" = None

        def f(self, t, y, ydot, user_data):
            try:
                out = super().f(t, y, ydot, user_data)
                if self.guard is not None:
                    self.guard.derivatives(t, NV_DATA_S(ydot))
                return out
            except Exception as exc:  # noqa: BLE001 - re-raised by ModelExchangeFmu after CVode returns
                self.failure = exc
                return -1

        def g(self, t, y, gout, user_data):
            try:
                out = super().g(t, y, gout, user_data)
                if self.guard is not None:
                    self.guard.indicators(t, gout)
                return out
            except Exception as exc:  # noqa: BLE001 - as in f
                self.failure = exc
                return -1

    return _CVode


class _Euler:
    """Forward Euler over one interval per ``step`` call, with state events detected by a change
    of an event indicator's domain (z > 0 against z <= 0, as FMI defines a crossing)."""

    def __init__(self, nx: int, nz: int, get_x, set_x, get_dx, get_z, set_time, guard: _Finite | None = None):
        self.nx, self.nz, self.guard = nx, nz, guard
        self.get_x, self.set_x, self.get_dx, self.get_z, self.set_time = get_x, set_x, get_dx, get_z, set_time
        self.x, self.dx = np.zeros(nx), np.zeros(nx)
        self.z, self.z_before = np.zeros(nz), np.zeros(nz)
        ptr = ctypes.POINTER(ctypes.c_double)
        self._px, self._pdx = self.x.ctypes.data_as(ptr), self.dx.ctypes.data_as(ptr)
        self._pz = self.z.ctypes.data_as(ptr)
        self.reset(0.0)

    def reset(self, time: float) -> None:
        if self.nz:
            self.get_z(self._pz, self.nz)
            if self.guard is not None:
                self.guard.indicators(time, self.z)

    def step(self, t: float, t_next: float) -> tuple[bool, float]:
        if self.nx:
            self.get_x(self._px, self.nx)
            self.get_dx(self._pdx, self.nx)
            if self.guard is not None:
                self.guard.derivatives(t, self.dx)
            self.x += (t_next - t) * self.dx
        self.set_time(t_next)
        if self.nx:
            self.set_x(self._px, self.nx)
        if not self.nz:
            return False, t_next
        self.z_before[:] = self.z
        self.get_z(self._pz, self.nz)
        if self.guard is not None:
            self.guard.indicators(t_next, self.z)
        self.roots = (self.z_before > 0) != (self.z > 0)
        return bool(np.any(self.roots)), t_next


class ModelExchangeFmu:
    """One instance of a Model Exchange FMU (FMI 2.0 or 3.0) behind a co-simulation face.

    Parameters
    ----------
    model_description : FMPy's ``ModelDescription`` of the FMU (``fmpy.read_model_description``)
    unzipdir : folder the FMU was extracted into
    name : instance name, used in every error message
    settings : the solver (see :class:`SolverSettings`)
    fmi2_callbacks : FMI 2 callback struct to instantiate with (default: FMPy's, which prints)
    fmi3_logger : FMI 3 log-message callback ``(env, status, category, message)`` (default FMPy's)
    last_error : returns the FMU's last Error-status log message, for failure messages
    log_categories : the log categories to enable after instantiating (None: every one)

    Use: ``initialize(start, stop, start_values)``, then per communication step ``set_real`` (or
    ``set_inputs`` around set calls of any type) / ``get_real`` and ``do_step(t, h)``; ``close()``
    in ``finally``.
    """

    def __init__(self, model_description, unzipdir: str, name: str, settings: SolverSettings = SolverSettings(),
                 fmi2_callbacks=None, fmi3_logger: Callable | None = None,
                 last_error: Callable[[], str] | None = None, log_categories: list[str] | None = None) -> None:
        md = model_description
        if md.modelExchange is None:
            raise SimulationError(name, 0.0, "this FMU does not offer Model Exchange")
        self.name = name
        self.md = md
        self.settings = settings
        self.fmi3 = md.fmiVersion.startswith("3")
        self.nx = int(md.numberOfContinuousStates)
        self.nz = int(md.numberOfEventIndicators)
        self.needs_completed_step = bool(md.modelExchange.needsCompletedIntegratorStep)
        self.variables = {v.name: v for v in md.modelVariables}
        self._finite = _Finite(md, name)
        self._discrete_inputs = {v.valueReference for v in md.modelVariables
                                 if v.causality == "input" and v.variability == "discrete"}
        self._last_error = last_error or (lambda: "")
        self.time = math.nan
        self.fatal = self.failed = self.instantiated = self.initialized = False
        self._solver: Any = None
        self._next_event: float | None = None
        self._restart = False
        if self.fmi3:
            from fmpy.fmi3 import FMU3Model as cls
        else:
            from fmpy.fmi2 import FMU2Model as cls
        self.fmu = load_library(cls, name, guid=md.guid, unzipDirectory=unzipdir,
                                modelIdentifier=md.modelExchange.modelIdentifier, instanceName=name)
        self._real = "Float64" if self.fmi3 else "Real"
        with self._calls("instantiate", 0.0):
            if self.fmi3:
                self.fmu.instantiate(loggingOn=True, logMessage=fmi3_logger)
            else:
                self.fmu.instantiate(callbacks=fmi2_callbacks, loggingOn=True)
        self.instantiated = True
        if log_categories:
            # narrowed as a co-simulation instance's (FmuInstance.narrow_logging); status unchecked
            fn = self.fmu._functions.get("fmi3SetDebugLogging" if self.fmi3 else "fmi2SetDebugLogging")
            if fn is not None:
                fn(self.fmu.component, 1, len(log_categories),
                   (ctypes.c_char_p * len(log_categories))(*[c.encode("utf-8") for c in log_categories]))

    # -- failures --------------------------------------------------------------------------------
    @contextlib.contextmanager
    def _calls(self, what: str, t: float, variable: str | None = None) -> Iterator[None]:
        """Every FMI failure inside the block becomes one SimulationError at time t."""
        from fmpy.fmi1 import FMICallException

        try:
            yield
        except FMICallException as exc:
            if exc.status == 4:
                self.fatal = True
            elif exc.status >= 2:
                self.failed = True
            status = _STATUS[exc.status] if 0 <= exc.status < len(_STATUS) else str(exc.status)
            msg = self._last_error() or f"{exc.function} returned {status}"
            raise SimulationError(self.name, t, f"{what}: {msg}", variable) from None
        except SimulationError:
            raise
        except Exception as exc:  # noqa: BLE001 - FMPy raises bare Exception (instantiate, CVode set-up)
            raise SimulationError(self.name, t, f"{what}: {self._last_error() or exc}", variable) from None

    # -- values ----------------------------------------------------------------------------------
    def _typed(self, kind: str, type_name: str) -> Callable:
        # FMPy's typed accessors; enumerations travel as Integer (FMI 2) or Int64 (FMI 3).
        if type_name == "Enumeration":
            type_name = "Int64" if self.fmi3 else "Integer"
        return getattr(self.fmu, f"{kind}{type_name}")

    def set_values(self, values: dict[str, Any], t: float) -> None:
        """Set variables by name (any type FMPy offers; an FMI 3 array by a list of all its
        elements, row-major), grouped into one call per type."""
        groups: dict[str, tuple[list[int], list[Any]]] = {}
        for name, value in values.items():
            v = self.variables.get(name)
            if v is None:
                raise SimulationError(self.name, t, f"no variable {name!r} in this FMU")
            vrs, vals = groups.setdefault(v.type, ([], []))
            vrs.append(v.valueReference)
            vals.extend(value if isinstance(value, list) else [value])
        for type_name, (vrs, vals) in groups.items():
            with self._calls(f"setting {', '.join(values)}", t):
                self._typed("set", type_name)(vrs, vals)

    def get_values(self, names: Sequence[str], t: float) -> list[Any]:
        """Current values of variables by name, in the order given."""
        out = []
        for name in names:
            v = self.variables.get(name)
            if v is None:
                raise SimulationError(self.name, t, f"no variable {name!r} in this FMU")
            with self._calls("getting values", t, name):
                out.append(self._typed("get", v.type)([v.valueReference])[0])
        return out

    def set_real(self, vrs: Sequence[int], values: Sequence[float] | np.ndarray) -> None:
        """Set Real (Float64) inputs now; they are held until the next call. A change restarts the
        solver, and is an input event where an event iteration must see it (module docstring)."""
        vrs, values = list(vrs), [float(x) for x in values]
        setter = getattr(self.fmu, f"set{self._real}")
        self.set_inputs(lambda: setter(vrs, values), bool(self._discrete_inputs.intersection(vrs)))

    def set_inputs(self, apply: Callable[[], None], discrete: bool) -> None:
        """Set inputs by ``apply()`` (FMI set calls, of any type), as an input event where one is
        due: in event mode, followed by an event iteration, when ``discrete`` (a discrete input is
        among them) or the FMU has event indicators; the solver restarts after it. Before
        initialisation ends, ``apply()`` sets start values, with no event."""
        t = self.time
        if not self.initialized:
            with self._calls("setting start values", t):
                apply()
            return
        with self._calls("setting inputs", t):
            if self.nz or discrete:
                self.fmu.enterEventMode()
                apply()
                self._event_iteration(t)
                self.fmu.enterContinuousTimeMode()
            else:
                apply()
        self._restart = True

    def get_real(self, vrs: Sequence[int], n: int | None = None) -> np.ndarray:
        """Real (Float64) values of ``vrs``: ``n`` values where an FMI 3 array is among them."""
        with self._calls("getting outputs", self.time):
            get = getattr(self.fmu, f"get{self._real}")
            return np.array(get(list(vrs), n) if self.fmi3 else get(list(vrs)), dtype=float)

    # -- initialisation --------------------------------------------------------------------------
    def initialize(self, start: float, stop: float | None = None, start_values: dict[str, Any] | None = None,
                   structural: dict[str, Any] | None = None) -> None:
        """Set up the experiment, apply ``structural`` parameters (FMI 3, in configuration mode)
        and ``start_values`` (parameters, start values of inputs and states), run initialisation
        mode and the initial event iteration, then build the solver."""
        self.enter_initialization(start, stop, start_values, structural)
        self.exit_initialization()

    def enter_initialization(self, start: float, stop: float | None = None, start_values: dict[str, Any] | None = None,
                             structural: dict[str, Any] | None = None) -> None:
        """Set up the experiment, apply ``structural`` and ``start_values`` and enter
        initialisation mode, where ``set_real`` sets inputs as they are to be at ``start`` (no
        event, no solver yet)."""
        fmu = self.fmu
        tol = self.settings.tolerance if self.settings.solver == "cvode" else None
        if structural:
            with self._calls("configuration mode", start):
                fmu.enterConfigurationMode()
                self.set_values(structural, start)
                fmu.exitConfigurationMode()
                # The model description counts states and indicators at the structural
                # parameters' start values; the FMU knows them for the values just set.
                self.nx, self.nz = fmu.getNumberOfContinuousStates(), fmu.getNumberOfEventIndicators()
                self._finite.resize(self.nx, self.nz, {self.variables[k].valueReference: v for k, v in structural.items()
                                                       if k in self.variables})
        if start_values:
            self.set_values(start_values, start)
        with self._calls("initialisation", start):
            if self.fmi3:
                fmu.enterInitializationMode(tolerance=tol, startTime=start, stopTime=stop)
            else:
                fmu.setupExperiment(tolerance=tol, startTime=start, stopTime=stop)
                fmu.enterInitializationMode()
        self.time = float(start)

    def exit_initialization(self) -> None:
        """Leave initialisation mode, run the initial event iteration and build the solver on the
        initial states (which may depend on the inputs set in initialisation mode)."""
        fmu, start = self.fmu, self.time
        with self._calls("initialisation", start):
            fmu.exitInitializationMode()
            self.initialized = True
            self._event_iteration(start)
            fmu.enterContinuousTimeMode()
            self._solver = self._make_solver(start)

    def _make_solver(self, start: float):
        fmu = self.fmu
        get_dx = fmu.getContinuousStateDerivatives if self.fmi3 else fmu.getDerivatives
        if self.settings.solver == "euler":
            return _Euler(self.nx, self.nz, fmu.getContinuousStates, fmu.setContinuousStates, get_dx,
                          fmu.getEventIndicators, fmu.setTime, self._finite)
        max_step = self.settings.max_step if self.settings.max_step is not None else math.inf
        solver = _cvode_class()(nx=self.nx, nz=self.nz, get_x=fmu.getContinuousStates, set_x=fmu.setContinuousStates,
                                get_dx=get_dx, get_z=fmu.getEventIndicators,
                                get_nominals=fmu.getNominalsOfContinuousStates, set_time=fmu.setTime,
                                input=_HeldInputs(), startTime=start, maxStep=max_step,
                                relativeTolerance=self.settings.tolerance, maxNumSteps=CVODE_MAX_NUM_STEPS)
        solver.guard = self._finite
        return solver

    def _event_iteration(self, t: float) -> None:
        """Event mode (or the end of initialisation mode) until the FMU needs no further discrete
        update; remembers the next time event. Raises if the FMU asks to end the simulation."""
        update = self.fmu.updateDiscreteStates if self.fmi3 else self.fmu.newDiscreteStates
        for _ in range(MAX_EVENT_ITERATIONS):
            more, terminate, _nominals, _values, time_defined, next_time = update()
            if terminate:
                raise ModelTerminated(self.name, t, "the model asked to end the simulation (terminateSimulation)")
            self._next_event = float(next_time) if time_defined else None
            if not more:
                return
        raise SimulationError(self.name, t, f"the event iteration did not settle in {MAX_EVENT_ITERATIONS} updates")

    # -- stepping --------------------------------------------------------------------------------
    def do_step(self, t: float, h: float) -> None:
        """Integrate from the communication point t to t + h, handling every event on the way."""
        if not self.initialized or self.fatal or self.failed:
            raise SimulationError(self.name, t, "do_step on an instance that is not initialised (or failed)")
        if not _same_instant(t, self.time):
            raise SimulationError(self.name, t, f"do_step: expected the FMU's current time {self.time!r} s, got {t!r} s")
        if not (h > 0 and math.isfinite(h)):
            raise SimulationError(self.name, t, f"do_step: expected a finite step > 0 s, got {h!r}")
        t_end = t + h
        # Euler's grid in this step: t + i*h/n, computed, never accumulated.
        n_euler = 1
        if self.settings.solver == "euler" and self.settings.max_step is not None:
            n_euler = max(1, math.ceil(h / self.settings.max_step * (1 - TIME_RESOLUTION)))
        solver, time = self._solver, self.time
        if self._restart:
            with self._calls("restarting the solver after an input change", time):
                solver.reset(time)
            self._restart = False
        storm = np.zeros(self.nz, dtype=np.int64)   # state events per indicator in this step
        for _ in range(self.settings.max_events + 1):
            if _same_instant(time, t_end):
                break
            target = t_end
            if n_euler > 1:
                i = math.floor((time - t) / h * n_euler) + 1
                if _same_instant(t + i * h / n_euler, time):
                    i += 1
                if i < n_euler:
                    target = t + i * h / n_euler
            ev = self._next_event
            time_event = ev is not None and (ev <= target or _same_instant(ev, target))
            if time_event and not _same_instant(ev, target):
                target = max(ev, time)
            state_event = step_event = False
            if not _same_instant(target, time):   # else: a time event due now, nothing to integrate
                state_event, time = self._integrate(solver, time, target, t)
                if state_event and self.nz:
                    storm += np.abs(np.asarray(self._roots, dtype=np.int64))
                if state_event and not _same_instant(time, target):
                    time_event = False         # the solver stopped at a root before the time event
                if self.needs_completed_step:
                    with self._calls("completedIntegratorStep", time):
                        step_event, terminate = self.fmu.completedIntegratorStep()
                    if terminate:
                        raise ModelTerminated(self.name, time,
                                              "the model asked to end the simulation (terminateSimulation)")
            if time_event or state_event or step_event:
                with self._calls("event update", time):
                    self.fmu.enterEventMode()
                    self._event_iteration(time)
                    self.fmu.enterContinuousTimeMode()
                    solver.reset(time)
        else:
            raise self._storm(t, time, storm)
        self.time = t_end

    def _storm(self, t: float, time: float, storm: np.ndarray) -> SimulationError:
        """The error of a communication step from t that had more than max_events events by ``time``."""
        n = self.settings.max_events
        why, variable = "time or step events", None
        if storm.size and storm.max() > 0:
            i = int(storm.argmax())
            why = f"{self._finite.indicator_name(i)} crossed zero {int(storm[i])} times"
            variable = self._finite.zs[i] if i < len(self._finite.zs) else None
        return SimulationError(self.name, time, f"a state-event storm: more than {n} events in the communication "
                                                f"step from t = {t:.6g} s ({why}; chattering?); raise max_events if "
                                                f"the model needs more", variable)

    def _integrate(self, solver, time: float, target: float, t: float) -> tuple[bool, float]:
        """One solver call from time towards target in the communication step from t: (a root was
        found, where it stopped)."""
        try:
            with self._calls(f"{self.settings.solver} integration", time):
                try:
                    if self.settings.solver == "euler":
                        root, reached = solver.step(time, target)
                        self._roots = getattr(solver, "roots", ())
                    else:
                        root, self._roots, reached = solver.step(time, target)
                except (RuntimeError, TypeError) as exc:
                    # FMPy formats CVode's failure from its error handler's record, which a failing
                    # callback leaves empty (TypeError): the callback's own exception says more.
                    raise (getattr(solver, "failure", None) or exc) from None
                failure = getattr(solver, "failure", None)
                if failure is not None:
                    raise failure
                self.fmu.setTime(reached)
        except NonFinite as exc:
            # The solver evaluates the model ahead of the communication point (CVode steps past it
            # and interpolates): the run failed in the communication step from t, where its rows end.
            solver = SOLVER_NAMES[self.settings.solver]
            raise SimulationError(self.name, t, f"{exc.message} at t = {exc.time:.6g} s, where the {solver} solver "
                                  f"evaluated it integrating from t = {time:.6g} s", exc.variable) from None
        return bool(root), float(reached)

    # -- release ---------------------------------------------------------------------------------
    def close(self) -> None:
        """Terminate and free the instance (never one that returned Fatal); safe to call twice."""
        solver, self._solver = self._solver, None
        del solver   # CVode's memory goes with FMPy's wrapper object
        if not self.instantiated or self.fatal:
            return
        self.instantiated = False
        from fmpy.fmi1 import FMICallException

        try:
            # after an Error status FMI allows only freeing the instance (FMI 2.0 2.1.3)
            if self.initialized and not self.failed:
                self.fmu.terminate()
        except FMICallException:
            pass   # releasing must go on, and must not hide the failure that brought us here
        finally:
            self.initialized = False
            # The library stays loaded, as every FMU library of the master does (FMPy's
            # freeInstance would also unload it).
            free = self.fmu.fmi3FreeInstance if self.fmi3 else self.fmu.fmi2FreeInstance
            free(self.fmu.component)
