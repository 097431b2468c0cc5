"""Ctrl-C at any moment: exit status 130 and the one line ``interrupted``, never a traceback.

While the command line loads, and whenever the interrupt lands inside an import (a command's
modules load when it runs), the process ends at once: Python ignores an exception raised in
importlib's lock callbacks, so a ``KeyboardInterrupt`` there would be lost. Elsewhere it is a
``KeyboardInterrupt``, which :class:`ethobt.cli.boundary.Boundary` turns into the same line
(docs/errors.md). SIGTERM (a service manager stopping the command) is unwound the same way, as
:class:`Terminated`: ``terminated``, exit status 143, the writers' temporaries removed. It imports
only the exit statuses, so that it is installed first.
"""

from __future__ import annotations

import os
import signal
from types import FrameType

from ethobt.base.errors import EXIT_INTERRUPTED

#: 128 + SIGTERM, as a shell reports a process SIGTERM ended
EXIT_TERMINATED = 128 + signal.SIGTERM


class Terminated(KeyboardInterrupt):
    """SIGTERM while a command runs: unwound as Ctrl-C is (``finally`` blocks run), exit 143."""


def exit_now(signum: int, frame: FrameType | None) -> None:
    """End the process as interrupted (nothing has been written yet, or only atomically)."""
    if signum == signal.SIGTERM:
        os.write(2, b"terminated\n")
        os._exit(EXIT_TERMINATED)
    os.write(2, b"interrupted\n")
    os._exit(EXIT_INTERRUPTED)


def during_command(signum: int, frame: FrameType | None) -> None:
    """A ``KeyboardInterrupt`` for the boundary, or :func:`exit_now` inside an import."""
    here = frame
    while here is not None:
        if here.f_code.co_filename.startswith("<frozen importlib"):
            exit_now(signum, frame)
        here = here.f_back
    raise Terminated if signum == signal.SIGTERM else KeyboardInterrupt


def while_starting() -> None:
    """Install :func:`exit_now` for the time the command line loads."""
    signal.signal(signal.SIGINT, exit_now)
    signal.signal(signal.SIGTERM, exit_now)


def while_running() -> None:
    """Install :func:`during_command` once a command runs."""
    signal.signal(signal.SIGINT, during_command)
    signal.signal(signal.SIGTERM, during_command)
