"""Writing files that are never half-written, one run per output folder, inputs never overwritten.

Low in the package order (it imports only the standard library and ``orchestration.errors``), so
every layer writes its files the same way:

* :func:`replacing` gives a temporary path in the target's own folder (a hidden name ending in the
  target's suffix, so NumPy and Matplotlib pick the format from it); the file is flushed to disk
  and renamed over the target (``os.replace``, atomic on POSIX) only once complete. On any failure
  the temporary file is removed and the target is untouched. :func:`write_text`,
  :func:`write_bytes` and :func:`opened` are the usual shapes of it.
* :func:`folder_lock` holds an exclusive ``flock`` on ``<folder>/.marine-fmu.lock`` (with the
  holder's pid in it) while a run writes into the folder; a second run is refused with the
  other's pid. The kernel releases the lock however the process ends.
* :func:`same_file_problem` refuses an output path that is one of the inputs.
* An ``OSError`` while writing (disk full, file too large, an I/O error) becomes an
  :class:`OutputError` naming the file: a failed command (exit 1), not bad input.
"""
from __future__ import annotations

import errno
import fcntl
import itertools
import os
import re
import shutil
import sys
import threading
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Iterable, Iterator

from orchestration.errors import UsageError

LOCK_NAME = ".marine-fmu.lock"
PARTIAL = ".partial"    # the suffix of a run's data file while it is written, and after a failed run

_counter = itertools.count()
_held: dict[str, list] = {}      # resolved folder -> [open lock file, depth] (re-entrant in a process)
_held_lock = threading.Lock()

#: errno values that mean the file system, not the user's input, refused the write.
WRITE_ERRNOS = frozenset(e for e in (errno.ENOSPC, errno.EFBIG, errno.EDQUOT, errno.EIO, errno.EROFS)
                         if e is not None)


class OutputError(OSError):
    """A file could not be written (disk full, file too large, an I/O error): the command failed
    (exit 1); nothing half-written is left under the target's name."""

    def __init__(self, path: Path | str, exc: OSError, partial: Path | None = None) -> None:
        why = exc.strerror or str(exc)
        kept = ("" if partial is None else "; what was written so far stays in it" if Path(partial) == Path(path)
                else f"; what was written so far is in {partial}")
        super().__init__(exc.errno, f"cannot write {path}: {why}{kept}")
        self.path, self.partial = Path(path), partial

    def __str__(self) -> str:
        return self.strerror or ""


class FolderBusy(UsageError):
    """Another process holds the output folder's lock (raised as bad usage: exit 2)."""


def temporary_name(path: Path) -> Path:
    """A fresh hidden name beside ``path`` ending in its suffix: ``.name.<pid>-<n>.tmp.csv``."""
    return path.with_name(f".{path.stem}.{os.getpid()}-{next(_counter)}.tmp{path.suffix}")


