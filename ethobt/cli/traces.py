"""``ethobt plot`` and ``ethobt replay``: what a trace written by ``ethobt run --trace`` shows."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from ethobt.base.errors import EXIT_FAILED
from ethobt.cli.boundary import about, fail, refuse_unused
from ethobt.cli.common import console, make_world, trace_source

if TYPE_CHECKING:
    from ethobt.dsl.loading import LoadedTask
    from ethobt.dsl.world import World
    from ethobt.traces.reader import Trace
    from ethobt.traces.writer import TraceSource


def plot(
    trace: Annotated[Path, typer.Argument(help="a trace written by 'ethobt run --trace'")],
    out: Annotated[Path, typer.Option(help="directory for the PNGs")] = Path("plots"),
) -> None:
    """PNGs of a trace: V_SBM and V / V̂ over time with the switches, and the arena and path."""
    from ethobt.traces.reader import read_trace
    from ethobt.views.trace_plots import plot_trace

    written = plot_trace(read_trace(trace), out)
    console().print("wrote " + ", ".join(map(str, written)), highlight=False, soft_wrap=True)


def replay(
    ctx: typer.Context,
    trace: Annotated[Path, typer.Argument(help="a trace written by 'ethobt run --trace'")],
    serve: Annotated[bool, typer.Option(help="serve the monitor page over the trace")] = True,
    port: Annotated[int, typer.Option(help="monitor port on 127.0.0.1 (0: any free)")] = 8765,
    check: Annotated[
        bool, typer.Option(help="run the task again as the header says; exit 1 if it differs")
    ] = False,
    task: Annotated[
        Path | None,
        typer.Option(help="with --check: the task file (else the header's, if its sha256 fits)"),
    ] = None,
) -> None:
    """Step through a recorded trace in the browser monitor (scrubber, jumps to switches), or
    with --check run it again and compare (then nothing is served)."""
    from ethobt.traces.reader import read_trace

    if check:
        refuse_unused(ctx, {"port": "is the monitor's: --check serves nothing"})
    else:
        refuse_unused(ctx, {"task": "needs --check"})
    recorded = read_trace(trace)  # a bad trace is named first, whatever the mode
    if not serve and not check:
        fail("replay --no-serve does nothing without --check: give --check, or serve the monitor")
    if check:
        _check_replay(trace, recorded, task)
    else:
        from ethobt.monitor.server import serve_replay

        with about(trace):
            serve_replay(recorded, port=port)


def _check_replay(path: Path, recorded: Trace, task: Path | None) -> None:
    """Run the trace's task again (same file, world, parameters, seed, start) and compare."""
    from ethobt.engine.settings import RunSettings
    from ethobt.traces.check import TraceCheckError, first_difference, rerun

    def build(
        loaded: LoadedTask, backend: str, seed: int | None, params: dict[str, object]
    ) -> tuple[World, TraceSource]:
        settings = RunSettings.resolve(
            loaded.task, backend=backend, seed=seed, params=params, validated=loaded.world_params
        )
        the_world = make_world(loaded, settings)
        return the_world, trace_source(loaded, the_world, settings)

    with about(path):
        try:
            fresh = rerun(recorded, build, task)
        except TraceCheckError as err:  # the trace cannot be checked: a failed check
            fail(str(err), EXIT_FAILED)
    difference = first_difference(recorded, fresh)
    if difference is not None:
        fail(f"{path}: a fresh run differs at {difference}", EXIT_FAILED)
    console().print(
        f"{path}: a fresh run gives the same {len(recorded.ticks)} ticks", highlight=False
    )
