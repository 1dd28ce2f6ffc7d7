"""Only the optional C accelerators of the master; all metadata is in pyproject.toml.

``optional=True``: without a C compiler the install still succeeds and the master calls the FMUs
through ctypes from its Python loop instead (same results, slower):

* ``orchestration.fmi._fmicall``: direct calls of the FMI 2.0 set/get/doStep function pointers;
* ``orchestration.fmi._fmiplan``: the whole tick loop in C (orchestration/master/cloop.py);
* ``orchestration.fmi._fmiiso``: the shared-memory channel of out-of-process components
  (orchestration/master/isolated.py; Linux only: without it, ``isolation = "process"`` is refused).
* ``orchestration.fmi._fmilog``: the FMUs' log messages received in C, counted and kept in a
  bounded ring (orchestration/fmi/logs.py).
"""
import sys

from setuptools import Extension, setup

# The C loop computes t = t0 + k*h and a connection's factor * x + offset, and must round exactly as
# Python and numpy do: no fused multiply-add.
STRICT_FP = [] if sys.platform == "win32" else ["-ffp-contract=off"]

setup(ext_modules=[
    Extension("orchestration.fmi._fmicall", ["orchestration/fmi/_fmicall.c"], optional=True),
    Extension("orchestration.fmi._fmiplan", ["orchestration/fmi/_fmiplan.c"], optional=True,
              depends=["orchestration/fmi/_fmiplan_other.h"], extra_compile_args=STRICT_FP),
    Extension("orchestration.fmi._fmiiso", ["orchestration/fmi/_fmiiso.c"], optional=True),
    Extension("orchestration.fmi._fmilog", ["orchestration/fmi/_fmilog.c"], optional=True),
])