def _sync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _sync_folder(folder: Path) -> None:
    """Make a rename durable (the folder's entry); best effort where a folder cannot be opened."""
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextmanager
def replacing(path: str | Path, *, sync: bool = True) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; when the block ends without an exception the file
    written there is flushed to disk (``sync``) and renamed to ``path``. On any exception it is
    removed; an ``OSError`` is raised again as :class:`OutputError` naming ``path``."""
    path = Path(path)
    tmp = temporary_name(path)
    try:
        yield tmp
        if sync:
            _sync(tmp)
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            raise OutputError(path, exc) from exc
        raise
    if sync:
        _sync_folder(path.parent)


@contextmanager
def opened(path: str | Path, mode: str = "w", *, sync: bool = True, **kwargs) -> Iterator[IO]:
    """``open(path, mode)`` for writing, through :func:`replacing`: the target appears complete or not at all."""
    with replacing(path, sync=sync) as tmp:
        with open(tmp, mode, **kwargs) as fh:
            yield fh


def write_text(path: str | Path, text: str, *, encoding: str = "utf-8", sync: bool = True) -> Path:
    with opened(path, "w", encoding=encoding, newline="", sync=sync) as fh:
        fh.write(text)
    return Path(path)


def write_bytes(path: str | Path, data: bytes, *, sync: bool = True) -> Path:
    with opened(path, "wb", sync=sync) as fh:
        fh.write(data)
    return Path(path)


def copy_file(src: str | Path, dst: str | Path) -> Path:
    """Copy ``src`` to ``dst`` through a temporary file (a full disk leaves no truncated copy)."""
    with replacing(dst) as tmp:
        shutil.copyfile(src, tmp)
    return Path(dst)


def same_file(a: Path, b: Path) -> bool:
    """``a`` and ``b`` name the same file (resolved paths, or the same inode where both exist)."""
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
        return a.resolve() == b.resolve()
    except OSError:
        return False


def same_file_problem(out: Path, inputs: Iterable[tuple[str, Path]], what: str) -> str | None:
    """"<what> <out>: it is <role> <input>; ..." when the output ``out`` is one of the ``inputs``
    ((role, path) pairs), else None: an export must never overwrite what it reads."""
    for role, path in inputs:
        if path is not None and same_file(Path(out), Path(path)):
            return (f"{what} {out}: it is {role} {path}, which the command reads: expected another file name "
                    f"(an output never overwrites an input)")
    return None


def _read_pid(path: Path) -> int | None:
    try:
        text = path.read_text(encoding="ascii").strip()
        return int(text.split()[0]) if text else None
    except (OSError, ValueError, IndexError):
        return None


@contextmanager
def folder_lock(folder: str | Path, what: str = "--out") -> Iterator[None]:
    """Hold the exclusive lock of an output folder while the block runs (re-entrant within a
    process). Raises :class:`FolderBusy`, naming the other holder's pid, when another process
    holds it. The folder must exist."""
    folder = Path(folder)
    key = str(folder.resolve())
    with _held_lock:
        entry = _held.get(key)
        if entry is not None:
            entry[1] += 1
    if entry is None:
        entry = [_acquire(folder, what), 1]
        with _held_lock:
            _held[key] = entry
    try:
        yield
    finally:
        with _held_lock:
            entry[1] -= 1
            last = entry[1] == 0
            if last:
                del _held[key]
        if last:
            fh = entry[0]
            try:
                fh.truncate(0)
            except OSError:
                pass
            fcntl.flock(fh, fcntl.LOCK_UN)
            fh.close()


def _acquire(folder: Path, what: str):
    path = folder / LOCK_NAME
    try:
        fh = open(path, "a+", encoding="ascii")
    except OSError as exc:
        raise FolderBusy(f"{what} {folder}: cannot create its lock file {LOCK_NAME} "
                         f"({exc.strerror or exc})") from None
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as exc:
        fh.close()
        if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
            raise FolderBusy(f"{what} {folder}: cannot lock it ({exc.strerror or exc})") from None
        pid = _read_pid(path)
        who = f"another run (pid {pid})" if pid else "another run"
        raise FolderBusy(f"{what} {folder}: {who} is writing into this folder; wait until it ends or "
                         f"choose another folder") from None
    try:
        fh.seek(0)
        fh.truncate(0)
        fh.write(f"{os.getpid()}\n")
        fh.flush()
    except OSError:
        pass     # the pid is a courtesy for the message; the lock is what counts
    return fh


class StdoutError(OutputError):
    """Standard output is closed, or writing to it failed (a full disk, /dev/full): the command's
    report cannot be delivered (exit 1). A reader that went away (``| head``) is not this: that
    stays a ``BrokenPipeError``."""

    def __init__(self, exc: OSError) -> None:
        OSError.__init__(self, exc.errno, f"cannot write to standard output: {exc.strerror or exc}")
        self.path, self.partial = Path("<stdout>"), None


class _CheckedStdout:
    """sys.stdout with its write errors told apart from every other OSError (:class:`StdoutError`)."""

    def __init__(self, stream) -> None:
        self._stream = stream

    def __getattr__(self, name: str):
        return getattr(self._stream, name)

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            raise
        except OSError as exc:
            raise StdoutError(exc) from None

    def flush(self) -> None:
        try:
            self._stream.flush()
        except BrokenPipeError:
            raise
        except OSError as exc:
            raise StdoutError(exc) from None


def reserve_standard_fds() -> None:
    """Open /dev/null on any of fds 0, 1 and 2 that is closed, so that no file a command opens
    gets one of those numbers (a library writing to fd 1 would write into it)."""
    for fd in (0, 1, 2):
        try:
            os.fstat(fd)
        except OSError:
            new = os.open(os.devnull, os.O_RDWR)
            if new != fd:       # a lower one was free after all: keep ours where it is asked
                os.dup2(new, fd)
                os.close(new)


@contextmanager
def checked_stdout() -> Iterator[None]:
    """Run a command with standard output checked: closed at the start, or failing on a write,
    raises :class:`StdoutError`. Restores ``sys.stdout`` after."""
    reserve_standard_fds()
    if sys.stdout is None:
        raise StdoutError(OSError(errno.EBADF, "it is closed (nothing can be reported: redirect it to a file "
                                               "or /dev/null instead)"))
    original = sys.stdout
    sys.stdout = _CheckedStdout(original)
    try:
        yield
    finally:
        sys.stdout = original


def silence_stdout() -> None:
    """Point fd 1 at /dev/null and drop what sys.stdout holds, so the interpreter's final flush
    cannot fail a second time after a failed write (or a reader that went away)."""
    try:
        fd = os.open(os.devnull, os.O_WRONLY)
        os.dup2(fd, 1)
        os.close(fd)
    except OSError:
        pass


def say(text: str) -> None:
    """Print ``text`` to standard error; a standard error that is closed or full is not an error more."""
    try:
        print(text, file=sys.stderr if sys.stderr is not None else sys.__stderr__)
        if sys.stderr is not None:
            sys.stderr.flush()
    except (OSError, AttributeError, ValueError):
        pass


_ERRNO_TEXT = re.compile(r"^\[Errno [0-9]+\] ([^:]+)")


def write_failure(exc: OSError) -> str | None:
    """The line for an OSError that says a write failed (a full disk, a file too large), or None
    for any other (a bug: its traceback is wanted)."""
    if isinstance(exc, OutputError):
        return str(exc)
    if isinstance(exc, shutil.Error) and exc.args and isinstance(exc.args[0], list) and exc.args[0]:
        _src, dst, why = exc.args[0][0]    # copytree's collected failures: the first says it
        m = _ERRNO_TEXT.match(str(why))     # "[Errno 27] File too large: 'a' -> 'b'"
        return f"cannot write {dst}: {m.group(1) if m else why}"
    if exc.errno in WRITE_ERRNOS:
        return f"cannot write{' ' + str(exc.filename) if exc.filename else ''}: {exc.strerror or exc}"
    return None


@contextmanager
def supervisor_lock(out: Path) -> Iterator[None]:
    """``run``'s output folder lock in the command line's supervisor (cli.main), taken before the
    fork so that it is held for the whole run by the supervisor (which writes rescued rows and run.json after a crash) and, through the
    inherited descriptor, by the child (whose own ``folder_lock`` is then re-entrant); released
    when the supervisor ends, whatever the child did. A folder that cannot be made or locked here
    is left to the child, which reports why (a busy folder, an output path that is a file)."""
    reserve_standard_fds()   # the lock file must not take a closed stdout's fd 1
    made = not out.exists()
    if sys.stdout is None:   # the child refuses to run and says why: nothing to hold
        yield
        return
    try:
        out.mkdir(parents=True, exist_ok=True)
        lock = folder_lock(out)
        lock.__enter__()
    except (OSError, UsageError):
        yield
        return
    try:
        yield
    finally:
        lock.__exit__(None, None, None)
        if made:   # a run refused before it wrote anything leaves no folder behind (only the lock file)
            try:
                if [p.name for p in out.iterdir()] == [LOCK_NAME]:
                    (out / LOCK_NAME).unlink()
                    out.rmdir()
            except OSError:
                pass


def partial_name(path: Path) -> Path:
    """``run.csv`` -> ``run.csv.partial``: where a run's rows go while it runs, and stay if it fails."""
    return path.with_name(path.name + PARTIAL)


__all__ = ["FolderBusy", "LOCK_NAME", "OutputError", "PARTIAL", "StdoutError", "WRITE_ERRNOS", "checked_stdout",
           "copy_file", "folder_lock", "opened", "partial_name", "replacing", "supervisor_lock",
           "reserve_standard_fds", "same_file", "same_file_problem", "say", "silence_stdout", "temporary_name",
           "write_bytes", "write_failure", "write_text"]
