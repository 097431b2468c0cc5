"""Typed, user-facing errors of the ethobt library, and the exit status each one maps to.

Library code raises these; the command line's one error boundary
(:mod:`ethobt.cli.boundary`) prints ``str()`` of the error as a single line and exits with
:attr:`EthobtError.exit_code`. Every other exception reaching it is a bug (:data:`EXIT_BUG`).
The table of exit statuses is ``docs/errors.md``.
"""

from __future__ import annotations

from pathlib import Path

#: Exit statuses of the ``ethobt`` command (documented in docs/errors.md).
EXIT_OK = 0
EXIT_FAILED = 1  # the run ended without reaching its goal; a check found something stale
EXIT_NOT_WRITTEN = EXIT_FAILED  # `learn` wrote nothing: the learned task would not do better
EXIT_BAD_INPUT = 2  # a task file, option, model or percept file the user must fix
EXIT_OS = 3  # the operating system refused: missing directory, permission, full disk
EXIT_LOCKED = 4  # another process holds the task file's lock
EXIT_RESOURCES = 5  # out of memory or recursion depth
EXIT_SILENT = 6  # a robot stopped sending a percept (the ros2 world, docs/ros2.md)
EXIT_REFUSED = 7  # a robot rejected or aborted an action goal, or refused a cancel (docs/ros2.md)
EXIT_BUG = 70  # an exception ethobt did not expect: a bug (EX_SOFTWARE of sysexits.h)
EXIT_INTERRUPTED = 130  # Ctrl-C (128 + SIGINT)


class EthobtError(Exception):
    """Base of every error meant for the user; ``str()`` is one line."""

    exit_code = EXIT_BAD_INPUT


class InvalidInput(EthobtError, ValueError):
    """A name, option or value given by the user that ethobt refuses. Also a ``ValueError``,
    which is what the library raised before its errors were typed."""


class TaskFileError(EthobtError):
    """One positioned error: ``str(e) == f"{path}:{line}:{col}: {message}"`` (1-based)."""

    def __init__(self, path: Path, line: int, col: int, message: str) -> None:
        super().__init__(f"{path}:{line}:{col}: {message}")
        self.path = path
        self.line = line
        self.col = col
        self.message = message


class PathError(EthobtError):
    """A file that cannot be read or written as asked: ``str(e) == f"{path}: {message}"``."""

    def __init__(self, path: Path | str, message: str, exit_code: int | None = None) -> None:
        super().__init__(f"{path}: {message}")
        self.path = Path(path)
        self.message = message
        if exit_code is not None:
            self.exit_code = exit_code


class LockHeld(PathError):
    """Another process holds the lock of a file (a second ``learn`` on one task)."""

    exit_code = EXIT_LOCKED


class NonFiniteValue(EthobtError):
    """A value became NaN or infinite while running: names the value and the tick."""

    def __init__(self, what: str, tick: int, value: float) -> None:
        super().__init__(f"{what} became {value} at tick {tick}; the run is stopped")
        self.what = what
        self.tick = tick
        self.value = value


class LimitExceeded(EthobtError):
    """A size given on the command line or in a file would not fit in memory."""


def os_error_line(err: OSError, path: Path | str | None = None) -> str:
    """One line for an ``OSError``: the path and the system's reason."""
    where = path if path is not None else err.filename
    reason = err.strerror or str(err) or type(err).__name__
    return f"{where}: {reason}" if where is not None else reason
