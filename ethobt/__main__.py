"""``python -m ethobt``: the ``ethobt`` command."""

from ethobt.cli import app

app()
