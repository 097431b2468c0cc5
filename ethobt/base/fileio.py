"""The one writer: every file ethobt writes (task YAML, LTM, traces, models, plots, schema)
goes through here, so that a crash or a full disk never leaves a broken file behind.

Each file is written to a temporary file beside its target (``.NAME.PID.MARK.tmp``, created with
``O_EXCL | O_NOFOLLOW``), flushed, fsynced and moved over the target with ``os.replace``; on any
error the temporary is removed and the user's file is untouched. A symlink is written through to
its target, the target's mode is kept and a read-only target is refused. Temporaries left by a
killed process are removed by the next write beside them, but only ethobt's
(:mod:`ethobt.base.temporaries`): another program's ``.x.123.abcd.tmp`` is left alone.
:class:`Transaction` replaces several files of one task together (the task YAML and its
``.ltm.json``) behind a journal that :func:`recover` checks before it moves anything, and
:func:`locked` keeps a second ``learn`` off a file. The scheme is described in ``docs/files.md``.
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

from ethobt.base.bounded import loads, read_bytes
from ethobt.base.errors import EXIT_OS, LockHeld, PathError
from ethobt.base.temporaries import alive, clean_temporaries, ours, temporary_name

#: Tests set this to k: the process SIGKILLs itself at its k-th write point (kill-at-every-write).
KILL_ENV = "ETHOBT_KILL_AT_WRITE"
#: Journals of ethobt before 0.x named every pair by absolute path; they are refused, not followed.
LEGACY_JOURNAL_PREFIX = ".ethobt-journal."
JOURNAL_SUFFIX = ".journal.json"
MAX_JOURNAL_BYTES = 65_536
_HEX = "0123456789abcdef"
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


_NEW = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW


def _temporary(path: Path, random: str | None = None) -> tuple[int, Path]:
    tmp = path.with_name(temporary_name(path.name, os.getpid(), random or secrets.token_hex(4)))
    return os.open(tmp, _NEW, 0o600), tmp


@contextmanager
def open_atomic(target: Path | str, *, follow: bool = True) -> Iterator[BinaryIO]:
    """A binary file object for writing ``target``; it replaces ``target`` only when the block
    ends without an error (text writers wrap it, e.g. in ``io.TextIOWrapper``). With
    ``follow=False`` a symlink at ``target`` is replaced, not written through (ethobt's own
    files: journals)."""
    path = writable_target(target) if follow else Path(target)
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


def write_atomic(target: Path | str, data: str | bytes, *, follow: bool = True) -> None:
    """Write ``data`` (str: UTF-8, newlines as given) to ``target`` atomically."""
    with open_atomic(target, follow=follow) as fh:
        fh.write(data.encode("utf-8") if isinstance(data, str) else data)


def keep_backup(target: Path, old: bytes) -> Path:
    """Keep a copy of ``target``'s previous content; returns where it went.

    ``NAME.bak`` is the original the user wrote: it is written once, the first time ethobt
    replaces the file, and never overwritten. Later versions go to ``NAME.bak.1`` (the newest)
    up to ``NAME.bak.3``. A backup is ethobt's own file: a symlink planted at its name is
    replaced, never written through.
    """
    first = target.with_name(target.name + ".bak")
    if not os.path.lexists(first):
        write_atomic(first, old, follow=False)
        return first
    for gen in range(BACKUP_GENERATIONS, 1, -1):
        older = target.with_name(f"{target.name}.bak.{gen - 1}")
        if older.exists():
            os.replace(older, target.with_name(f"{target.name}.bak.{gen}"))
    newest = target.with_name(f"{target.name}.bak.1")
    write_atomic(newest, old, follow=False)
    return newest


#: A task's family: the directories and names its transaction's files may have (docs/files.md).
Family = tuple[frozenset[Path], tuple[str, ...]]


def family(task: Path | str) -> Family:
    """Where the files of ``task``'s transactions live: beside the task file (through a
    symlink: beside its target) or beside the name the user gave, named like either."""
    given = Path(task).absolute()
    real = writable_target(given)
    return frozenset({real.parent, given.parent}), (real.name, given.name)


def belongs(path: Path, of: Family) -> bool:
    """Whether absolute ``path`` is a file of the family: one of its directories, and the task's
    name or one after its stem (``t.yaml`` -> ``t.ltm.json``); no ``..``, no NUL."""
    dirs, names = of
    name = path.name
    if ".." in path.parts or "\0" in str(path) or path.parent not in dirs or name in ("", "."):
        return False
    return any(name == n or name.startswith(Path(n).stem + ".") for n in names)


def journal_name(owner: str, pid: int) -> str:
    """The journal of task file ``owner``'s transaction in process ``pid``."""
    return f".{owner}.{pid}{JOURNAL_SUFFIX}"


