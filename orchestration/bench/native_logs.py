"""``make bench`` cases ``native_logs``, ``memory`` and ``setup``: what FMU logging and a run's set-up cost.

The native loop of case ``native`` (``orchestration/bench/native.py``) with its plant replaced by
a *chatty* lag, the same C lag logging one OK message per doStep while logging is on, whatever
the categories (``tests/exchange/cfmu.py``: ``build_chatty_lag``), as many Modelica and Simulink
exports do. The master instantiates every FMU with logging on; its C log sink
(``orchestration/fmi/_fmilog.c``) formats and counts each message and keeps the last 100.

* ``native_logs``: steps/s of the master and of the hand-written C loop on the quiet and on the
  chatty FMUs, alternated in one run. The C loop on the chatty FMUs runs with logging on and a
  logger that formats each message (``vsnprintf``) and counts it, as a careful C master would.
  Wall time and CPU time: with other processes on the machine the wall-time ratios move by 2x,
  the CPU-time ones far less. Target (issue 29): the master at least 0.4 of the C loop on the
  chatty FMUs, as on quiet ones (judged in CPU time).
* ``memory``: the peak resident memory of a child process that runs the chatty loop for 1e5 and
  for 1e6 steps, recording off (one row at each end), with the C sink and with the Python one
  (``_fmilog`` hidden). Target: 1e6 steps within 1.2x of 1e5 steps.
* ``setup``: what ``execute`` spends before the first tick beyond loading the FMUs (extracting
  them and loading their libraries into FMPy's wrappers, ``FmuLoader.loading_s``), in a fresh
  child process per sample: its first run (cold) and a second one (the FMUs loaded), in wall
  time (median and fastest) and in the child's CPU time, which a loaded machine moves less.
  Target: at most 5 ms.
"""
from __future__ import annotations

import json
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from orchestration.bench.native import H, SCENARIO, NativeBenchUnavailable, build

STEPS = {"master_quiet": 300_000, "master_chatty": 200_000, "c_quiet": 5_000_000, "c_chatty": 1_000_000}
MEMORY_STEPS = (100_000, 1_000_000)
#: recording off: the rows at t0 and at the stop time only
QUIET_OUTPUT = "[output]\nvariables = []\ninterval = 1000000000\n"


def _chatty(tmp: Path, paths: dict) -> None:
    """The chatty lag beside the bench's FMUs, its library unzipped as ``paths["chatty"]``."""
    import zipfile
    try:
        from tests.exchange.cfmu import build_chatty_lag
    except ImportError as exc:
        raise NativeBenchUnavailable(f"expected the C models of tests/exchange/ beside the package, got {exc}") from None
    fmu = build_chatty_lag(tmp, "lag_chatty")
    with zipfile.ZipFile(fmu) as z:
        so = next(n for n in z.namelist() if n.startswith("binaries/") and n.endswith(".so"))
        z.extract(so, tmp / "chatty")
    paths["chatty"] = tmp / "chatty" / so


def _scenario(tmp: Path, name: str, steps: int, chatty: bool, recording: bool = True) -> Path:
    text = SCENARIO.format(stop=steps * H, h=H, d=tmp)
    if chatty:
        text = text.replace("lag_c.fmu", "lag_chatty.fmu")
    if not recording:
        text = text[:text.index("[output]")] + QUIET_OUTPUT
    path = tmp / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _prepare(prefix: str) -> tuple[Path, dict]:
    tmp = Path(tempfile.mkdtemp(prefix=prefix))
    try:
        paths = build(tmp)
        _chatty(tmp, paths)
    except NativeBenchUnavailable:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return tmp, paths


