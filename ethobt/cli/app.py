"""The ``ethobt`` typer app, assembled from one module per command or group of commands.

Each command module imports what only it uses inside its commands, so a command pays for what
it uses: ``ethobt validate`` never loads the RNNPB network, the shards, matplotlib or the web
server (``tests/test_imports.py``).
"""

from __future__ import annotations

import typer

from ethobt.cli import files, learn, run, show, traces
from ethobt.cli.boundary import Boundary
from ethobt.cli.imitate import imitate_app

app = typer.Typer(
    cls=Boundary,
    help="ethobt: motivation-based behaviour trees (SBM/DBM) with SPRL and RNNPB learning.",
    no_args_is_help=True,
    add_completion=False,
)
app.command()(run.run)
app.command()(learn.learn)
app.command("show-tree")(show.show_tree)
app.command()(traces.plot)
app.command()(traces.replay)
app.command()(files.validate)
app.command()(files.schema)
app.command()(files.reference)
app.add_typer(imitate_app, name="imitate", help="RNNPB imitation learning of arm movements.")
