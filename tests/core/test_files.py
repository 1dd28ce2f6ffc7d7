"""Files that are never half-written (issue 29): one run per output folder, the CSV named
``.partial`` until the run completes, every other file renamed into place only when complete, no
output over an input, and a full disk or a closed or full standard output ending a command with
one line (exit 1), never a traceback.

A full disk is a file-size limit (``RLIMIT_FSIZE``) in a child process: its writes fail with EFBIG
(Python ignores SIGXFSZ) at exactly the byte the limit says, as writes to a full disk fail with ENOSPC.
"""
from __future__ import annotations

import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from orchestration.cli import main
from orchestration.errors import EXIT_FAIL, EXIT_OK, EXIT_USAGE
from orchestration.files import (LOCK_NAME, FolderBusy, OutputError, folder_lock, replacing, write_bytes,
                                 write_text)
from orchestration.master.recorder import read_csv
from tests.core.helpers import lag_step, scenario, write

PROJECT = Path(__file__).resolve().parents[2]
DEMO = PROJECT / "scenarios" / "demo" / "lag_loop.toml"
WAIT_S = 120.0     # s a child may take to start or end on a loaded machine
#: bytes a child may write per file: more than a run's header, less than the demo's CSV (34 kB)
#: or any FMU (1.2 MB for lag.fmu)
FSIZE = 20_000


def _child(args: list[str], fsize: int | None = None, close_stdout: bool = False, **kw) -> subprocess.Popen:
    def setup() -> None:
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        if fsize is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))
        if close_stdout:
            os.close(1)

    kw.setdefault("stdout", subprocess.PIPE)
    return subprocess.Popen([sys.executable, "-m", "orchestration", *args], cwd=PROJECT, stderr=subprocess.PIPE,
                            text=True, preexec_fn=setup, **kw)


def _finish(proc: subprocess.Popen) -> tuple[int, str, str]:
    out, err = proc.communicate(timeout=WAIT_S)
    return proc.returncode, out or "", err


def _leftovers(folder: Path) -> list[str]:
    """Temporary files of the atomic writes (hidden ``.name.<pid>-<n>.tmp.suffix``)."""
    return sorted(p.name for p in folder.rglob("*") if ".tmp" in p.name)


def _fault_loop(mode: int, stop: float = 0.5) -> dict:
    """step -> fault -> lag; ``mode`` 1 makes the fault block raise at t = 0.2 s."""
    return scenario({"src": {"fmu": "step", "parameters": {"t_step": 0.0, "y0": 0.0, "y1": 1.0}},
                     "fault": {"fmu": "fault", "parameters": {"t_fail": 0.2, "mode": mode}},
                     "plant": {"fmu": "lag", "parameters": {"T": 0.5, "K": 1.0}}},
                    [("src.y", "fault.u"), ("fault.y", "plant.u")], stop=stop, step=0.001)


# ----------------------------------------------------------------------------------------------
# the shared helper
# ----------------------------------------------------------------------------------------------
def test_a_write_that_fails_half_way_leaves_the_old_file_and_no_temporary_one(tmp_path):
    target = write_text(tmp_path / "table.csv", "old\n")
    with pytest.raises(RuntimeError, match="half-way"):
        with replacing(target) as tmp:
            tmp.write_text("new, but not all of it", encoding="utf-8")
            raise RuntimeError("half-way")
    assert target.read_text(encoding="utf-8") == "old\n" and os.listdir(tmp_path) == ["table.csv"]
    write_bytes(target, b"new\n")
    assert target.read_bytes() == b"new\n" and os.listdir(tmp_path) == ["table.csv"]


def test_a_write_error_names_the_target_not_the_temporary_file(tmp_path):
    with pytest.raises(OutputError, match=rf"^cannot write {tmp_path / 'x.bin'}: No space left on device$"):
        with replacing(tmp_path / "x.bin"):
            raise OSError(28, "No space left on device")
    assert os.listdir(tmp_path) == []


def test_the_folder_lock_is_reentrant_in_a_process_and_refuses_another(tmp_path):
    with folder_lock(tmp_path):
        with folder_lock(tmp_path):      # run_structure inside cmd_run, execute inside run_structure
            pass
        assert (tmp_path / LOCK_NAME).read_text().strip() == str(os.getpid())
        code = subprocess.run([sys.executable, "-c", "import sys; from orchestration.files import folder_lock\n"
                               "try:\n  with folder_lock(sys.argv[1]): pass\n"
                               "except Exception as e: print(e); sys.exit(2)", str(tmp_path)],
                              cwd=PROJECT, capture_output=True, text=True, timeout=WAIT_S)
        assert code.returncode == 2 and f"another run (pid {os.getpid()})" in code.stdout, code
    with folder_lock(tmp_path):          # released: taken again at once
        pass
    assert issubclass(FolderBusy, ValueError)


