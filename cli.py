"""The ``ethobt`` command from a checkout: ``python cli.py ...`` (the design card's top level).

The command itself lives in :mod:`ethobt.cli`; the installed wheel has no top-level ``cli``
module (its console script is ``ethobt.cli:app``), so this file only forwards.
"""

from ethobt.cli import SCHEMA_PATH, app

__all__ = ["SCHEMA_PATH", "app"]

if __name__ == "__main__":
    app()
