"""Loading FMUs into this process: extraction, one copy of PythonFMU's binary, FMPy's wrappers, logs.

One :class:`FmuLoader` holds what a process keeps between runs (the default one, :func:`default_loader`,
is shared by every run; a test can make a fresh one):

* extracted folders, one per FMU file version (``safe_extract``), removed when the process ends;
* hard links between byte-identical PythonFMU export binaries, so dlopen loads one copy;
* FMPy's slave wrappers, reused once their instance is freed (building one costs 3-4 ms);
* the router of log messages that arrive through FMPy's logger proxy (:class:`LogRouter`: FMI 1.0,
  and FMI 2.0 where the C log sinks of ``orchestration/fmi/logs.py`` were not compiled).

Two things are process-wide by nature and kept once for every loader: that FMI 2 logger callback
(FMPy's native logger proxy has a single target) and which PythonFMU libraries dlopen holds (they
are never unloaded, see :meth:`FmuLoader.extract`).
"""
from __future__ import annotations

import atexit
import ctypes
import hashlib
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from orchestration.errors import SimulationError
from orchestration.fmi.archive import safe_extract


class LogRouter:
    """One FMI 2 callback struct for the process, dispatching log messages by instance name to
    the instances' sinks (orchestration/fmi/logs.py), where they do not go to the C sinks directly.

    FMPy's native logger proxy (which formats the C varargs message) keeps a single global
    target, so per-instance Python callbacks would be misattributed and, once garbage collected,
    dangle; one callback that lives as long as the process avoids both.
    """

    def __init__(self) -> None:
        self.sinks: dict = {}
        self._callbacks = None
        self._callbacks1 = None

    def listen(self, sink) -> None:
        self.sinks[sink.name] = sink

    def forget(self, sink) -> None:
        if self.sinks.get(sink.name) is sink:
            del self.sinks[sink.name]

    def fmi2_callbacks(self):
        if self._callbacks is not None:
            return self._callbacks
        from fmpy import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                               fmi2CallbackLoggerTYPE)

        sinks = self.sinks

        def logger(env, instance, status, category, message):
            sink = sinks.get((instance or b"").decode("utf-8", "replace"))
            if sink is not None:
                sink.add(status, category, message)

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            from fmpy.logging import addLoggerProxy
            addLoggerProxy(ctypes.byref(cb))
        except Exception:  # noqa: BLE001 - older FMPy: messages arrive unformatted
            pass
        self._callbacks = cb
        return cb

    def fmi1_callbacks(self):
        """The FMI 1.0 callback struct: the same logger (FMPy's native proxy, which formats the
        message, then the router) in FMI 1.0's layout, which adds ``stepFinished`` (NULL: every
        doStep here is synchronous)."""
        if self._callbacks1 is not None:
            return self._callbacks1
        from fmpy.fmi1 import (fmi1CallbackAllocateMemoryTYPE, fmi1CallbackFreeMemoryTYPE, fmi1CallbackFunctions,
                               fmi1CallbackLoggerTYPE)
        from fmpy import calloc, free

        cb2 = self.fmi2_callbacks()
        cb = fmi1CallbackFunctions()
        # The two logger types have one signature; the FMI 2 struct's pointer is the proxy's.
        cb.logger = ctypes.cast(cb2.logger, fmi1CallbackLoggerTYPE)
        cb.allocateMemory = fmi1CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi1CallbackFreeMemoryTYPE(free)
        cb.stepFinished = None
        self._callbacks1 = cb
        return cb


LOGS = LogRouter()