# ----------------------------------------------------------------------------------------------
# one run per output folder
# ----------------------------------------------------------------------------------------------
@pytest.mark.fmu
def test_a_second_run_into_a_folder_in_use_is_refused_with_the_other_runs_pid(fmus_built, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    with folder_lock(out):     # this test process is "the other run"
        code, _, err = _finish(_child(["run", str(DEMO), "--out", str(out), "-q", "--no-plot"]))
    assert code == EXIT_USAGE, err
    assert err.strip() == (f"error: --out {out}: another run (pid {os.getpid()}) is writing into this folder; "
                           f"wait until it ends or choose another folder")
    assert sorted(os.listdir(out)) == [LOCK_NAME]     # nothing written by the refused run


@pytest.mark.fmu
def test_two_runs_into_one_folder_never_both_write_and_a_killed_run_releases_it(fmus_built, tmp_path):
    """Issue 29: both exited 0 and the CSV was the two runs' rows interleaved."""
    scen, out = write(tmp_path, lag_step(stop=1.0e5, step=0.001)), tmp_path / "out"
    first = _child(["run", str(scen), "--out", str(out), "-q", "--no-plot"])
    partial = out / "scen.csv.partial"
    t_end = time.monotonic() + WAIT_S
    while not (partial.is_file() and len(partial.read_text().splitlines()) > 1):
        assert first.poll() is None and time.monotonic() < t_end, "the first run did not start recording"
        time.sleep(0.1)
    code, _, err = _finish(_child(["run", str(scen), "--out", str(out), "-q", "--no-plot"]))
    assert code == EXIT_USAGE and f"another run (pid {first.pid}) is writing into this folder" in err, err
    first.kill()                         # no clean-up runs: the kernel releases the lock
    first.communicate(timeout=WAIT_S)
    short = write(tmp_path, lag_step(stop=0.5, step=0.001))
    code, _, err = _finish(_child(["run", str(short), "--out", str(out), "-q", "--no-plot"]))
    assert code == EXIT_OK, err
    _, data = read_csv(out / "scen.csv")
    assert data.shape[0] == 501 and np.all(np.diff(data[:, 0]) > 0)


# ----------------------------------------------------------------------------------------------
# the CSV while the run goes, and after a failure
# ----------------------------------------------------------------------------------------------
def test_a_failed_run_leaves_partial_files_named_so_and_a_complete_run_the_final_names(tmp_path, capsys):
    out = tmp_path / "out"
    bad = write(tmp_path, _fault_loop(mode=1))
    assert main(["run", str(bad), "--out", str(out), "--no-fmi", "-q", "--no-plot"]) == EXIT_FAIL
    err = capsys.readouterr().err
    assert f"are on disk, in {out / 'scen.csv.partial'} and scen.npz.partial (named .partial: the run did not " \
           f"complete)" in err, err
    assert sorted(os.listdir(out)) == [LOCK_NAME, "run.json", "scen.csv.partial", "scen.npz.partial"]
    info = json.loads((out / "run.json").read_text())
    assert not info["ok"] and (info["csv"], info["npz"]) == ("scen.csv.partial", "scen.npz.partial")
    _, rows = read_csv(out / "scen.csv.partial")
    with np.load(out / "scen.npz.partial") as z:
        assert np.array_equal(z["data"], rows) and rows[-1, 0] < 0.2 + 1e-9
    good = write(tmp_path, _fault_loop(mode=0))
    assert main(["run", str(good), "--out", str(out), "--no-fmi", "-q", "--no-plot"]) == EXIT_OK
    # the earlier failure's partial files say nothing about this run: gone
    assert sorted(os.listdir(out)) == [LOCK_NAME, "run.json", "scen.csv", "scen.npz"]
    info = json.loads((out / "run.json").read_text())
    assert info["ok"] and (info["csv"], info["npz"]) == ("scen.csv", "scen.npz")


def test_a_result_name_taken_by_a_folder_is_refused_before_the_run(tmp_path, capsys):
    """Issue 29: ``<stem>.csv`` a folder gave a traceback."""
    scen, out = write(tmp_path, lag_step()), tmp_path / "out"
    for name in ("scen.csv", "run.json", "scen.npz.partial"):
        (out / name).mkdir(parents=True)
        assert main(["run", str(scen), "--out", str(out), "--no-fmi", "-q"]) == EXIT_USAGE
        err = capsys.readouterr().err
        assert f"--out {out}: {name} is a folder there, where the run writes a file of that name" in err, err
        assert "Traceback" not in err and not (out / "scen.csv.partial").exists()
        (out / name).rmdir()


def test_a_run_never_writes_over_its_own_scenario(tmp_path, capsys):
    """A scenario whose name is one the run writes (``scen.npz`` holding TOML), run into its folder."""
    scen = write(tmp_path, lag_step(), name="scen.npz")
    before = scen.read_bytes()
    assert main(["run", str(scen), "--out", str(tmp_path), "--no-fmi", "-q", "--no-plot"]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert f"the run writes {scen}: it is the scenario {scen}, which the command reads" in err, err
    assert scen.read_bytes() == before


# ----------------------------------------------------------------------------------------------
# a full disk
# ----------------------------------------------------------------------------------------------
def test_a_full_disk_during_a_run_ends_it_with_one_line_and_keeps_the_partial_csv(tmp_path):
    out = tmp_path / "out"
    code, _, err = _finish(_child(["run", str(DEMO), "--out", str(out), "--no-fmi", "-q"], fsize=FSIZE))
    assert code == EXIT_FAIL, err
    partial = out / "lag_loop.csv.partial"
    assert err == f"error: cannot write {partial}: File too large; what was written so far stays in it\n"
    assert partial.stat().st_size == FSIZE and not (out / "lag_loop.csv").exists()
    assert _leftovers(out) == []


@pytest.mark.fmu
def test_a_full_disk_while_extracting_an_fmu_is_one_line_too(fmus_built, tmp_path):
    code, _, err = _finish(_child(["run", str(DEMO), "--out", str(tmp_path / "out"), "-q"], fsize=FSIZE))
    assert code == EXIT_FAIL and err.startswith("error: cannot write ") and err.endswith(": File too large\n"), err
    assert err.count("\n") == 1


@pytest.mark.fmu
@pytest.mark.parametrize("command", ["export-ssp", "export-fmu", "export-osp"])
def test_a_full_disk_during_an_export_leaves_neither_the_file_nor_a_temporary_one(fmus_built, tmp_path, command):
    out = tmp_path / "exports"
    out.mkdir()
    target = {"export-ssp": out / "demo.ssp", "export-fmu": out / "sub.fmu", "export-osp": out / "osp"}[command]
    extra = ["--components", "ctrl,sat"] if command == "export-fmu" else []
    code, _, err = _finish(_child([command, str(DEMO), str(target), *extra], fsize=FSIZE))
    assert code == EXIT_FAIL, err
    assert err.startswith("error: cannot write ") and err.endswith(": File too large\n") and err.count("\n") == 1
    assert _leftovers(out) == []
    if command == "export-osp":   # a folder: no FMU in it is truncated
        assert [p.name for p in target.glob("*.fmu")] == []
    else:
        assert not target.exists()


# ----------------------------------------------------------------------------------------------
# standard output closed or full
# ----------------------------------------------------------------------------------------------
def test_a_full_standard_output_is_one_line_and_exit_1():
    with open("/dev/full", "w") as full:
        code, _, err = _finish(_child(["list"], stdout=full))
    assert (code, err) == (EXIT_FAIL, "error: cannot write to standard output: No space left on device\n")


def test_a_closed_standard_output_is_one_line_and_exit_1_before_anything_is_done(tmp_path):
    out = tmp_path / "out"
    code, _, err = _finish(_child(["run", str(DEMO), "--out", str(out), "--no-fmi", "-q"], close_stdout=True,
                                  stdout=None))
    assert code == EXIT_FAIL and err == ("error: cannot write to standard output: it is closed (nothing can be "
                                         "reported: redirect it to a file or /dev/null instead)\n"), err
    assert not out.exists()


def test_a_reader_that_goes_away_is_still_a_success():
    proc = _child(["list"])
    proc.stdout.readline()
    proc.stdout.close()                 # `list | head -1`
    _, err = proc.communicate(timeout=WAIT_S)
    assert proc.returncode == EXIT_OK and "Traceback" not in err, err


# ----------------------------------------------------------------------------------------------
# the build
# ----------------------------------------------------------------------------------------------
@pytest.mark.fmu
def test_a_build_that_fails_half_way_keeps_the_old_fmu_whole(fmus_built, tmp_path, monkeypatch):
    import pythonfmu.builder

    from orchestration.build import build

    shutil.copy(fmus_built / "lag.fmu", tmp_path / "lag.fmu")
    before = (tmp_path / "lag.fmu").read_bytes()

    def half(script, dest, **kw):
        Path(dest).write_bytes(b"PK\x03\x04 the first bytes of a zip, and then the disk was full")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(pythonfmu.builder.FmuBuilder, "build_FMU", staticmethod(half))
    with pytest.raises(OutputError, match=rf"cannot write {tmp_path / 'lag.fmu'}: No space left on device"):
        build(tmp_path, ["lag"], force=True, quiet=True)
    assert (tmp_path / "lag.fmu").read_bytes() == before and _leftovers(tmp_path) == []


def test_a_report_that_cannot_write_ends_with_one_line_and_exit_1(tmp_path, capsys):
    from orchestration.reports.common import report_command

    @report_command
    def report(argv):
        write_text(tmp_path / "table.csv", "x\n")
        with replacing(tmp_path / "figure.png"):
            raise OSError(28, "No space left on device")

    assert report([]) == EXIT_FAIL
    assert capsys.readouterr().err == f"error: cannot write {tmp_path / 'figure.png'}: No space left on device\n"
    assert sorted(os.listdir(tmp_path)) == ["table.csv"]
