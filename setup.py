"""Only the optional C accelerator of the master's FMI calls; all metadata is in pyproject.toml.

``optional=True``: without a C compiler the install still succeeds and the master calls the FMUs
through ctypes instead (same results, about 1 us more per FMI call).
"""
from setuptools import Extension, setup

setup(ext_modules=[Extension("orchestration.fmi._fmicall", ["orchestration/fmi/_fmicall.c"], optional=True)])