class FmuLoader:
    """Extracts, links and wraps FMUs for the runs of one process (see the module docstring)."""

    # What dlopen holds is process state, whichever loader extracted it: path -> (path, size, mtime)
    # of every PythonFMU library loaded, and whether any FMU library was loaded at all.
    _python_libraries: dict[str, tuple] = {}
    _any_loaded = False
    # whether a PythonFMU FMU with PythonFMU's own binary (not our export library) was loaded:
    # that binary can corrupt the heap at exit (see exit_process)
    _exit_defect_loaded = False

    def __init__(self, logs: LogRouter = LOGS) -> None:
        self.logs = logs
        self._root: Path | None = None
        self._extracted: dict[tuple, str] = {}
        self._binaries: dict[tuple[int, str], Path] = {}
        self._wrappers: dict[tuple, list] = {}
        # Seconds spent extracting FMUs and loading their libraries into FMPy's wrappers: the part
        # of a run's set-up that is FMU loading (make bench, case setup, measures the rest).
        self.loading_s = 0.0

    # -- extraction -----------------------------------------------------------------------------
    def extract(self, path: Path, component: str = "", python_fmu: bool = False) -> str:
        """Extract an FMU once (keyed by path, size and mtime) and reuse the folder.

        The FMU's shared library is never unloaded: unloading PythonFMU's library and loading it
        again in the same process crashes it, and dlopen of the same path just reuses the handle.
        """
        st = path.stat()
        key = (str(path), st.st_size, st.st_mtime_ns)
        if key in self._extracted:
            return self._extracted[key]
        earlier = FmuLoader._python_libraries.get(str(path))
        if python_fmu and earlier is not None and earlier != key:
            # A second version of a PythonFMU library in one process would share the first one's
            # Python modules by name (defect B (docs/fmi-notes.md)) and has been seen to corrupt the heap at exit.
            raise SimulationError(component, 0.0, f"{path.name} changed on disk after this process loaded it "
                                  f"(rebuilt?); a PythonFMU FMU cannot be loaded again in the same process: "
                                  f"start a new process")
        if self._root is None:
            self._root = Path(tempfile.mkdtemp(prefix="marine-fmu-"))
            atexit.register(shutil.rmtree, self._root, True)
        a = time.perf_counter()
        folder = safe_extract(path, self._root / f"{len(self._extracted)}_{path.stem}")
        if python_fmu:
            self.share_binaries(folder)
            FmuLoader._python_libraries[str(path)] = key
            if not has_our_export_library(folder):
                FmuLoader._exit_defect_loaded = True
        self._extracted[key] = str(folder)
        FmuLoader._any_loaded = True
        self.loading_s += time.perf_counter() - a
        return self._extracted[key]

    def share_binaries(self, folder: Path) -> None:
        """Make a PythonFMU FMU's library a hard link to an identical one extracted before.

        Every PythonFMU FMU carries the same export binary under its own name; loaded from seven
        files it is seven copies of the same code competing for the instruction cache on every FMI
        call. dlopen recognises a file it has loaded by device and inode, so hard links give one
        loaded copy (the binary keeps no per-library state: each instance names its own resources
        folder and Python module). Measured on AUV Case 1, seven FMUs: 0.88 -> 0.84 s. Only
        byte-identical files are linked; where the file system refuses a link the copy stays.
        """
        for lib in (Path(folder) / "binaries").glob("*/*"):
            if not lib.is_file() or lib.suffix not in (".so", ".dll", ".dylib"):
                continue
            data = lib.read_bytes()
            key = (len(data), hashlib.sha256(data).hexdigest())
            first = self._binaries.get(key)
            if first is None:
                self._binaries[key] = lib
                continue
            tmp = lib.with_name(lib.name + ".link")
            try:
                os.link(first, tmp)
                os.replace(tmp, lib)
            except OSError:
                tmp.unlink(missing_ok=True)

    # -- FMPy's wrappers ------------------------------------------------------------------------
    def wrapper(self, cls, itf, unzipdir: str, name: str):
        """(FMPy's wrapper object for one instance, its pool key), reused once an earlier instance
        of the same extracted FMU has been freed.

        Constructing an ``FMU2Slave``/``FMU3Slave`` loads and wraps every FMI function of the library
        (``inspect.signature`` for each): 3-4 ms per FMU, 25 ms of an AUV run's 0.85 s and most of
        a short sweep run's set-up. The wrapper holds no instance state but ``component`` and the
        callbacks, which ``instantiate`` sets again.
        """
        key = (cls, unzipdir, itf.model_identifier, itf.guid)
        pool = self._wrappers.get(key)
        if pool:
            fmu = pool.pop()
            fmu.instanceName, fmu.component = name, None
        else:
            a = time.perf_counter()
            fmu = load_library(cls, name, guid=itf.guid, unzipDirectory=unzipdir, modelIdentifier=itf.model_identifier,
                               instanceName=name)
            self.loading_s += time.perf_counter() - a
        return fmu, key

    def release_wrapper(self, key: tuple, fmu) -> None:
        """Return a wrapper whose instance was freed normally (never one that reported Fatal)."""
        self._wrappers.setdefault(key, []).append(fmu)

    def pooled_wrappers(self) -> list:
        return [f for pool in self._wrappers.values() for f in pool]

    # -- what PythonFMU leaves behind -----------------------------------------------------------
    @staticmethod
    def dedupe_sys_path() -> None:
        """PythonFMU inserts its resources folder at the front of ``sys.path`` at every instantiation
        (defect C); with extractions reused per process, the copies are exact duplicates: keep the
        first of each, so a long sweep's ``sys.path`` stays one entry per FMU file."""
        sys.path[:] = list(dict.fromkeys(sys.path))   # the first of each, in order


