"""ethobt's temporary files, ``.NAME.PID.MARK.tmp``: their names, and removing the ones that
killed ethobt processes left behind, never another program's (docs/files.md *Temporaries*).

MARK is 16 hex digits, 8 random and 8 of a sha256 of the name, the PID and the random half,
so a file that another program named alike fails the check (but for 1 in 2^32). A leftover is
removed only if its name passes, its process no longer runs, and it is a regular file (not a
symlink) of this user. The writer itself is :mod:`ethobt.base.fileio`.
"""

from __future__ import annotations

import hashlib
import os
import stat
from pathlib import Path


def alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _check(name: str, pid: int, random: str) -> str:
    return hashlib.sha256(f"ethobt:{name}:{pid}:{random}".encode()).hexdigest()[:8]


def temporary_name(name: str, pid: int, random: str) -> str:
    """The temporary of file ``name`` written by process ``pid``: ``.NAME.PID.MARK.tmp``, MARK
    being ``random`` (8 hex digits) and a check of the three (docs/files.md)."""
    return f".{name}.{pid}.{random}{_check(name, pid, random)}.tmp"


def _temporary_owner(name: str) -> tuple[str, int] | None:
    """(target name, PID) of an ethobt temporary; None for any other name (another program's
    file named alike fails the check)."""
    if not (name.startswith(".") and name.endswith(".tmp")):
        return None
    parts = name[1:-4].rsplit(".", 2)
    if len(parts) != 3 or not parts[1].isdigit() or len(parts[2]) != 16:
        return None
    target, pid, mark = parts[0], int(parts[1]), parts[2]
    return (target, pid) if temporary_name(target, pid, mark[:8]) == name else None


def ours(path: Path) -> bool:
    """A regular file (not a symlink) of this user: what ethobt may remove or move."""
    try:
        info = path.lstat()
    except OSError:
        return False
    return stat.S_ISREG(info.st_mode) and info.st_uid == os.geteuid()


def clean_temporaries(directory: Path, name: str | None = None) -> None:
    """Remove the temporaries in ``directory`` (of file ``name`` only, if given) that ethobt
    processes which no longer run left behind."""
    try:
        names = [p for p in directory.iterdir() if p.name.endswith(".tmp")]
    except OSError:
        return
    for leftover in names:
        owner = _temporary_owner(leftover.name)
        if owner is None or (name is not None and owner[0] != name):
            continue
        if not alive(owner[1]) and ours(leftover):
            leftover.unlink(missing_ok=True)
