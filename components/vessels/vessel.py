"""The common frame of the thruster-driven 6-DOF vessels (supply vessel, Otter): state, ports, stepping.

State: ``eta`` (6, NED pose), ``nu`` (6, body velocities) and ``n`` (the actual shaft speeds of the
vessel's propellers, first-order dynamics T_n n' = n_c - n towards the commanded ``n_c``, limited
to [n_min, n_max]). A subclass gives the acceleration nu' = f(eta, nu, n, current) and its
propeller table; this module steps them.

``integrator`` (a String parameter of every such vessel):

* ``"rk4"`` (default): classical RK4 (:func:`components.core.integrate.rk4`, ``n_sub`` sub-steps) of
  [eta' = J(eta) nu, nu' = f, n' = (n_c - n)/T_n], the thrust from the limited speed sat(n) and
  the shaft speeds clipped to their limits after each sub-step.
* ``"euler"``: the forward-Euler update of PythonVehicleSimulator's ``simulate`` loop (Fossen's
  ``dynamics`` + ``attitudeEuler``), in its order: the shaft speeds are clipped first,
  nu+ = nu + h f(eta, nu, sat(n)), n+ = sat(n) + h (n_c - sat(n))/T_n, then eta+ = eta + h J(eta) nu+
  with the *new* velocity (a semi-implicit Euler step). One step per communication step.

The current is irrotational and constant in NED (speed ``V_c`` [m/s], direction ``beta_c``
[rad], the direction it flows towards); its body components follow the heading.
"""
from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from components.core.block import Block, BlockError, ParameterError, Port, check_count
from components.core.integrate import rk4
from components.vessels.kinematics import j_eta

EULER = "euler"
RK4 = "rk4"
INTEGRATORS = (RK4, EULER)
INTEGRATOR_DOC = '"rk4" (classical RK4, n_sub sub-steps) or "euler" (forward Euler as PythonVehicleSimulator)'
ETA_UNITS = ("m", "m", "m", "rad", "rad", "rad")
NU_UNITS = ("m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s")
ETA_DESC = "NED position and zyx Euler angles eta = [x, y, z, phi, theta, psi] (m, rad; state only)"
NU_DESC = "body velocities nu = [u, v, w, p, q, r] (m/s, rad/s; state only)"
CURRENT_INPUTS = (
    Port("V_c", "input", "m/s", "current speed V_c >= 0 (constant in NED)", 0.0),
    Port("beta_c", "input", "rad", "current direction beta_c in NED (the direction it flows towards)", 0.0),
)


def check_integrator(integrator: Any, n_sub: Any) -> None:
    """The shared rule of the ``integrator`` and ``n_sub`` parameters."""
    if integrator not in INTEGRATORS:
        raise ParameterError(f"integrator: expected {' or '.join(repr(i) for i in INTEGRATORS)}, got {integrator!r}")
    check_count("n_sub", n_sub)


def check_vector(name: str, value: Any, size: int) -> None:
    """Raise ParameterError unless ``value`` has ``size`` finite elements."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != (size,) or not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name}: expected {size} finite values, got {value!r}")


class ThrusterVessel(Block):
    """Base of the vessels driven by propeller shaft speeds (states ``eta``, ``nu``, ``n``).

    Subclasses set ``N_PROP``, the ports, and implement :meth:`nu_dot` and :meth:`limits`.
    """

    N_PROP: ClassVar[int] = 0
    STATE = ("eta", "nu", "n")

    def reset(self) -> None:
        self.eta = np.array(self.p.eta0, dtype=float)
        self.nu = np.array(self.p.nu0, dtype=float)
        self.n = np.zeros(self.N_PROP)
        self._lo, self._hi = self.limits()

    def limits(self) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - overridden
        raise NotImplementedError

    def nu_dot(self, eta: np.ndarray, nu: np.ndarray, n: np.ndarray, v_c: float, beta_c: float,
               tau_ext: np.ndarray | None = None) -> np.ndarray:
        """nu' for shaft speeds ``n`` (limited), the current, and ``tau_ext``: the inputs after the
        current's, an external load for a vessel that has that input (empty otherwise)."""
        raise NotImplementedError  # pragma: no cover - overridden

    def outputs(self, t, u):
        return np.concatenate((self.eta, self.nu, self.n))

    def _rhs(self, t, x, u, p):
        x = np.asarray(x)
        k = self.N_PROP
        eta, nu, n = x[0:6], x[6:12], x[12:12 + k]
        n_c, v_c, beta_c = u[0:k], u[k], u[k + 1]
        n_sat = np.clip(n, self._lo, self._hi)
        return np.concatenate((j_eta(eta, nu), self.nu_dot(eta, nu, n_sat, v_c, beta_c, u[k + 2:]),
                               (n_c - n) / self.p.T_n))

    def advance(self, t, dt, u):
        u = np.asarray(u, dtype=float)
        k = self.N_PROP
        if self.p.integrator == EULER:
            n_sat = np.clip(self.n, self._lo, self._hi)
            nu = self.nu + dt * self.nu_dot(self.eta, self.nu, n_sat, u[k], u[k + 1], u[k + 2:])
            self.n = n_sat + dt * (u[0:k] - n_sat) / self.p.T_n
            self.eta = self.eta + dt * j_eta(self.eta, nu)
            self.nu = nu
        else:
            x = np.concatenate((self.eta, self.nu, self.n))
            h = dt / self.p.n_sub
            for i in range(self.p.n_sub):
                x = np.array(rk4(self._rhs, t + i * h, x.tolist(), u, None, h), dtype=float)
                x[12:] = np.clip(x[12:], self._lo, self._hi)
            self.eta, self.nu, self.n = x[0:6], x[6:12], x[12:]
        if not (np.all(np.isfinite(self.eta)) and np.all(np.isfinite(self.nu))):
            raise BlockError(f"the state is no longer finite at t = {t + dt:g} s (eta = {self.eta}, nu = {self.nu})")
        if abs(np.cos(self.eta[4])) < 1e-9:
            raise BlockError(f"pitch theta = {self.eta[4]:g} rad reached +-90 deg, where the Euler angles are singular")
