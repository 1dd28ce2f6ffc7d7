"""FMU log messages: the ``--log`` levels, one bounded sink per instance, the categories enabled.

Every FMU is instantiated with logging on, so that its Error-status messages are never lost (an
FMU may drop them with logging off). What it then logs goes to the instance's *sink*:

* the C sink (``orchestration/fmi/_fmilog.c``, ``_fmilog.Sink``) receives FMI 2.0 and 3.0
  messages straight from the FMU through its own C logger (FMI 2's variadic logger formats with
  ``vsnprintf``), counts them by status and keeps the last :data:`RING` of them; only a message
  at or above the level's threshold calls into Python (:data:`THRESHOLD`);
* :class:`PySink`, the fallback where the C module was not compiled, does the same in Python
  (a deque of :data:`RING` messages) behind FMPy's logger proxy.

Either way memory stays bounded whatever the length of the run, and a sink offers the same:
``error_count`` (messages of status Discard and worse: any of them fails the run, see
``FmuInstance.check``), ``errors_address`` (the same count as a C long, read by the C tick loop),
``add(status, category, message)``, ``messages()`` (oldest first), ``counts()`` and
``last_error()``.

``--log`` (``run``, ``sweep``, the API's ``log=``) sets what is printed on stderr, one line per
message prefixed with the component, and which categories are enabled:

=========  ==========================  =============================================================
level      printed                     categories enabled (where ``<LogCategories>`` lists any)
=========  ==========================  =============================================================
error      Discard, Error, Fatal       the error and warning ones (:func:`enabled_categories`)
warning    and Warning (the default)   the same
info       and OK                      the same
debug      everything                  every category (the FMU's own default with logging on)
=========  ==========================  =============================================================

``run.json`` gets, per component, the counts by status and the ring's last messages
(:func:`summary`).
"""
from __future__ import annotations

import ctypes
import sys
from collections import deque

from orchestration.errors import UsageError

try:
    from orchestration.fmi import _fmilog
except ImportError:  # no C compiler at install time: the Python sink keeps the same bounds
    _fmilog = None

LEVELS = ("error", "warning", "info", "debug")
DEFAULT_LEVEL = "warning"
#: The lowest status printed (and, from the C sink, handed to Python) at each level.
THRESHOLD = {"error": 2, "warning": 1, "info": 0, "debug": 0}
#: Messages each sink keeps (the most recent ones); run.json lists them.
RING = 100
#: Characters of a message the ring keeps (the C sink's RING_TEXT less its NUL); the last error is kept whole.
RING_TEXT = 511
STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")

#: Categories of the FMI standard's list (FMI 2.0 section 2.2.4) that carry errors and warnings.
ERROR_CATEGORIES = frozenset({"logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal"})
#: Categories that switch on everything (never enabled to narrow the logging).
ALL_CATEGORIES = frozenset({"logAll", "logall", "all"})


def c_module():
    """The optional C module of the log sinks, or None where it was not compiled."""
    return _fmilog


def check_level(level: str) -> str:
    if level not in LEVELS:
        raise UsageError(f"--log: expected one of {', '.join(LEVELS)}, got {level!r}")
    return level


def status_name(status: int) -> str:
    return STATUS[status] if 0 <= status < len(STATUS) else f"status {status}"


def console(name: str):
    """The forward of a sink: one line on stderr per message, prefixed with the component."""
    def forward(status: int, category: str, message: str) -> None:
        text = " | ".join(line.rstrip() for line in str(message).splitlines() if line.strip()) or "(empty message)"
        cat = f" [{category}]" if category else ""
        print(f"{name}: {status_name(status)}{cat}: {text}", file=sys.stderr)
    return forward


class PySink:
    """The C sink's bookkeeping in Python (where ``_fmilog`` was not compiled): messages counted
    by status, the last ``capacity`` kept, the last error kept whole, and ``forward`` called for
    a message of status ``threshold`` and above."""

    def __init__(self, name: str, threshold: int = 1, forward=None, capacity: int = RING):
        self.name, self.threshold, self.capacity, self.forward = name, threshold, capacity, forward
        self.error_count = 0
        # The same count as a C long, which the C executor (master/cloop.py) reads after every
        # call as the Python operations read error_count (an attribute: cheaper in their loop).
        self.errors = ctypes.c_long(0)
        self.errors_address = ctypes.addressof(self.errors)
        self._ring: deque = deque(maxlen=capacity)
        self._counts = [0] * (len(STATUS) + 1)
        self._last_error = ""

    def add(self, status: int, category, message) -> None:
        status = int(status)
        msg = message.decode("utf-8", "replace") if isinstance(message, bytes) else (message or "")
        cat = category.decode("utf-8", "replace") if isinstance(category, bytes) else (category or "")
        self._counts[status if 0 <= status < len(STATUS) else len(STATUS)] += 1
        if self.capacity:
            self._ring.append((status, cat[:63], msg if len(msg) <= RING_TEXT else msg[:RING_TEXT - 3] + "..."))
        if status >= 2:
            self._last_error = msg
            self.error_count += 1
            self.errors.value = self.error_count
        if status >= self.threshold and self.forward is not None:
            self.forward(status, cat, msg)

    def messages(self) -> list[tuple[int, str, str]]:
        return list(self._ring)

    def counts(self) -> tuple[int, ...]:
        return tuple(self._counts)

    def last_error(self) -> str:
        return self._last_error


def make_sink(name: str, level: str = DEFAULT_LEVEL, capacity: int = RING, python: bool = False):
    """The sink of one instance at ``level``: the C one where compiled (unless ``python``)."""
    threshold = THRESHOLD[check_level(level)]
    if _fmilog is not None and not python:
        return _fmilog.Sink(name, threshold, console(name), capacity)
    return PySink(name, threshold, console(name), capacity)


def in_c(sink) -> bool:
    """Whether the sink receives the FMU's messages in C (its callbacks are its own)."""
    return _fmilog is not None and isinstance(sink, _fmilog.Sink)


def enabled_categories(categories, level: str) -> list[str] | None:
    """The categories to enable with ``fmi2SetDebugLogging`` / ``fmi3SetDebugLogging`` after
    instantiating: those of ``categories`` ((name, description) pairs of ``<LogCategories>``)
    that carry errors and warnings, by the FMI standard's names or a name or description that
    says error, warning or fatal; None to leave the FMU as instantiated (``--log debug``, no
    categories listed, or none recognised: enabling none is not possible, nCategories = 0 means
    all of them)."""
    if level == "debug" or not categories:
        return None
    picked = []
    for name, description in categories:
        if name in ALL_CATEGORIES:
            continue
        words = f"{name} {description}".lower()
        if name in ERROR_CATEGORIES or any(w in words for w in ("error", "warning", "fatal")):
            picked.append(name)
    return picked or None


def category_array(names: list[str]):
    """The C array of category names the SetDebugLogging functions take."""
    return (ctypes.c_char_p * len(names))(*[n.encode("utf-8") for n in names])


def summary(sinks, level: str) -> dict:
    """What run.json says of the FMUs' log messages: per component the counts by status (those
    that occurred) and the last messages kept (bounded: at most RING each)."""
    comps = {}
    for s in sinks:
        counts = s.counts()
        named = {status_name(i) if i < len(STATUS) else "other": n for i, n in enumerate(counts) if n}
        comps[s.name] = {"counts": named, "messages": [{"status": status_name(st), "category": cat, "message": msg}
                                                       for st, cat, msg in s.messages()]}
    return {"level": level, "kept_per_component": RING, "receiver": "c" if _fmilog is not None else "python",
            "components": comps}