class Transaction:
    """Files of one task replaced together: after a crash all are old or all are new.

    ``stage`` writes each new file completely to its temporary; ``commit`` then writes a
    journal beside the first target (the task) naming the targets, all of the task's
    :func:`family`, and the random marker their temporaries' names derive from (the commit
    point: one atomic write), moves the temporaries into place and removes the journal.
    :func:`recover` checks and finishes a journal a killed process left behind, so a reader
    sees the old set (no journal) or the new set.
    """

    def __init__(self) -> None:
        self.staged: list[tuple[Path, Path]] = []
        self.random = secrets.token_hex(4)
        self.family: Family | None = None

    def stage(self, target: Path | str, data: str | bytes) -> Path:
        """Write the new content of ``target`` beside it; returns the temporary (to check it).
        The first target is the task; the others must be of its :func:`family`."""
        path = writable_target(target).absolute()  # the journal must not depend on the cwd
        if self.family is None:
            self.family = family(target)
        elif not belongs(path, self.family) or path in (t for _, t in self.staged):
            raise ValueError(f"{path} is not a file of {self.staged[0][1]}'s transaction, or "
                             "staged twice")
        clean_temporaries(path.parent, path.name)
        try:
            fd, tmp = _temporary(path, self.random)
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
        owner = self.staged[0][1]
        journal = owner.with_name(journal_name(owner.name, os.getpid()))
        record = {"ethobt_journal": 2, "owner": str(owner), "pid": os.getpid(),
                  "random": self.random, "targets": [str(t) for _, t in self.staged]}
        try:
            write_atomic(journal, json.dumps(record), follow=False)
        except BaseException:  # before the commit point: everything stays old
            self.abort()
            raise
        _finish(journal, self.staged)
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


def _finish(journal: Path, pairs: list[tuple[Path, Path]]) -> None:
    """Move every committed temporary into place (again, if a crash came between), then drop
    the journal. If the first move fails nothing has changed: the journal and the temporaries
    are removed (all old); after a later failure the journal stays for :func:`recover`."""
    moved = 0
    try:
        for tmp, target in pairs:
            if ours(tmp):
                os.replace(tmp, target)
                moved += 1
                write_point()
        for directory in {target.parent for _, target in pairs}:
            _fsync_dir(directory)
        journal.unlink(missing_ok=True)
    except OSError as err:
        if moved == 0:
            journal.unlink(missing_ok=True)
            for tmp, _ in pairs:
                tmp.unlink(missing_ok=True)
        reason = f"cannot write: {err.strerror or err}"
        raise PathError(
            pairs[moved][1] if moved < len(pairs) else journal, reason, EXIT_OS
        ) from None
    write_point()


