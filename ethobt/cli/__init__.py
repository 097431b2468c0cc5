"""The ``ethobt`` command line (the console script ``ethobt = "ethobt.cli:app"``).

Ctrl-C while the command's modules load ends with ``interrupted`` and exit status 130, without
a traceback: the handler is installed before anything else is imported. Once a command runs,
:class:`ethobt.cli.boundary.Boundary` handles it (docs/errors.md).
"""

from __future__ import annotations

from ethobt.cli.interrupt import while_starting

while_starting()

from ethobt.cli.app import app  # noqa: E402
from ethobt.cli.files import SCHEMA_PATH  # noqa: E402

__all__ = ["SCHEMA_PATH", "app"]
