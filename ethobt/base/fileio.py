"""The one writer: every file ethobt writes (task YAML, LTM, traces, models, plots, schema)
goes through here, so that a crash or a full disk never leaves a broken file behind.

Each file is written to a temporary file beside its target (``.NAME.PID.RANDOM.tmp``), flushed,
fsynced and moved over the target with ``os.replace``; on any error the temporary is removed
and the user's file is untouched. A symlink is written through to its target, the target's
mode is kept and a read-only target is refused. Temporaries left by a killed process are
removed by the next write beside them. :class:`Transaction` replaces several files together
(the task YAML and its ``.ltm.json``) behind a journal, and :func:`locked` keeps a second
``learn`` off a file. The scheme is described in ``docs/files.md``.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import secrets
import signal
import stat
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO

from ethobt.base.errors import EXIT_OS, LockHeld, PathError

#: Tests set this to k: the process SIGKILLs itself at its k-th write point (kill-at-every-write).
KILL_ENV = "ETHOBT_KILL_AT_WRITE"
JOURNAL_PREFIX = ".ethobt-journal."
BACKUP_GENERATIONS = 3
_write_points = 0
_UMASK = os.umask(0o022)
os.umask(_UMASK)


def write_point() -> None:
    """One step of a write after which a crash must leave every file old or new."""
    global _write_points
    at = os.environ.get(KILL_ENV)
    if at:
        _write_points += 1
        if _write_points == int(at):
            os.kill(os.getpid(), signal.SIGKILL)


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _pid_of(name: str, prefix: str) -> int | None:
    """The PID embedded in ``PREFIX + PID + .REST`` (None if the name is not of that form)."""
    head = name[len(prefix) :].split(".", 1)[0]
    return int(head) if name.startswith(prefix) and head.isdigit() else None


def writable_target(target: Path | str) -> Path:
    """The file to write for ``target``: a symlink's target; refuses what must not be replaced."""
    path = Path(target)
    if path.is_symlink():
        path = Path(os.path.realpath(path))
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        info = path.stat() if path.exists() else None
    except OSError as err:
        raise PathError(target, f"cannot write: {err.strerror or err}", EXIT_OS) from None
    if info is not None:
        if stat.S_ISDIR(info.st_mode):
            raise PathError(target, "is a directory; give a file name", EXIT_OS)
        if not stat.S_ISREG(info.st_mode):
            raise PathError(target, "is not a regular file; not overwritten", EXIT_OS)
        if info.st_mode & 0o222 == 0:
            raise PathError(target, "is read-only; not overwritten", EXIT_OS)
    return path


def _temporary_owner(name: str) -> tuple[str, int] | None:
    """(target name, PID) of a temporary ``.NAME.PID.RANDOM.tmp``; None for any other name."""
    if not (name.startswith(".") and name.endswith(".tmp")):
        return None
    parts = name[1:-4].rsplit(".", 2)
    if len(parts) != 3 or not parts[1].isdigit():
        return None
    return parts[0], int(parts[1])


def clean_temporaries(directory: Path, name: str | None = None) -> None:
    """Remove the temporaries in ``directory`` (of file ``name`` only, if given) that processes
    which no longer run left behind."""
    try:
        names = [p for p in directory.iterdir() if p.name.endswith(".tmp")]
    except OSError:
        return
    for leftover in names:
        owner = _temporary_owner(leftover.name)
        if owner is None or (name is not None and owner[0] != name):
            continue
        if not _alive(owner[1]):
            leftover.unlink(missing_ok=True)


def _new_mode(path: Path) -> int:
    try:
        return stat.S_IMODE(path.stat().st_mode)
    except FileNotFoundError:
        return 0o666 & ~_UMASK


def _fsync_dir(directory: Path) -> None:
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _temporary(path: Path) -> tuple[int, Path]:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    return os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600), tmp


@contextmanager
def open_atomic(target: Path | str) -> Iterator[BinaryIO]:
    """A binary file object for writing ``target``; it replaces ``target`` only when the block
    ends without an error (text writers wrap it, e.g. in ``io.TextIOWrapper``)."""
    path = writable_target(target)
    clean_temporaries(path.parent, path.name)
    try:
        fd, tmp = _temporary(path)
    except OSError as err:
        raise PathError(target, f"cannot write: {err.strerror or err}", EXIT_OS) from None
    try:
        try:
            with os.fdopen(fd, "wb") as fh:
                write_point()
                yield fh
                fh.flush()
                os.fsync(fh.fileno())
            write_point()
            os.chmod(tmp, _new_mode(path))
            os.replace(tmp, path)
            _fsync_dir(path.parent)
        except OSError as err:
            raise PathError(target, f"cannot write: {err.strerror or err}", EXIT_OS) from None
        write_point()
    finally:
        tmp.unlink(missing_ok=True)


def write_atomic(target: Path | str, data: str | bytes) -> None:
    """Write ``data`` (str: UTF-8, newlines as given) to ``target`` atomically."""
    with open_atomic(target) as fh:
        fh.write(data.encode("utf-8") if isinstance(data, str) else data)


