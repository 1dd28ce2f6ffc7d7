"""Run a scenario in our master, or a subsystem FMU in ``fmpy.simulate_fmu``, and save the results.

Usage:
    python subsystem_run.py ours SCENARIO OUT.npz [STOP [COMP.PARAM=VALUE ...]]
    python subsystem_run.py fmpy FMU OUT.npz INPUTS.npz STOP STEP

Run as a subprocess by test_subsystem.py: FMPy's Container FMU frees its member FMUs' libraries
when its instance is freed, and unloading PythonFMU's library and loading it again in one process
crashes (docs/fmi-notes.md), so a run with a subsystem FMU never shares a process with another.
``ours`` saves ``time`` and one array per recorded column, named ``component.variable``;
``fmpy`` saves FMPy's result array's fields, ``time`` and every output.
"""
from __future__ import annotations

import sys

import numpy as np


def run_ours(scenario: str, out: str, stop: str | None, sets: list[str]) -> int:
    from orchestration import run_scenario
    from orchestration.cli import _parse_sets

    res = run_scenario(scenario, stop=float(stop) if stop else None, overrides=_parse_sets(sets))
    if not res.ok:
        print(f"run failed: {res.error}", file=sys.stderr)
        return 1
    data = {"time": res.time}
    for k, name in enumerate(res.structure.column_names()):
        data[name.split(" [")[0]] = res.table[:, k + 1]
    np.savez(out, **data)
    return 0


def run_fmpy(fmu: str, out: str, inputs: str, stop: str, step: str) -> int:
    from fmpy import read_model_description, simulate_fmu

    table = np.load(inputs)
    names = [n for n in table.files if n != "time"]
    signals = np.zeros(len(table["time"]), dtype=[("time", float)] + [(n, float) for n in names])
    for n in table.files:
        signals[n] = table[n]
    md = read_model_description(fmu)
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    res = simulate_fmu(fmu, stop_time=float(stop), step_size=float(step), output_interval=float(step),
                       input=signals, output=outputs)
    np.savez(out, **{n: res[n] for n in res.dtype.names})
    return 0


def main(argv: list[str]) -> int:
    from orchestration import exit_process

    mode, *rest = argv
    if mode == "ours":
        scenario, out, *more = rest
        code = run_ours(scenario, out, more[0] if more else None, more[1:])
    else:
        code = run_fmpy(*rest)
    exit_process(code)
    return code


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
