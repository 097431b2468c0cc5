"""The ``ethobt`` typer app, assembled from one module per command or group of commands.

A command's module loads, and typer turns its function into a click command, only when that
command runs or ``--help`` lists it: ``ethobt validate`` reads the signatures of no other
command and imports none of their modules. Each command module in turn imports what only it
uses inside its commands, so ``validate`` never loads the RNNPB network, the shards,
matplotlib or the web server (``tests/test_imports.py``, docs/performance.md).
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Iterator, MutableMapping
from typing import Annotated, Any

import typer
from typer._click import Command, Context
from typer.main import get_command_from_info, get_group_from_info
from typer.models import CommandInfo, TyperInfo

from ethobt.cli.boundary import Boundary

#: Every command, in the order ``--help`` lists them: its module under ``ethobt.cli`` and the
#: function (or, for a group, the typer app) in it.
COMMANDS = {
    "run": ("run", "run"),
    "learn": ("learn", "learn"),
    "show-tree": ("show", "show_tree"),
    "plot": ("traces", "plot"),
    "replay": ("traces", "replay"),
    "validate": ("files", "validate"),
    "schema": ("files", "schema"),
    "reference": ("files", "reference"),
    "imitate": ("imitate", "imitate_app"),
    "ros2": ("ros2", "ros2_app"),
    "init": ("examples", "init"),
    "examples": ("examples", "examples_app"),
}

#: The help of the command groups, as ``ethobt --help`` lists them.
GROUP_HELP = {
    "imitate": "RNNPB imitation learning of arm movements.",
    "ros2": "ROS 2: a simulated robot node for the ros2 world (docs/ros2.md).",
    "examples": "List the example tasks shipped with ethobt, or copy one.",
}


class _Commands(MutableMapping[str, Command]):
    """The top group's commands by name: each is built the first time it is looked up, so
    listing the names (click's suggestions for a typo) builds none."""

    def __init__(self) -> None:
        self._built: dict[str, Command] = {}

    def __getitem__(self, name: str) -> Command:
        if name not in self._built:
            if name not in COMMANDS:
                raise KeyError(name)
            self._built[name] = _build(name)
        return self._built[name]

    def __setitem__(self, name: str, command: Command) -> None:
        self._built[name] = command

    def __delitem__(self, name: str) -> None:
        del self._built[name]

    def __iter__(self) -> Iterator[str]:
        return iter([*COMMANDS, *(n for n in self._built if n not in COMMANDS)])

    def __len__(self) -> int:
        return sum(1 for _ in self)


def _build(name: str) -> Command:
    """The click command (or group) of ``name``, from its module, as typer would build it."""
    module, attribute = COMMANDS[name]
    target = getattr(importlib.import_module(f"ethobt.cli.{module}"), attribute)
    if isinstance(target, typer.Typer):
        for info in target.registered_commands:
            info.help = info.help or flowed(info.callback)
        return get_group_from_info(
            TyperInfo(target, name=name, help=GROUP_HELP[name]),
            pretty_exceptions_short=app.pretty_exceptions_short,
            suggest_commands=app.suggest_commands,
            rich_markup_mode=app.rich_markup_mode,
        )
    return get_command_from_info(
        CommandInfo(name=name, callback=target, help=flowed(target)),
        pretty_exceptions_short=app.pretty_exceptions_short,
        rich_markup_mode=app.rich_markup_mode,
    )


def flowed(callback: Any) -> str | None:
    """A command's docstring as its help: each paragraph one line, which the help screen
    wraps to the terminal (the docstring's own line breaks would break lines mid-sentence)."""
    doc = inspect.getdoc(callback)
    if doc is None:
        return None
    return "\n\n".join(" ".join(part.split()) for part in doc.split("\n\n"))


class Commands(Boundary):
    """The top group: the one error boundary, over commands built when first looked up."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.commands = _Commands()

    def list_commands(self, ctx: Context) -> list[str]:
        return list(self.commands)


app = typer.Typer(
    cls=Commands,
    help="ethobt: motivation-based behaviour trees (SBM/DBM) with SPRL and RNNPB learning.",
    no_args_is_help=True,
    context_settings={"help_option_names": ["-h", "--help"]},
)

#: The libraries whose versions ``--version`` prints beside ethobt's (bug reports need them).
VERSIONS_OF = ("numpy", "pybullet", "pydantic")


def _version(shown: bool) -> None:
    """``--version``: ethobt's version and those of :data:`VERSIONS_OF`, read from their
    installed metadata (nothing is imported), then exit."""
    if not shown:
        return
    from importlib import metadata

    from ethobt.base.version import __version__

    def installed(name: str) -> str:
        try:
            return metadata.version(name)
        except metadata.PackageNotFoundError:
            return "not installed"

    others = ", ".join(f"{name} {installed(name)}" for name in VERSIONS_OF)
    typer.echo(f"ethobt {__version__} ({others})")
    raise typer.Exit()


@app.callback()
def _top(
    version: Annotated[
        bool,
        typer.Option(
            "--version",
            callback=_version,
            is_eager=True,
            help="print the versions of ethobt, numpy, pybullet and pydantic, and exit",
        ),
    ] = False,
) -> None:
    # the commands are looked up by the group, so the callback only holds the top options
    pass
