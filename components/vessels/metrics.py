"""Agreement of a run with a reference trajectory: each signal to a fraction of its range, the
final state to an absolute tolerance (issue #26's acceptance rule for the PythonVehicleSimulator
cases: 1 % of each signal's range, final state to 1e-3). Used by tests/marine and ``make marine``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RANGE_FRACTION = 0.01     # of each signal's range over the reference run
FINAL_TOL = 1e-3          # absolute, in the signal's unit
ZERO_RANGE_TOL = 1e-9     # a signal that the reference holds constant must stay at it


@dataclass(frozen=True)
class SignalAgreement:
    name: str
    max_error: float
    range: float
    final_error: float

    @property
    def tol(self) -> float:
        return max(RANGE_FRACTION * self.range, ZERO_RANGE_TOL)

    @property
    def ok(self) -> bool:
        return self.max_error <= self.tol and self.final_error <= FINAL_TOL


def read_reference(path) -> tuple[list[str], np.ndarray]:
    """Column names and rows of a reference CSV (header line, then numbers)."""
    with open(path) as f:
        names = f.readline().strip().split(",")
    return names, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def agreement(names: list[str], time: np.ndarray, ours: np.ndarray, ref_time: np.ndarray,
              ref: np.ndarray) -> list[SignalAgreement]:
    """Per signal (columns of ``ours`` and ``ref``, named ``names``), on the reference's time points.

    ``time`` must contain every reference time (to 1e-9 s); the run may be shorter than the
    reference, which is then compared over the run's span (the final error at the run's end)."""
    idx = []
    keep = ref_time <= time[-1] + 1e-9
    for t in ref_time[keep]:
        k = int(np.argmin(np.abs(time - t)))
        if abs(time[k] - t) > 1e-9:
            raise ValueError(f"the run has no row at the reference time t = {t:g} s")
        idx.append(k)
    a, b = ours[idx], ref[keep]
    out = []
    for j, name in enumerate(names):
        err = np.abs(a[:, j] - b[:, j])
        out.append(SignalAgreement(name, float(err.max()), float(np.ptp(ref[:, j])), float(err[-1])))
    return out