def case_native_logs(repeat: int) -> dict:
    try:
        tmp, paths = _prepare("bench-logs-")
    except NativeBenchUnavailable as exc:
        return {"case": f"native_logs: skipped ({exc})"}
    quiet = _scenario(tmp, "quiet", STEPS["master_quiet"], False)
    chatty = _scenario(tmp, "chatty", STEPS["master_chatty"], True)
    chatty_paths = dict(paths, plant=paths["chatty"])
    runs = {"master_quiet": lambda: _master(quiet, 0),
            "c_quiet": lambda: _c_loop(paths, STEPS["c_quiet"], False),
            "master_chatty": lambda: _master(chatty, STEPS["master_chatty"]),
            "c_chatty": lambda: _c_loop(chatty_paths, STEPS["c_chatty"], True)}
    _master(quiet, 0)   # warm-up: imports, FMU extraction
    _master(chatty, STEPS["master_chatty"])
    rates: dict[str, list[tuple[float, float]]] = {k: [] for k in runs}
    for i in range(max(3, repeat)):
        order = list(runs)[i % 4:] + list(runs)[:i % 4]
        for key in order:
            rates[key].append(runs[key]())
    row: dict = {"case": "native_logs: the native loop, quiet and with a plant logging one OK message per "
                         "doStep; master (C loop) vs hand-written C (logging on, vsnprintf + count); wall "
                         "and CPU time"}
    med = {}
    for k, v in rates.items():
        med[k] = statistics.median(w for w, _c in v), statistics.median(c for _w, c in v)
        row[f"{k}_steps_per_s"], row[f"{k}_cpu_steps_per_s"] = med[k]
    for which in ("quiet", "chatty"):
        row[f"{which}_master_over_c"] = med[f"master_{which}"][0] / med[f"c_{which}"][0]
        row[f"{which}_master_over_c_cpu"] = med[f"master_{which}"][1] / med[f"c_{which}"][1]
    # judged on CPU time: with other processes on the machine the wall-time ratio moves by 2x
    row["chatty_target_0.4_met"] = row["chatty_master_over_c_cpu"] >= 0.4
    shutil.rmtree(tmp, ignore_errors=True)
    return row


def _master(scenario: Path, messages: int) -> tuple[float, float]:
    """(steps/s in wall time less set-up, steps/s in the process's CPU time) of one master run;
    ``messages``: the OK log messages of the plant expected (one per step), checked."""
    import time

    from orchestration.master.api import run_scenario

    c = time.process_time()
    r = run_scenario(scenario)
    cpu = time.process_time() - c
    if not r.ok:
        raise RuntimeError(f"benchmark run failed: {r.error}")
    got = r.log["components"]["plant"]["counts"].get("OK", 0)
    if got != messages:
        raise RuntimeError(f"benchmark run: expected {messages} OK messages of the plant, got {got}")
    return r.steps / (r.wall_time - r.setup_time), r.steps / cpu


def _c_loop(paths: dict, n: int, log: bool) -> tuple[float, float]:
    """(steps/s, steps/s in CPU time) of the hand-written C loop, with logging on where ``log``."""
    proc = subprocess.run([str(paths["exe"]), str(paths["plant"]), str(paths["ctrl"]), str(paths["sat"]), str(n)]
                          + (["log"] if log else []), capture_output=True, text=True, check=True)
    out = dict(line.split(" ", 1) for line in proc.stdout.splitlines())
    if int(out["messages"]) != (n if log else 0):
        raise RuntimeError(f"the C loop got {out['messages']} log messages in {n} steps, expected "
                           f"{n if log else 0}")
    return float(out["steps_per_s"]), float(out["cpu_steps_per_s"])


#: The child of case ``memory``: one run, then its peak resident memory (kB) and the run's log counts.
MEMORY_CHILD = """
import json, resource, sys
if sys.argv[2] == "python":
    import orchestration.fmi.logs as logs
    logs._fmilog = None
from orchestration.master.api import run_scenario
r = run_scenario(sys.argv[1])
if not r.ok:
    raise SystemExit(f"run failed: {r.error}")
print(json.dumps({"maxrss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, "steps": r.steps,
                  "ok_messages": r.log["components"]["plant"]["counts"].get("OK", 0), "receiver": r.log["receiver"]}))
"""


