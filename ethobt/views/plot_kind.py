"""``run --plot``: the trajectory plot as an observer kind (:data:`PLOT`).

Its own file, so that the registry loads the kind without matplotlib: :mod:`.plots` is
imported only when a run draws.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ethobt.dsl.registry import ObserverKind
from ethobt.engine.observers import Observer
from ethobt.traces.observing import ObserverContext


@contextmanager
def _plot(context: ObserverContext, arg: str | None) -> Iterator[Observer]:
    """Record the path during the run; draw it after the summary (cf. Fig. 14 of the ASM
    paper)."""
    from ethobt.views.plots import PathRecorder, plot_trajectory

    assert arg is not None, "a kind with an ARG is opened with one"
    recorder = PathRecorder()
    yield recorder
    assert recorder.result is not None, "the run has ended"
    plot_trajectory(recorder, recorder.result, Path(arg), title=plot_title(context))
    context.report(f"trajectory plot: {Path(arg)}")


def plot_title(context: ObserverContext) -> str:
    """The task and the start the run really began at: the caller's, else the task's
    ``world.start``, else the world's default start."""
    from ethobt.dsl import registry

    settings = context.settings
    start = settings.start or settings.world_start or registry.world(settings.backend).default_start
    return f"{context.task.name}, start {start}" if start else context.task.name


def _image_name(arg: str | None) -> None:
    """A bad extension is refused before the run."""
    from ethobt.views.plots import figure_format

    if arg is not None:
        figure_format(Path(arg))


PLOT = ObserverKind(
    "plot",
    "a PNG (or any matplotlib format) of the robot's path, coloured by action pattern",
    _plot,
    arg="PATH",
    option="--plot",
    check=_image_name,
)
