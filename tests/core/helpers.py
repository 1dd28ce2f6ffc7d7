"""The one scenario builder of the tests: scenario data as plain dicts, written out as TOML.

A test states the loop it needs as data (``scenario(...)``), edits that data for the case it
checks, and writes it with ``write``. The data has the shape ``tomllib`` returns, so a shipped
scenario read with ``tomllib`` can be edited and written back the same way (the fuzz test does).
Deliberately broken TOML (a syntax error, a duplicate table) is the one thing written as text.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from orchestration.master.toml_write import dump_toml


def scenario(components: dict[str, str | dict], connections=(), *, stop: float = 1.0, step: float = 0.01,
             start: float | None = None, output: dict | None = None, **simulation: Any) -> dict:
    """Scenario data: ``components`` maps a name to a block name or to its table (``fmu``,
    ``parameters``, ``inputs``, ...); each connection is ``(src, dst)`` or ``(src, dst, {extra
    keys})``; further keyword arguments go into ``[simulation]``."""
    sim: dict[str, Any] = {} if start is None else {"start": start}
    sim.update(stop=stop, step=step, **simulation)
    data: dict[str, Any] = {"simulation": sim, "components": {}}
    for name, comp in components.items():
        data["components"][name] = {"fmu": comp} if isinstance(comp, str) else dict(comp)
    conns = []
    for c in connections:
        entry = {"from": c[0], "to": c[1]}
        entry.update(c[2] if len(c) > 2 else {})
        conns.append(entry)
    if conns:
        data["connections"] = conns
    if output is not None:
        data["output"] = output
    return data


def lag_step(stop: float = 1.0, step: float = 0.01, start: float | None = None, fmu: str = "lag",
             step_multiple: int | None = None, **plant_parameters: float) -> dict:
    """A unit step into a first-order lag (T = 0.5 s, K = 2): y = 2 (1 - exp(-t / 0.5))."""
    plant: dict[str, Any] = {"fmu": fmu}
    if step_multiple is not None:
        plant["step_multiple"] = step_multiple
    plant["parameters"] = {"T": 0.5, "K": 2.0, **plant_parameters}
    comps = {"src": {"fmu": "step", "parameters": {"t_step": 0.0, "y0": 0.0, "y1": 1.0}}, "plant": plant}
    return scenario(comps, [("src.y", "plant.u")], stop=stop, step=step, start=start)


def toml_text(data: dict) -> str:
    """``data`` (dicts, lists, strings, numbers, booleans) as TOML that ``tomllib`` reads back equal."""
    return dump_toml(data).lstrip("\n")   # a table first: no blank first line


def write(tmp_path: Path, content: str | dict, name: str = "scen.toml") -> Path:
    """Write scenario data (rendered as TOML) or literal text to ``tmp_path / name``."""
    p = tmp_path / name
    p.write_text(content if isinstance(content, str) else toml_text(content), encoding="utf-8")
    return p


def budget_to_reach(scen: Path, stop: float, out: Path, floor: float) -> int:
    """A ``--timeout`` [s] for ``python -m orchestration run scen`` that leaves the run room to
    reach simulated time ``stop`` (where its FMU hangs) on this machine as loaded now: ``floor``,
    or more where the same command stopped at ``stop`` takes longer than a third of it. A budget
    counts from the command's start: on a loaded machine the interpreter's start, the imports and
    the FMU's opening alone took longer than a fixed budget of 10 s, which then ran out before the
    hang (t = 0.017 s instead of 0.5 s) and the test failed by chance."""
    import math
    import subprocess
    import sys
    import time

    started = time.monotonic()
    subprocess.run([sys.executable, "-m", "orchestration", "run", str(scen), "--stop", repr(stop), "--out", str(out),
                    "--no-plot", "-q"], cwd=Path(__file__).resolve().parents[2], capture_output=True, check=True,
                   timeout=600)
    return max(int(floor), math.ceil(3 * (time.monotonic() - started)))


def api_budget_to_reach(scen: Path, stop: float, floor: float, **run) -> int:
    """The same for ``run_scenario(scen, timeout=...)`` (keywords ``run`` as the test's run takes
    them): ``floor``, or three times the wall time of the run stopped at ``stop`` where longer (a
    helper process's start and the FMUs' opening count as well)."""
    import math
    import time

    from orchestration import run_scenario

    started = time.monotonic()
    res = run_scenario(scen, stop=stop, **run)
    assert res.ok, res.error
    return max(int(floor), math.ceil(3 * (time.monotonic() - started)))