def _child(code: str, *args: str):
    proc = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"benchmark child failed ({proc.returncode}): {proc.stderr.strip()[-500:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def case_memory(repeat: int) -> dict:
    if sys.platform == "win32":
        return {"case": "memory: skipped (resource.getrusage is POSIX)"}
    try:
        tmp, _paths = _prepare("bench-memory-")
    except NativeBenchUnavailable as exc:
        return {"case": f"memory: skipped ({exc})"}
    row: dict = {"case": "memory: peak RSS of a child running the chatty native loop, recording off, "
                         "1e5 vs 1e6 steps, with the C log sink and the Python one"}
    for receiver in ("c", "python"):
        peak = {}
        for steps in MEMORY_STEPS:
            got = _child(MEMORY_CHILD, str(_scenario(tmp, f"mem{steps}", steps, True, recording=False)), receiver)
            if got["ok_messages"] != steps or got["receiver"] != receiver:
                raise RuntimeError(f"memory bench: expected {steps} OK messages through {receiver}, got {got}")
            peak[steps] = got["maxrss_kb"] / 1024
            row[f"{receiver}_peak_mb_{steps:.0e}".replace("+0", "")] = peak[steps]
        row[f"{receiver}_1e6_over_1e5"] = peak[MEMORY_STEPS[1]] / peak[MEMORY_STEPS[0]]
        row[f"{receiver}_target_1.2_met"] = row[f"{receiver}_1e6_over_1e5"] <= 1.2
    shutil.rmtree(tmp, ignore_errors=True)
    return row


#: The child of case ``setup``: two runs of one scenario; per run the set-up and its FMU loading
#: in wall time (ms; FmuLoader.loading_s) and in this process's CPU time (the machine's load
#: moves the wall time by several ms; its CPU time measures what the set-up itself costs).
SETUP_CHILD = """
import json, sys, time
from orchestration.fmi.loader import FmuLoader, default_loader
from orchestration.master import execution
from orchestration.master.api import check_scenario, run_structure
cpu = {"load": 0.0}
def timed(cls, name):
    f = getattr(cls, name)
    def w(*a, **k):
        c = time.process_time()
        try:
            return f(*a, **k)
        finally:
            cpu["load"] += time.process_time() - c
    setattr(cls, name, w)
timed(FmuLoader, "extract")
timed(FmuLoader, "wrapper")
run, ticks = execution.Execution.run, execution.Execution._ticks
def run_w(self):
    cpu["start"] = time.process_time()
    return run(self)
def ticks_w(self, *a):
    cpu["loop"] = time.process_time()
    return ticks(self, *a)
execution.Execution.run, execution.Execution._ticks = run_w, ticks_w
st = check_scenario(sys.argv[1])
out = []
for _ in range(2):
    before, cpu["load"] = default_loader().loading_s, 0.0
    r = run_structure(st)
    out.append({"setup_ms": r.setup_time * 1e3, "loading_ms": (default_loader().loading_s - before) * 1e3,
                "setup_cpu_ms": (cpu["loop"] - cpu["start"]) * 1e3, "loading_cpu_ms": cpu["load"] * 1e3})
print(json.dumps(out))
"""


def case_setup(repeat: int) -> dict:
    try:
        tmp, _paths = _prepare("bench-setup-")
    except NativeBenchUnavailable as exc:
        return {"case": f"setup: skipped ({exc})"}
    scen = _scenario(tmp, "setup", 100, False)
    _child(SETUP_CHILD, str(scen))   # warm the disk cache
    cold, warm = [], []
    for _ in range(max(9, repeat)):
        first, second = _child(SETUP_CHILD, str(scen))
        cold.append(first)
        warm.append(second)
    med = statistics.median
    row: dict = {"case": "setup: execute's set-up before the first tick, 3 native FMUs, a fresh process per "
                         "sample (cold: its first run; warm: its second); fixed = set-up less FMU loading"}
    for name, runs in (("cold", cold), ("warm", warm)):
        row[f"{name}_setup_ms"] = med(r["setup_ms"] for r in runs)
        row[f"{name}_loading_ms"] = med(r["loading_ms"] for r in runs)
        row[f"{name}_fixed_ms"] = med(r["setup_ms"] - r["loading_ms"] for r in runs)
        row[f"{name}_fixed_ms_fastest"] = min(r["setup_ms"] - r["loading_ms"] for r in runs)
        row[f"{name}_fixed_cpu_ms"] = med(r["setup_cpu_ms"] - r["loading_cpu_ms"] for r in runs)
    # judged on CPU time: on a loaded machine the wall time waits for the processor (the fastest
    # sample's wall time shows what the set-up takes when it does not)
    row["fixed_target_5ms_met"] = row["cold_fixed_cpu_ms"] <= 5.0
    shutil.rmtree(tmp, ignore_errors=True)
    return row


CASES = {"native_logs": case_native_logs, "memory": case_memory, "setup": case_setup}
