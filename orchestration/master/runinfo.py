"""What run.json says about a run: the scenario (its absolute path and hash), the mode, the
verdict and its error, the timing, the files written and their units, the loop that ran, and
where they apply the strings, termination, profile, FMU log and coupling counts."""
from __future__ import annotations

from typing import Any

from orchestration.master.owner import identity
from orchestration.master.result import RunResult
from orchestration.master.structure import SystemStructure


def run_info(res: RunResult, st: SystemStructure, t_stop: float) -> dict:
    """What run.json says about a run."""
    scen, error = st.scenario, res.error
    info: dict[str, Any] = {**identity(scen.source), "mode": "no-fmi" if st.no_fmi else "fmu", "ok": res.ok,
            "error": None if error is None else {"component": error.component, "time": error.time,
                                                 "variable": error.variable, "message": error.message},
            "start": scen.start, "stop": t_stop, "step": scen.step, "steps_done": res.steps,
            "wall_time_s": res.wall_time, "setup_time_s": res.setup_time,
            "real_time_factor": res.real_time_factor,
            **{fmt: path.name if (path := res.files.get(fmt)) else None for fmt in ("csv", "npz")},
            "files": {fmt: path.name for fmt, path in res.files.items()}, "units": res.units,
            "algorithm": st.algorithm, "loop": res.loop, "loop_note": res.loop_note,
            "loop_callbacks": res.loop_callbacks}
    if res.strings:
        info["strings"] = {name: [{"time": t, "value": text} for t, text in entries]
                           for name, entries in res.strings.items()}
    if res.terminated is not None:
        t = res.terminated
        info["terminated"] = {"component": t.component, "time": t.time, "message": t.message,
                              "note": res.termination_note}
    if res.profile:
        info["profile_s_per_step"] = res.profile
    if res.log is not None:
        info["log"] = res.log
    if res.coupling is not None:
        info["coupling"] = res.coupling
    return info
