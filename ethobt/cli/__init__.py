"""The ``ethobt`` command line (the console script ``ethobt = "ethobt.cli:app"``).

Ctrl-C while the command's modules load ends with ``interrupted`` and exit status 130, without
a traceback: the handler is installed before anything else is imported. Once a command runs,
:class:`ethobt.cli.boundary.Boundary` handles it (docs/errors.md).
"""

from __future__ import annotations

import os
import signal


def _interrupted_while_starting(signum: int, frame: object) -> None:
    """Ctrl-C before a command runs (while the imports below load): no traceback."""
    os.write(2, b"interrupted\n")
    os._exit(130)


signal.signal(signal.SIGINT, _interrupted_while_starting)

from ethobt.cli.app import app  # noqa: E402
from ethobt.cli.files import SCHEMA_PATH  # noqa: E402

__all__ = ["SCHEMA_PATH", "app"]
