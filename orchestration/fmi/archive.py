"""Safe extraction of FMU and SSP archives.

An entry that would land outside the extraction folder (``../`` in its name, an absolute path, a
drive letter) or that is a symbolic link is refused with :class:`ArchiveError` before anything is
written ("zip slip").
"""
from __future__ import annotations

import os
import stat
import zipfile
import zlib
from pathlib import Path, PurePosixPath, PureWindowsPath

from orchestration.files import WRITE_ERRNOS, OutputError


class ArchiveError(ValueError):
    """An archive is broken or unsafe to extract."""


def check_members(z: zipfile.ZipFile, name: str) -> None:
    for info in z.infolist():
        member = info.filename
        p = PurePosixPath(member.replace("\\", "/"))
        if p.is_absolute() or PureWindowsPath(member).drive or member.startswith(("/", "\\")):
            raise ArchiveError(f"{name}: refused: entry {member!r} has an absolute path")
        if ".." in p.parts:
            raise ArchiveError(f"{name}: refused: entry {member!r} escapes the extraction folder")
        mode = info.external_attr >> 16
        if stat.S_ISLNK(mode):
            raise ArchiveError(f"{name}: refused: entry {member!r} is a symbolic link")


def safe_extract(path: str | Path, into: str | Path) -> Path:
    """Extract ``path`` into the folder ``into`` after checking every entry; returns ``into``."""
    path, into = Path(path), Path(into)
    try:
        with zipfile.ZipFile(path) as z:
            check_members(z, path.name)
            into.mkdir(parents=True, exist_ok=True)
            root = str(into.resolve())
            # A second, purely lexical check (no file-system call per entry: resolving each one
            # cost 0.1 s for the AUV's seven FMUs of ~65 files each): check_members has already
            # refused absolute names, ".." and links.
            for info in z.infolist():
                target = os.path.normpath(os.path.join(root, info.filename))
                if target != root and not target.startswith(root + os.sep):
                    raise ArchiveError(f"{path.name}: refused: entry {info.filename!r} escapes the extraction folder")
            for info in z.infolist():
                try:
                    z.extract(info, root)
                except (zipfile.BadZipFile, zlib.error, EOFError) as exc:   # the archive opens, this member does not
                    raise ArchiveError(f"{path.name}: the archive's member {info.filename!r} is corrupt ({exc})") from None
                except OSError as exc:   # a full disk, a file too large: the extraction failed, not the archive
                    if exc.errno not in WRITE_ERRNOS:
                        raise
                    raise OutputError(Path(root) / info.filename, exc) from None
    except zipfile.BadZipFile as exc:
        raise ArchiveError(f"{path.name}: not a valid zip archive ({exc})") from None
    return into
