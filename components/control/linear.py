"""Linear time-invariant blocks: transfer function, state space, low-pass and notch filters.

Every block here is one continuous single-input single-output system

    x' = A x + B u,   y = C x + D u

stepped over a held input (zero-order hold) in one of two ways, chosen by ``method``:

* ``"zoh"`` (default): the exact discretisation ``x(t + dt) = Ad x(t) + Bd u`` with
  ``Ad = e^{A dt}``, ``Bd = int_0^dt e^{A s} ds B`` (:func:`zoh`, as scipy.signal.cont2discrete
  computes it; recomputed when the step size changes). For a held input the states at the communication points are exact:
  a step response equals the analytic one to rounding.
* ``"rk4"``: the continuous system integrated with ``substeps`` classical Runge-Kutta steps per
  communication step (what a continuous block inside a variable-step host would do).

A transfer function ``num(s)/den(s)`` is put in controllable canonical form (:func:`tf_to_ss`,
the form of scipy.signal.tf2ss). ``transfer_function`` and ``state_space`` declare direct feedthrough
(``D`` may be non-zero); ``transfer_function_sp`` refuses a transfer function that is not
strictly proper and declares none, so it may close a loop with a controller that has
feedthrough (a PID into a plant given as a transfer function).

Filters (their Bode points are the tests' oracles):

* ``lowpass_1``: ``wc / (s + wc)``, ``|H(j wc)| = 1/sqrt(2)``;
* ``lowpass_2``: ``wn^2 / (s^2 + 2 zeta wn s + wn^2)``, ``|H(j wn)| = 1 / (2 zeta)``;
* ``notch``: ``(s^2 + 2 zeta_z wn s + wn^2) / (s^2 + 2 zeta_p wn s + wn^2)``,
  ``|H(j wn)| = zeta_z / zeta_p`` (0 for the ideal notch, ``zeta_z = 0``), unity far from wn.
"""
from __future__ import annotations

from dataclasses import dataclass
import numpy as np

from components.control.coeffs import matrix, vector
from components.core.block import (Block, ParameterError, Port, check_count, check_finite_number, check_positive,
                                   check_unit, param, unit_param)

METHODS = ("zoh", "rk4")


def _check_method(method: str, substeps: int) -> None:
    if method not in METHODS:
        raise ParameterError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    check_count("substeps", substeps)


