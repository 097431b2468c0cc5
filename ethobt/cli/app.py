"""The ``ethobt`` typer app, assembled from one module per command or group of commands.

A command's module loads, and typer turns its function into a click command, only when that
command runs or ``--help`` lists it: ``ethobt validate`` reads the signatures of no other
command and imports none of their modules. Each command module in turn imports what only it
uses inside its commands, so ``validate`` never loads the RNNPB network, the shards,
matplotlib or the web server (``tests/test_imports.py``, docs/performance.md).
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, MutableMapping
from typing import Any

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
}

#: The help of the command groups, as ``ethobt --help`` lists them.
GROUP_HELP = {
    "imitate": "RNNPB imitation learning of arm movements.",
    "ros2": "ROS 2: a simulated robot node for the ros2 world (docs/ros2.md).",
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
        return get_group_from_info(
            TyperInfo(target, name=name, help=GROUP_HELP[name]),
            pretty_exceptions_short=app.pretty_exceptions_short,
            suggest_commands=app.suggest_commands,
            rich_markup_mode=app.rich_markup_mode,
        )
    return get_command_from_info(
        CommandInfo(name=name, callback=target),
        pretty_exceptions_short=app.pretty_exceptions_short,
        rich_markup_mode=app.rich_markup_mode,
    )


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
    add_completion=False,
)


@app.callback()
def _top() -> None:
    # typer makes a group only of an app with a callback or registered commands; the
    # commands here are looked up by the group instead, so the callback does nothing.
    pass