def keep_backup(target: Path, old: bytes) -> Path:
    """Keep a copy of ``target``'s previous content; returns where it went.

    ``NAME.bak`` is the original the user wrote: it is written once, the first time ethobt
    replaces the file, and never overwritten. Later versions go to ``NAME.bak.1`` (the newest)
    up to ``NAME.bak.3``.
    """
    first = target.with_name(target.name + ".bak")
    if not first.exists():
        write_atomic(first, old)
        return first
    for gen in range(BACKUP_GENERATIONS, 1, -1):
        older = target.with_name(f"{target.name}.bak.{gen - 1}")
        if older.exists():
            os.replace(older, target.with_name(f"{target.name}.bak.{gen}"))
    newest = target.with_name(f"{target.name}.bak.1")
    write_atomic(newest, old)
    return newest


class Transaction:
    """Files replaced together: after a crash all are old or all are new.

    ``stage`` writes each new file completely to its temporary; ``commit`` then writes a
    journal naming every (temporary, target) pair (the commit point: one atomic write), moves
    the temporaries into place and removes the journal. :func:`recover` finishes a journal a
    killed process left behind, so a reader sees the old set (no journal) or the new set.
    """

    def __init__(self) -> None:
        self.staged: list[tuple[Path, Path]] = []

    def stage(self, target: Path | str, data: str | bytes) -> Path:
        """Write the new content of ``target`` beside it; returns the temporary (to check it)."""
        path = writable_target(target).absolute()  # the journal must not depend on the cwd
        clean_temporaries(path.parent, path.name)
        try:
            fd, tmp = _temporary(path)
            self.staged.append((tmp, path))
            with os.fdopen(fd, "wb") as fh:
                fh.write(data.encode("utf-8") if isinstance(data, str) else data)
                fh.flush()
                os.fsync(fh.fileno())
            os.chmod(tmp, _new_mode(path))
        except OSError as err:
            raise PathError(target, f"cannot write: {err.strerror or err}", EXIT_OS) from None
        write_point()
        return tmp

    def commit(self) -> None:
        if not self.staged:
            return
        first = self.staged[0][1]
        journal = first.with_name(f"{JOURNAL_PREFIX}{os.getpid()}.json")
        pairs = [[str(tmp), str(target)] for tmp, target in self.staged]
        write_atomic(journal, json.dumps({"replace": pairs}))
        _finish(journal, pairs)
        self.staged = []

    def abort(self) -> None:
        for tmp, _ in self.staged:
            tmp.unlink(missing_ok=True)
        self.staged = []

    def __enter__(self) -> Transaction:
        return self

    def __exit__(self, kind: object, err: object, tb: object) -> None:
        if kind is None:
            self.commit()
        else:
            self.abort()


def _finish(journal: Path, pairs: list[list[str]]) -> None:
    """Move every committed temporary into place (again, if a crash came between), then drop
    the journal. If the first move fails nothing has changed: the journal and the temporaries
    are removed (all old); after a later failure the journal stays for :func:`recover`."""
    moved = 0
    try:
        for tmp, target in pairs:
            if Path(tmp).exists():
                os.replace(tmp, target)
                moved += 1
                write_point()
        for directory in {Path(target).parent for _, target in pairs}:
            _fsync_dir(directory)
        journal.unlink(missing_ok=True)
    except OSError as err:
        if moved == 0:
            journal.unlink(missing_ok=True)
            for tmp, _ in pairs:
                Path(tmp).unlink(missing_ok=True)
        reason = f"cannot write: {err.strerror or err}"
        raise PathError(
            pairs[moved][1] if moved < len(pairs) else journal, reason, EXIT_OS
        ) from None
    write_point()


def recover(path: Path | str) -> None:
    """Finish the transactions that dead processes committed in ``path``'s directory."""
    directory = writable_parent(path)
    try:
        journals = [p for p in directory.iterdir() if p.name.startswith(JOURNAL_PREFIX)]
    except OSError:
        return
    for journal in journals:
        pid = _pid_of(journal.name, JOURNAL_PREFIX)
        if pid is None or _alive(pid) or not journal.name.endswith(".json"):
            continue
        try:
            pairs = json.loads(journal.read_text(encoding="utf-8"))["replace"]
        except (OSError, ValueError, KeyError, TypeError):
            continue  # not one of ours
        _finish(journal, pairs)
    clean_temporaries(directory)


def writable_parent(path: Path | str) -> Path:
    """The directory a file's writes happen in (a symlink's target's directory)."""
    target = Path(path)
    return Path(os.path.realpath(target)).parent if target.is_symlink() else target.parent


@contextmanager
def locked(target: Path | str) -> Iterator[None]:
    """Hold the lock of ``target`` (``.NAME.lock`` beside it) or refuse at once, naming the PID
    that holds it; the lock dies with its process, so a killed ``learn`` never blocks the next."""
    path = writable_target(target)
    lock = path.with_name(f".{path.name}.lock")
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as err:
            raise PathError(target, f"cannot lock: {err.strerror or err}", EXIT_OS) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as err:
            holder = os.read(fd, 32).decode("ascii", "replace").strip() or "unknown"
            os.close(fd)
            if err.errno not in (errno.EAGAIN, errno.EACCES):
                raise PathError(target, f"cannot lock: {err.strerror}", EXIT_OS) from None
            raise LockHeld(
                target,
                f"is being written by process {holder} (another 'ethobt learn'); not started",
            ) from None
        try:
            same = os.fstat(fd).st_ino == os.stat(lock).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # the holder removed the file while we opened it: lock the new one
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode("ascii"))
        recover(path)
        yield
    finally:
        lock.unlink(missing_ok=True)
        os.close(fd)
