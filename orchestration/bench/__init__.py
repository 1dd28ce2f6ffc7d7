"""Benchmarks (``make bench``): speed reported as ratios measured side by side in one process.

Never a timed assertion in a test: machines differ and are noisy. Each case alternates the runs it
compares (FMU, no-FMI, FMU, ...) and reports medians, so a load burst hits both sides alike;
``*_fastest`` is the ratio of the two fastest runs, the other end of the machine's noise band.

Cases (``orchestration.bench.runner.all_cases``; docs/benchmarks.md has the figures):
* ``core``: the demo closed loop of five generic FMUs (source, sum, gain, saturation, lag);
  steps/s through the FMUs and in-process, their ratio, the real-time factor, and what the
  recorder and ``--profile`` cost (process CPU time of bare, normal and profiled runs).
* ``native``: three C FMUs built by gcc; the master (C loop and Python loop) against the same
  loop written by hand in C and with ctypes.
* ``native_logs``, ``memory``, ``setup``: the same loop with a plant that logs every step (speed
  against the C loop, peak memory in the run's length) and execute's fixed set-up.
* ``auv``, ``auv_calls``, ``auv_instructions``: AUV Case 1 through the FMUs and without, the
  loop's call paths, and the FMU / no-FMI ratio in instructions per step (valgrind).
* ``helideck``, ``mpc``, ``sweep``: helideck SS4, the MPC step time, the Dask speed-up.

Usage: ``python -m orchestration.bench [--repeat N] [--only NAME ...] [--out results/bench]``
"""