def _journal_pairs(journal: Path, task: Path, pid: int, of: Family) -> list[tuple[Path, Path]]:
    """The (temporary, target) pairs of a journal, after checking that it is one ethobt wrote
    for ``task``'s transaction; ValueError (the reason) for anything else."""
    if not ours(journal):
        raise ValueError("not a regular file of this user")
    record = loads(read_bytes(journal, MAX_JOURNAL_BYTES, "journal").decode("utf-8"))
    if not isinstance(record, dict) or record.get("ethobt_journal") != 2:
        raise ValueError("not an ethobt journal")
    if record.get("owner") != str(task) or record.get("pid") != pid:
        raise ValueError("it names another task or process than its name does")
    random, targets = record.get("random"), record.get("targets")
    if not (isinstance(random, str) and len(random) == 8 and set(random) <= set(_HEX)):
        raise ValueError("no marker of 8 hex digits")
    if not (isinstance(targets, list) and 0 < len(targets) <= 16 and targets[0] == str(task)):
        raise ValueError(f"its targets are not a list that starts with {task.name}")
    paths = [Path(t) for t in targets if isinstance(t, str) and Path(t).is_absolute()]
    if len(set(paths)) != len(targets) or not all(belongs(t, of) for t in paths):
        raise ValueError(f"it names files that are not {task.name}'s, or one twice")
    return [(t.with_name(temporary_name(t.name, pid, random)), t) for t in paths]


def recover(path: Path | str) -> None:
    """Finish the transactions that dead processes committed for task file ``path``; a journal
    that is not one ethobt wrote for it is refused (PathError, exit 2) and nothing is moved."""
    of = family(path)
    task = writable_target(Path(path).absolute())
    directory = task.parent
    try:
        found = [p for p in directory.iterdir() if p.name.startswith(LEGACY_JOURNAL_PREFIX)
                 or (p.name.startswith(f".{task.name}.") and p.name.endswith(JOURNAL_SUFFIX))]
    except OSError:
        return
    for journal in sorted(found):
        if journal.name.startswith(LEGACY_JOURNAL_PREFIX):
            raise PathError(journal, "a journal of an older ethobt, or planted: not followed, "
                            "nothing moved; remove it to go on")
        pid_text = journal.name[len(task.name) + 2 : -len(JOURNAL_SUFFIX)]
        if pid_text.isdigit() and alive(int(pid_text)):
            continue
        try:
            if not pid_text.isdigit():
                raise ValueError("its name holds no process id")
            pairs = _journal_pairs(journal, task, int(pid_text), of)
        except (ValueError, RecursionError, PathError) as err:
            reason = err.message if isinstance(err, PathError) else str(err)
            raise PathError(journal, f"not a journal of {task.name}'s transaction ({reason}): "
                            "nothing moved; remove it to go on") from None
        _finish(journal, pairs)
    for folder in of[0]:
        clean_temporaries(folder)


def _open_lock(lock: Path, target: Path | str) -> int:
    """The lock file's descriptor; a symlink is never followed, and must be a regular file."""
    try:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK, 0o644)
    except OSError as err:
        why = "is a symlink; not followed" if err.errno == errno.ELOOP else err.strerror or err
        raise PathError(target, f"cannot lock: {lock.name} {why}", EXIT_OS) from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise PathError(target, f"cannot lock: {lock.name} is not a regular file", EXIT_OS)
    return fd


@contextmanager
def locked(target: Path | str) -> Iterator[None]:
    """Hold the lock of ``target`` (``.NAME.lock`` beside it) or refuse at once, naming the PID
    that holds it; the lock dies with its process, so a killed ``learn`` never blocks the next."""
    path = writable_target(target)
    lock = path.with_name(f".{path.name}.lock")
    while True:
        fd = _open_lock(lock, target)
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
            same = os.fstat(fd).st_ino == os.lstat(lock).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # the holder removed the file while we opened it: lock the new one
    try:
        try:
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode("ascii"))
        except OSError as err:
            raise PathError(target, f"cannot lock: {err.strerror or err}", EXIT_OS) from None
        recover(target)  # the name the user gave: its directory is the task's family too
        yield
    finally:
        lock.unlink(missing_ok=True)
        os.close(fd)
