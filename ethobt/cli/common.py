"""What several commands share: the consoles, loading a task, its world and trace header."""

from __future__ import annotations

import functools
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from ethobt.cli.boundary import about, fail
from ethobt.cli.choices import parse_world, world_names
from ethobt.dsl import registry
from ethobt.dsl.loading import LoadedTask, load_task

if TYPE_CHECKING:
    from rich.console import Console

    from ethobt.dsl.world import World
    from ethobt.engine.interpreter import Interpreter
    from ethobt.engine.settings import RunSettings
    from ethobt.traces.writer import TraceSource


@functools.cache
def console() -> Console:
    """The console of a command's output (built on first use: rich loads only then)."""
    from rich.console import Console

    return Console()


@functools.cache
def errors() -> Console:
    """The console of progress bars and errors, on stderr."""
    from rich.console import Console

    return Console(stderr=True)


#: ``--world``: one of the installed world backends (plug-ins included).
WORLD_HELP = "world backend: " + " | ".join(world_names())
WorldOption = Annotated[str | None, typer.Option(help=WORLD_HELP, parser=parse_world())]


def load(path: Path, backend: str | None = None) -> LoadedTask:
    """Load and check a task (against ``backend`` if given, else its own world backend)."""
    with about(path):
        return load_task(path, backend)
    raise AssertionError("unreachable")


def check_start(backend: str, start: str | None, what: str, prefix: str) -> None:
    """Refuse a start that the world backend declares no such start for."""
    kind = registry.world(backend)
    if start is not None and kind.starts and start not in kind.starts:
        where = f" for world '{kind.name}'"
        fail(f"{prefix}: {registry.unknown(what, start, kind.starts, where)}")


def make_world(loaded: LoadedTask, settings: RunSettings) -> World:
    """Build the task's world as ``settings`` say, as the API does (:func:`ethobt.make_world`)."""
    import ethobt

    with about(loaded.path):
        return ethobt.make_world(loaded.task, settings)
    raise AssertionError("unreachable")


def trace_source(loaded: LoadedTask, world: World, settings: RunSettings) -> TraceSource:
    """What the trace header records beyond the run itself (task file, world, its scene)."""
    from ethobt.traces.writer import TraceSource

    kind = registry.world(settings.backend)
    scene = None if kind.scene is None else kind.scene(world)
    params = dict(settings.params)
    return TraceSource(loaded.path, settings.backend, params, settings.world_seed, scene)


def interpreter(loaded: LoadedTask) -> Interpreter:
    from ethobt.engine.interpreter import Interpreter

    with about(loaded.path):
        return Interpreter(loaded.task, loaded.path.parent)
    raise AssertionError("unreachable")
