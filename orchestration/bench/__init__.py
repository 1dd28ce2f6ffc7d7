"""Benchmarks (``make bench``): speed reported as ratios measured side by side in one process.

Never a timed assertion in a test: machines differ and are noisy. Each case alternates the runs it
compares (FMU, no-FMI, FMU, ...) and reports medians, so a load burst hits both sides alike;
``*_fastest`` is the ratio of the two fastest runs, the other end of the machine's noise band.

Cases:
* ``core``: the demo closed loop of five generic FMUs (source, sum, gain, saturation, lag);
  steps/s through the FMUs and in-process, their ratio, the real-time factor, and the cost of
  ``--profile``: on (every call wrapped in a timer) over off, and off over a copy of ``execute``
  with the profile branches stripped (``profile_off_over_baseline_*``, target <= 1.02).
* seed cases (AUV Case 1, helideck SS4, MPC step time, sweep speed-up) register themselves in
  ``CASES`` when their scenarios exist.

Usage: ``python -m orchestration.bench [--repeat N] [--only NAME ...] [--out results/bench]``
"""
