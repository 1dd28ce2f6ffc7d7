"""Run an SSP archive or an OspSystemStructure.xml in libcosim (the Open Simulation Platform's C++ engine) and save the outputs.

Usage: python libcosim_run.py SSP|OspSystemStructure.xml STEP_S STOP_S OUT.npz COMP.VAR ...

Run as a subprocess by test_libcosim.py: libcosim unloads each FMU's library when the execution is
freed, and unloading PythonFMU's library and loading it again in one process crashes, so it never
shares a process with another master. Saves ``time`` (the communication points t_0 .. t_N at which
libcosim's observer sampled: after initialisation, then after each step) and one array per
requested ``COMP.VAR``, with its own ``time COMP.VAR`` (a simulator whose stepSize is a multiple of
the base step is sampled at its own steps only).
"""
from __future__ import annotations

import sys

import numpy as np


def main(argv: list[str]) -> int:
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    ssp, step, stop, out, *names = argv
    log_output_level(CosimLogLevel.ERROR)
    h_ns, stop_ns = int(round(float(step) * 1e9)), int(round(float(stop) * 1e9))
    n = stop_ns // h_ns
    if ssp.endswith(".xml"):   # an OspSystemStructure.xml: its own BaseStepSize (STEP_S only sizes the buffers)
        ex = CosimExecution.from_osp_config_file(ssp)
    else:
        ex = CosimExecution.from_ssp_file(ssp, step_size=h_ns)
    last = CosimObserver.create_last_value()
    ex.add_observer(last)
    refs, series = [], []
    for name in names:
        comp, var = name.split(".", 1)
        idx = ex.slave_index_from_instance_name(comp)
        vr = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}[var]
        # One time-series observer per variable: with several variables of one slave in one
        # observer, libcosim 0.0.6 returned some series under each other's names (measured: two
        # outputs of the helideck's ship swapped). The last-value observer checks every series.
        obs = CosimObserver.create_time_series(buffer_size=n + 10)
        ex.add_observer(obs)
        obs.start_time_series(idx, vr, CosimVariableType.REAL)
        refs.append((idx, vr))
        series.append(obs)
    if not ex.simulate_until(stop_ns):
        print("libcosim: simulation failed", file=sys.stderr)
        return 1
    data = {}
    for name, (idx, vr), obs in zip(names, refs, series):
        # Step 0 is the sample taken after initialisation. Asked for from step 0, libcosimpy
        # 0.0.6 returns one sample fewer than sample_count (two fewer for a decimated slave,
        # sampled at its own steps only), so step 0 is read on its own.
        t0, s0, v0 = obs.time_series_real_samples(idx, vr, from_step=0, sample_count=3)
        if list(s0)[:1] != [0]:
            print(f"libcosim: no sample at step 0 for {name} (got steps {list(s0)})", file=sys.stderr)
            return 1
        t, _, values = obs.time_series_real_samples(idx, vr, from_step=1, sample_count=n)
        v0, t0 = list(v0)[:1], list(t0)[:1]
        data[name] = np.array([v0[0], *values])
        data["time"] = data[f"time {name}"] = np.array([t0[0], *t]) * 1e-9
        final = last.last_real_values(idx, [vr])[0]
        if not values or n % len(values) or not (values[-1] == final or (np.isnan(final) and np.isnan(values[-1]))):
            print(f"libcosim: the time series of {name} ({len(values)} samples, last {values[-1:]}) does not end "
                  f"at its last value {final}", file=sys.stderr)
            return 1
    np.savez(out, **data)
    return 0


if __name__ == "__main__":
    # A plain exit: our FMUs' export library has no exit defect (PythonFMU's binary had one, which
    # this runner used to step around with os._exit).
    raise SystemExit(main(sys.argv[1:]))
