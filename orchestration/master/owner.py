"""Where a run's results go by default, and whose results a folder holds.

Without ``--out``, ``run`` writes into ``results/<stem>/`` beside the scenario file; a scenario
inside the project keeps the project's ``results/<stem>/`` (where ``make run`` and the seed
reports have always looked). Either way two scenarios of the same file name in different
folders could meet in one folder (``--out``, or the project's ``results/``): ``run.json``
records the scenario's absolute path and the SHA-256 of its bytes, and a run of *another*
scenario into a folder that holds one's results is refused (exit 2) unless ``--overwrite``,
which removes the other's result files first. The same scenario (the same path, edited or not)
replaces its own results, as it always has. A sweep's folder is owned the same way, through its
``sweep.json``.
"""
from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

from orchestration.paths import PROJECT

#: The owner record of a sweep's folder (a run's is its run.json).
SWEEP_OWNER = "sweep.json"


def default_out(source: str | Path, sub: str = "") -> Path:
    """``results/[sub/]<stem>/`` beside ``source``; inside the project, the project's ``results/``."""
    p = Path(source).absolute()
    base = PROJECT if _inside_project(p) else p.parent
    return base / "results" / sub / p.stem if sub else base / "results" / p.stem


def _inside_project(p: Path) -> bool:
    try:
        p.resolve().relative_to(PROJECT.resolve())
        return True
    except (ValueError, OSError):
        return False


def sha256_of(path: str | Path) -> str | None:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


def identity(source: str | Path, key: str = "scenario") -> dict[str, str | None]:
    """What run.json (``key`` = "scenario") or sweep.json ("sweep") says of the file it ran."""
    return {key: str(Path(source).absolute()), f"{key}_sha256": sha256_of(source)}


def _same(a: str, b: Path) -> bool:
    try:
        return Path(a).resolve() == b.resolve()
    except (OSError, ValueError):
        return False


def _recorded(record: Path, key: str) -> str | None:
    """The absolute path an owner record names, or None (no record, a broken one, an old one
    that recorded a relative path)."""
    try:
        info = json.loads(record.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    owner = info.get(key) if isinstance(info, dict) else None
    return owner if isinstance(owner, str) and Path(owner).is_absolute() else None


def _other_stems(out: Path, stem: str) -> list[str]:
    """Stems of run result files in ``out`` that are not ``stem``'s (a run whose run.json says
    nothing: one that crashed before writing it, or written by an older version)."""
    stems = set()
    for p in out.glob("*.csv*"):
        name = p.name
        for suffix in (".csv.partial", ".csv"):
            if name.endswith(suffix) and not name.startswith("."):
                stems.add(name[: -len(suffix)])
    # A run writes its NPZ beside its CSV (or, crashed, the supervisor its run.json): a CSV of the
    # user's own, alone, is not a run's.
    ran = {s for s in stems if list(out.glob(f"{s}.npz*")) or (out / "run.json").exists()}
    ran.discard("profile")
    return sorted(s for s in ran if s != stem)


def owner_problem(out: Path, source: Path, what: str = "--out", sweep: bool = False) -> str | None:
    """Why ``source``'s results must not go into ``out`` (another scenario's or sweep's are
    there), or None."""
    key, record = ("sweep", out / SWEEP_OWNER) if sweep else ("scenario", out / "run.json")
    kind = "sweep" if sweep else "scenario"
    owner = _recorded(record, key)
    if owner is not None and not _same(owner, source):
        return (f"{what} {out}: it holds the results of another {kind}, {owner} (its {record.name}); "
                f"expected another folder, or --overwrite to replace them")
    if owner is None and not sweep:
        others = _other_stems(out, source.stem)
        if others:
            return (f"{what} {out}: it holds the results of another scenario ({', '.join(f'{s}.csv' for s in others)}); "
                    f"expected another folder, or --overwrite to replace them")
    return None


def clear_other(out: Path, source: Path, sweep: bool = False) -> None:
    """``--overwrite``: remove what another scenario's run (or sweep) left in ``out``: only the
    files a run or a sweep writes, by name, never anything else."""
    from orchestration.master.checks import run_output_names

    if sweep:
        for name in ("index.csv", "summary.csv", SWEEP_OWNER):
            (out / name).unlink(missing_ok=True)
        for name in ("runs", "plots"):
            if (out / name).is_dir():
                shutil.rmtree(out / name)
        return
    owner = _recorded(out / "run.json", "scenario")
    stems = set(_other_stems(out, source.stem)) | ({Path(owner).stem} if owner else set())
    for stem in stems - {source.stem}:
        for name in run_output_names(stem):
            (out / name).unlink(missing_ok=True)
    if owner is not None and not _same(owner, source):
        (out / "run.json").unlink(missing_ok=True)


__all__ = ["SWEEP_OWNER", "clear_other", "default_out", "identity", "owner_problem", "sha256_of"]
