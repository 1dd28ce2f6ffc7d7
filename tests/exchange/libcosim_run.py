"""Run an SSP archive in libcosim (the Open Simulation Platform's C++ engine) and save the outputs.

Usage: python libcosim_run.py SSP STEP_S STOP_S OUT.npz COMP.VAR ...

Run as a subprocess by test_libcosim.py: libcosim unloads each FMU's library when the execution is
freed, and unloading PythonFMU's library and loading it again in one process crashes, so it never
shares a process with another master. Saves ``time`` (the communication points t_1 .. t_N at which
libcosim's observer sampled, after each step) and one array per requested ``COMP.VAR``.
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
    ex = CosimExecution.from_ssp_file(ssp, step_size=h_ns)
    obs = CosimObserver.create_time_series(buffer_size=n + 10)
    ex.add_observer(obs)
    refs = []
    for name in names:
        comp, var = name.split(".", 1)
        idx = ex.slave_index_from_instance_name(comp)
        vr = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}[var]
        obs.start_time_series(idx, vr, CosimVariableType.REAL)
        refs.append((idx, vr))
    if not ex.simulate_until(stop_ns):
        print("libcosim: simulation failed", file=sys.stderr)
        return 1
    data = {}
    for name, (idx, vr) in zip(names, refs):
        t, steps, values = obs.time_series_real_samples(idx, vr, from_step=1, sample_count=n)
        data[name] = np.array(values)
        data["time"] = np.array(t) * 1e-9
    np.savez(out, **data)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
