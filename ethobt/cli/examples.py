"""``ethobt examples`` and ``ethobt init``: the shipped example tasks, and a new task.

The examples are the checkout's ``tasks/`` shipped as package data (``ethobt/examples`` links
to it, so there is one copy). A copied or new task points its ``yaml-language-server`` line at
the schema installed with the package, by absolute file URI, so an editor finds it from any
directory (docs/tutorial.md "Starting a task").
"""

from __future__ import annotations

import re
import sys
from importlib import resources
from pathlib import Path
from typing import Annotated

import typer

from ethobt.cli.boundary import Boundary, fail
from ethobt.cli.choices import parse_world
from ethobt.cli.common import WORLD_HELP, console
from ethobt.cli.files import SCHEMA_PATH

examples_app = typer.Typer(cls=Boundary, no_args_is_help=False, invoke_without_command=True)

#: the examples an installed ethobt ships (pyproject.toml's package data names the same)
SHIPPED = (
    "charging",
    "first_task",
    "pbig",
    "pbig_charging",
    "pbig_charging_learn",
    "pbig_charging_ros2",
    "pbig_learn",
    "pbig_ros2",
)
#: the example ``init`` starts from, and the percepts its world must have
SKELETON = "first_task"
SKELETON_PERCEPTS = {"robot.x", "robot.y", "robot.heading"}
SCHEMA_LINE = re.compile(r"^# yaml-language-server: \$schema=.*$", re.M)


def example_path(name: str) -> Path:
    """The installed file of example ``name``; an unknown name is one line with the known."""
    from ethobt.dsl.kind_table import unknown

    if name not in SHIPPED:
        fail(unknown("example", name, SHIPPED))
    return Path(str(resources.files("ethobt").joinpath("examples", f"{name}.yaml")))


def schema_line() -> str:
    return f"# yaml-language-server: $schema={SCHEMA_PATH.resolve().as_uri()}"


def _write_new(target: Path, text: str, force: bool) -> None:
    """Write a task file; refuse an existing one without ``force``, and a symlink always."""
    from ethobt.base.fileio import write_atomic

    if target.is_symlink():
        fail(f"{target}: is a symbolic link; not followed (remove it or choose another name)")
    if target.exists() and not force:
        fail(f"{target}: exists; --force overwrites it")
    write_atomic(target, text)
    console().print(f"wrote {target}", highlight=False)


@examples_app.callback()
def examples(ctx: typer.Context) -> None:
    """List the example tasks shipped with ethobt (copy one with 'ethobt examples copy')."""
    if ctx.invoked_subcommand is not None:
        return
    from ethobt.dsl.yamlio.reader import load_yaml

    for name in SHIPPED:
        data = load_yaml(example_path(name)).plain()
        about = data.get("description", "") if isinstance(data, dict) else ""
        sys.stdout.write(f"{name:<22}{about}\n")


@examples_app.command()
def copy(
    name: Annotated[str, typer.Argument(help="the example, as 'ethobt examples' lists it")],
    folder: Annotated[Path, typer.Argument(help="where to write NAME.yaml")] = Path("."),
    force: Annotated[bool, typer.Option(help="overwrite an existing NAME.yaml")] = False,
) -> None:
    """Copy an example task into FOLDER as NAME.yaml, its schema line pointing at the
    installed schema."""
    text = example_path(name).read_text(encoding="utf-8")
    _write_new(folder / f"{name}.yaml", SCHEMA_LINE.sub(schema_line(), text, count=1), force)


def init(
    name: Annotated[str, typer.Argument(help="task name; the file is NAME.yaml")],
    world: Annotated[
        str, typer.Option(help=WORLD_HELP + " (one with robot.x, robot.y)", parser=parse_world())
    ] = "kinematic",
    force: Annotated[bool, typer.Option(help="overwrite an existing NAME.yaml")] = False,
) -> None:
    """Write NAME.yaml: a commented task that validates and drives to the arena's centre."""
    from ethobt.dsl import registry

    stem = name.removesuffix(".yaml")
    task_name = Path(stem).name
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", task_name):
        fail(f"init: '{task_name}' is not a task name (letters, digits, '_'; not a digit first)")
    kind = registry.world(world)
    if not SKELETON_PERCEPTS <= {p.name for p in kind.percepts}:
        fail(f"--world {world}: the skeleton reads robot.x, robot.y, robot.heading; it has not")
    text = example_path(SKELETON).read_text(encoding="utf-8")
    body = text[text.index("ethobt: 1") :]
    body = re.sub(r"^name: .*$", f"name: {task_name}", body, count=1, flags=re.M)
    body = body.replace("{backend: kinematic,", f"{{backend: {world},", 1)
    target = Path(f"{stem}.yaml")
    header = "\n".join(
        [
            schema_line(),
            "#",
            f"# {task_name}: drive to the centre of the arena (the tutorial goes on from here).",
            f"#   ethobt validate {target}",
            f"#   ethobt run {target} --start right",
            "",
        ]
    )
    _write_new(target, header + body, force)