def load_library(cls, component: str, **kwargs):
    """FMPy's wrapper ``cls(**kwargs)``, which loads the FMU's library and looks up every FMI
    function: a library that cannot be loaded or lacks a function (ctypes' OSError and
    AttributeError) fails the run naming the component, not with a traceback.

    FMPy reports a library that is missing or does not load (a corrupt file, another
    architecture, a dependency not found) as a bare ``Exception``, and does so after changing the
    working folder to the library's, which it restores only on success: the folder is put back
    here, so a relative ``--out`` still means what it meant."""
    cwd = os.getcwd()
    try:
        return cls(**kwargs)
    except (OSError, AttributeError) as exc:
        raise SimulationError(component, 0.0, f"the FMU's library cannot be used: {exc}") from None
    except Exception as exc:  # FMPy's own bare Exception, and only that, is its load failure
        if type(exc) is not Exception:
            raise
        raise SimulationError(component, 0.0, f"the FMU's library cannot be used: {exc}") from None
    finally:
        if os.getcwd() != cwd:
            os.chdir(cwd)


_DEFAULT = FmuLoader()


def default_loader() -> FmuLoader:
    """The loader every run of this process uses unless it is given another."""
    return _DEFAULT


def fmu_libraries_loaded() -> bool:
    """True once this process has loaded an FMU's shared library (they are never unloaded)."""
    return FmuLoader._any_loaded


def has_our_export_library(folder: Path) -> bool:
    """Does the unzipped PythonFMU (or pythonfmu3) FMU in ``folder`` run on our export library
    (orchestration/fmubinary) rather than on PythonFMU's own binary?"""
    binaries = Path(folder) / "binaries"
    # FMI 2.0 keeps them in linux64/, FMI 3.0 in x86_64-linux/ (fmi3_export.c, the pythonfmu3 variants)
    libs = [*binaries.glob("linux64/*.so"), *binaries.glob("x86_64-linux/*.so")]
    return bool(libs) and all(b"_marine_fmu_export" in lib.read_bytes() for lib in libs)


def exit_defect_loaded() -> bool:
    """True once this process loaded a PythonFMU FMU that runs on PythonFMU's own binary."""
    return FmuLoader._exit_defect_loaded


def exit_process(code: int, force: bool = False) -> None:
    """End the process with ``code`` without running native library destructors, if it must.

    PythonFMU's own binary can corrupt the heap while the process exits (a use-after-free in its
    library destructor, docs/fmi-notes.md; seen as "corrupted double-linked list" and SIGABRT
    after a successful run, in our master, in pytest and in a C host), which would turn a success
    into exit code 134. Our FMUs, FMI 2.0 and FMI 3.0 (``--fmi3``), run on our own export
    libraries, which have no such defect: a process that loaded only those (and native FMUs)
    exits normally, and this returns. Once an FMU with PythonFMU's or pythonfmu3's binary was
    loaded (a third-party one, or ours built without a C compiler), or with ``force``, this runs the atexit handlers, flushes the
    standard streams and leaves with ``os._exit``.
    """
    if not (force or exit_defect_loaded()):
        return
    try:
        atexit._run_exitfuncs()
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except Exception:  # noqa: BLE001 - exiting: a broken stream must not stop os._exit
                pass
        os._exit(code)


def exit_main(code: int):
    """``raise SystemExit(exit_main(main()))`` for a command's ``__main__``: see exit_process."""
    exit_process(code)
    return code