def check_tf(num: np.ndarray, den: np.ndarray, *, strict: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``(num, den)`` without leading zeros, refused unless proper (strictly, with ``strict``)."""
    den = np.trim_zeros(den, "f")
    num = np.trim_zeros(num, "f")
    if den.size == 0:
        raise ParameterError("den: expected a non-zero denominator, got only zeros")
    if num.size == 0:
        num = np.zeros(1)
    if num.size > den.size:
        raise ParameterError(f"num: expected a proper transfer function (degree of num <= degree of den = "
                             f"{den.size - 1}), got degree {num.size - 1}")
    if strict and num.size == den.size:
        raise ParameterError(f"num: transfer_function_sp needs a strictly proper transfer function (degree of num "
                             f"< degree of den = {den.size - 1}), got degree {num.size - 1}; use transfer_function")
    return num, den


def tf_to_ss(num: np.ndarray, den: np.ndarray, *, strict: bool = False) -> tuple[np.ndarray, ...]:
    """(A, B, C, D) of ``num(s)/den(s)`` (coefficients in descending powers of s), after
    :func:`check_tf`, in controllable canonical form (the form of scipy.signal.tf2ss):

        A = [[-a1 ... -an], [1 0 ... 0], ..., [0 ... 1 0]],  B = e1,
        C = (b1 - a1 b0, ..., bn - an b0),  D = b0

    for the monic ``den = s^n + a1 s^(n-1) + ... + an`` and ``num`` padded to ``b0 s^n + ...``."""
    num, den = check_tf(num, den, strict=strict)
    num, den = num / den[0], den / den[0]
    n = den.size - 1
    b = np.concatenate([np.zeros(n + 1 - num.size), num])
    if n == 0:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[b[0]]])
    a = np.zeros((n, n))
    a[0, :] = -den[1:]
    a[1:, :-1] = np.eye(n - 1)
    bm = np.zeros((n, 1))
    bm[0, 0] = 1.0
    c = (b[1:] - den[1:] * b[0]).reshape(1, n)
    return a, bm, c, np.array([[b[0]]])


def zoh(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The exact zero-order-hold discretisation (Ad, Bd) of x' = A x + B u over ``dt``: the
    matrix exponential of [[A, B], [0, 0]] dt (Van Loan), as scipy.signal.cont2discrete computes
    it. scipy.linalg only: scipy.signal loads scipy.fft's uarray, whose objects crashed the
    embedded interpreter's finalisation in a C host that had loaded many FMUs (1 exit in 6)."""
    from scipy.linalg import expm

    n, m = b.shape
    em = np.zeros((n + m, n + m))
    em[:n, :n], em[:n, n:] = a * dt, b * dt
    e = expm(em)
    return e[:n, :n], e[:n, n:]


class _Lti(Block):
    """x' = A x + B u, y = C x + D u (SISO), stepped by exact ZOH or RK4 sub-steps."""

    INPUTS = (Port("u", "input", "", "input signal", 0.0),)
    OUTPUTS = (Port("y", "output", "", "output C x + D u", 0.0, 1, ("u",)),)
    STATE = ("x",)
    UNIT_PARAMS = {"unit_in": ("u",), "unit": ("y",)}
    _dt: float | None     # the step size the discretisation is for (None: not yet)

    def system(self) -> tuple[np.ndarray, ...]:  # pragma: no cover - overridden
        raise NotImplementedError

    def initial_state(self, n: int) -> np.ndarray:
        return np.zeros(n)

    def reset(self):
        self._system()
        self.x = self.initial_state(self._a.shape[0])

    def _system(self) -> None:
        self._a, self._b, self._c, self._d = self.system()
        self._dd = float(self._d[0, 0])
        self._cv = self._c[0]
        self._dt = None

    def on_params_changed(self) -> None:
        """New parameters on a built block (an importer that reads values before initialising):
        the matrices again; the state is kept where its size allows, else the initial one."""
        n = self.x.shape[0]
        self._system()
        if self._a.shape[0] != n:
            self.x = self.initial_state(self._a.shape[0])

    def outputs(self, t, u):
        return np.array([float(self._cv @ self.x) + self._dd * float(u[0])])

    def _discretise(self, dt: float) -> None:
        n = self._a.shape[0]
        if n:
            ad, bd = zoh(self._a, self._b, dt)
            self._ad, self._bd = ad, bd[:, 0]
        else:
            self._ad, self._bd = np.zeros((0, 0)), np.zeros(0)
        self._dt = dt

    def advance(self, t, dt, u):
        if not self._a.shape[0]:
            return
        u0 = float(u[0])
        if self.p.method == "zoh":
            if dt != self._dt:
                self._discretise(dt)
            self.x = self._ad @ self.x + self._bd * u0
            return
        a, bu = self._a, self._b[:, 0] * u0
        h = dt / self.p.substeps
        x = self.x
        for _ in range(self.p.substeps):
            k1 = a @ x + bu
            k2 = a @ (x + 0.5 * h * k1) + bu
            k3 = a @ (x + 0.5 * h * k2) + bu
            k4 = a @ (x + h * k3) + bu
            x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        self.x = x


_METHOD = "'zoh': exact zero-order-hold discretisation; 'rk4': the continuous system, RK4 sub-steps"
_SUBSTEPS = "RK4 sub-steps per communication step (method 'rk4')"
_UNIT_IN = "unit symbol of u; '' = any unit, not checked"


@dataclass(frozen=True)
class TransferFunctionParams:
    num: str = param("1", "", "numerator coefficients in descending powers of s, e.g. '1, 2' for s + 2")
    den: str = param("1, 1", "", "denominator coefficients in descending powers of s, e.g. '1, 3, 2'")
    method: str = param("zoh", "", _METHOD)
    substeps: int = param(1, "", _SUBSTEPS)
    unit: str = unit_param("y")
    unit_in: str = param("", "", _UNIT_IN)

    def __post_init__(self):
        check_tf(vector("num", self.num), vector("den", self.den))
        _check_method(self.method, self.substeps)
        check_unit("unit", self.unit)
        check_unit("unit_in", self.unit_in)


class TransferFunction(_Lti):
    """Transfer function num(s)/den(s), proper (direct feedthrough declared)."""

    DESCRIPTION = "Transfer function y = num(s)/den(s) u, exact ZOH discretisation or RK4"
    Params = TransferFunctionParams
    STRICT = False

    def system(self):
        return tf_to_ss(vector("num", self.p.num), vector("den", self.p.den), strict=self.STRICT)


@dataclass(frozen=True)
class TransferFunctionSPParams(TransferFunctionParams):
    num: str = param("1", "", "numerator coefficients in descending powers of s, degree < that of den")

    def __post_init__(self):
        super().__post_init__()
        check_tf(vector("num", self.num), vector("den", self.den), strict=True)


class TransferFunctionSP(TransferFunction):
    """Strictly proper transfer function num(s)/den(s): no direct feedthrough, a legal loop closer."""

    DESCRIPTION = "Strictly proper transfer function y = num(s)/den(s) u (no feedthrough), exact ZOH or RK4"
    Params = TransferFunctionSPParams
    OUTPUTS = (Port("y", "output", "", "output C x (state only)", 0.0, 1, ()),)
    STRICT = True


@dataclass(frozen=True)
class StateSpaceParams:
    A: str = param("-1", "", "n x n state matrix, rows separated by ';' ('0, 1; -2, -3'); '' for no states")
    B: str = param("1", "", "n x 1 input matrix ('0; 1')")
    C: str = param("1", "", "1 x n output matrix ('1, 0')")
    D: str = param("0", "", "1 x 1 feedthrough")
    x0: str = param("", "", "initial state (n numbers; '' = zeros)")
    method: str = param("zoh", "", _METHOD)
    substeps: int = param(1, "", _SUBSTEPS)
    unit: str = unit_param("y")
    unit_in: str = param("", "", _UNIT_IN)

    def __post_init__(self):
        a = matrix("A", self.A)
        n = a.shape[0]
        if a.shape[1] != n:
            raise ParameterError(f"A: expected a square matrix, got {a.shape[0]} x {a.shape[1]} from {self.A!r}")
        matrix("B", self.B, n, 1)
        matrix("C", self.C, 1, n)
        matrix("D", self.D, 1, 1)
        x0 = vector("x0", self.x0, allow_empty=True)
        if x0.size not in (0, n):
            raise ParameterError(f"x0: expected {n} numbers (one per state) or '', got {x0.size} from {self.x0!r}")
        _check_method(self.method, self.substeps)
        check_unit("unit", self.unit)
        check_unit("unit_in", self.unit_in)


class StateSpace(_Lti):
    """Single-input single-output state space x' = A x + B u, y = C x + D u."""

    DESCRIPTION = "State space x' = A x + B u, y = C x + D u (SISO), exact ZOH discretisation or RK4"
    Params = StateSpaceParams

    def system(self):
        a = matrix("A", self.p.A)
        n = a.shape[0]
        return a, matrix("B", self.p.B, n, 1), matrix("C", self.p.C, 1, n), matrix("D", self.p.D, 1, 1)

    def initial_state(self, n):
        x0 = vector("x0", self.p.x0, allow_empty=True)
        return x0.copy() if x0.size else np.zeros(n)


# ---- filters -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Lowpass1Params:
    wc: float = param(1.0, "rad/s", "corner frequency wc > 0 (H = wc / (s + wc))")
    y0: float = param(0.0, "", "initial output")
    unit: str = unit_param("u and y")

    def __post_init__(self):
        check_positive("wc", self.wc)
        check_finite_number("y0", self.y0)
        check_unit("unit", self.unit)


@dataclass(frozen=True)
class Lowpass2Params:
    wn: float = param(1.0, "rad/s", "natural frequency wn > 0")
    zeta: float = param(0.7071067811865476, "1", "relative damping zeta > 0 (1/sqrt(2): Butterworth)")
    unit: str = unit_param("u and y")

    def __post_init__(self):
        check_positive("wn", self.wn)
        check_positive("zeta", self.zeta)
        check_unit("unit", self.unit)


@dataclass(frozen=True)
class NotchParams:
    wn: float = param(1.0, "rad/s", "notch frequency wn > 0")
    zeta_p: float = param(0.5, "1", "damping of the poles zeta_p > 0 (the notch's width)")
    zeta_z: float = param(0.0, "1", "damping of the zeros 0 <= zeta_z (|H(j wn)| = zeta_z / zeta_p; 0: full notch)")
    unit: str = unit_param("u and y")

    def __post_init__(self):
        check_positive("wn", self.wn)
        check_positive("zeta_p", self.zeta_p)
        check_positive("zeta_z", self.zeta_z, allow_zero=True)
        check_unit("unit", self.unit)


class _ZohFilter(_Lti):
    """A filter is always stepped by the exact ZOH discretisation."""

    UNIT_PARAMS = {"unit": ("u", "y")}

    def advance(self, t, dt, u):
        if dt != self._dt:
            self._discretise(dt)
        self.x = self._ad @ self.x + self._bd * float(u[0])


class Lowpass1(_ZohFilter):
    """First-order low-pass wc / (s + wc)."""

    DESCRIPTION = "First-order low-pass filter wc/(s + wc), exact ZOH discretisation"
    Params = Lowpass1Params
    OUTPUTS = (Port("y", "output", "", "filtered signal (state only)", 0.0, 1, ()),)

    def system(self):
        w = self.p.wc
        return np.array([[-w]]), np.array([[w]]), np.array([[1.0]]), np.zeros((1, 1))

    def initial_state(self, n):
        return np.array([float(self.p.y0)])


class Lowpass2(_ZohFilter):
    """Second-order low-pass wn^2 / (s^2 + 2 zeta wn s + wn^2)."""

    DESCRIPTION = "Second-order low-pass filter wn^2/(s^2 + 2 zeta wn s + wn^2), exact ZOH discretisation"
    Params = Lowpass2Params
    OUTPUTS = (Port("y", "output", "", "filtered signal (state only)", 0.0, 1, ()),)

    def system(self):
        w, z = self.p.wn, self.p.zeta
        return tf_to_ss(np.array([w * w]), np.array([1.0, 2 * z * w, w * w]))


class Notch(_ZohFilter):
    """Notch (s^2 + 2 zeta_z wn s + wn^2) / (s^2 + 2 zeta_p wn s + wn^2)."""

    DESCRIPTION = "Notch filter (s^2 + 2 zeta_z wn s + wn^2)/(s^2 + 2 zeta_p wn s + wn^2), exact ZOH"
    Params = NotchParams

    def system(self):
        w, zz, zp = self.p.wn, self.p.zeta_z, self.p.zeta_p
        return tf_to_ss(np.array([1.0, 2 * zz * w, w * w]), np.array([1.0, 2 * zp * w, w * w]))
