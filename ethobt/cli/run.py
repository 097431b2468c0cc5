"""``ethobt run``: one episode of a task on a simulated world, and what the robot did."""

from __future__ import annotations

from contextlib import ExitStack
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from ethobt.base.errors import EXIT_FAILED, EXIT_OK, EthobtError
from ethobt.cli import observers
from ethobt.cli.boundary import about, fail, refuse_unused
from ethobt.cli.choices import observer_names, parse_observer
from ethobt.cli.common import (
    WorldOption,
    check_start,
    console,
    interpreter,
    load,
    make_world,
    trace_source,
)
from ethobt.cli.run_learn import LearnApOption, LearnOption, run_learning

if TYPE_CHECKING:
    from ethobt.dsl.loading import LoadedTask
    from ethobt.dsl.world import World
    from ethobt.engine.observers import RunResult
    from ethobt.engine.settings import RunSettings

#: ``--observe``: one of the installed observer kinds (plug-ins included), repeatable.
OBSERVE_HELP = "attach an observer, NAME[=ARG]; NAME: " + " | ".join(observer_names())


def run(
    ctx: typer.Context,
    task: Annotated[Path, typer.Argument(help="task YAML file")],
    world: WorldOption = None,
    seed: Annotated[int | None, typer.Option(min=0, help="world seed")] = None,
    start: Annotated[str | None, typer.Option(help="named start configuration")] = None,
    max_steps: Annotated[
        int | None, typer.Option(min=1, help="stop after this many primitives")
    ] = None,
    trace: Annotated[
        Path | None, typer.Option(help="write a per-tick JSON Lines trace (*.gz: compressed)")
    ] = None,
    trace_part_mb: Annotated[
        float | None, typer.Option(min=0.001, help="rotate the trace: parts of this many MB")
    ] = None,
    trace_keep: Annotated[
        int | None, typer.Option(min=1, help="with --trace-part-mb: keep the newest N parts")
    ] = None,
    plot: Annotated[Path | None, typer.Option(help="save a trajectory PNG")] = None,
    gui: Annotated[bool, typer.Option(help="open the pybullet window (bullet world)")] = False,
    snapshots: Annotated[
        Path | None, typer.Option(help="save arena and camera PNGs here (bullet world)")
    ] = None,
    snapshot_every: Annotated[int, typer.Option(help="ticks between snapshots")] = 10,
    quiet: Annotated[bool, typer.Option(help="print only the verdict line")] = False,
    serve: Annotated[bool, typer.Option(help="watch the run in a browser (live monitor)")] = False,
    port: Annotated[int, typer.Option(help="monitor port on 127.0.0.1 (0: any free)")] = 8765,
    speed: Annotated[float, typer.Option(help="monitor: ticks per second (0: no limit)")] = 20.0,
    paused: Annotated[bool, typer.Option(help="monitor: start paused")] = False,
    exit_when_done: Annotated[
        bool,
        typer.Option(
            "--exit-when-done",
            help="monitor: end with the run (verdict, exit status), not at Ctrl-C",
        ),
    ] = False,
    observe: Annotated[
        list[str] | None,
        typer.Option(help=OBSERVE_HELP, metavar="NAME[=ARG]", parser=parse_observer()),
    ] = None,
    agents: Annotated[
        int | None, typer.Option(min=1, help="run N agents at once, world seeds seed..seed+N-1")
    ] = None,
    json_file: Annotated[
        Path | None, typer.Option("--json", help="with --agents: one JSON record per agent")
    ] = None,
    learn: LearnOption = None,
    learn_ap: LearnApOption = None,
) -> None:
    """Run a task on a simulated world and print what the robot did."""
    from ethobt.engine.settings import RunSettings, ServeOptions, TraceOptions, check_speed

    check_speed(speed, "--speed")  # a bad speed is named as such, with --serve or without
    refuse_unused(ctx, _needs(serve, trace, snapshots))
    loaded = load(task, world)
    backend = world or loaded.task.world.backend
    check_start(backend, start, "start", "--start")
    bullet_only: dict[str, object] = {}
    if gui or snapshots is not None:
        if backend != "bullet":
            fail("--gui and --snapshots need the physics world: add --world bullet")
        bullet_only = {"gui": gui, "snapshots": snapshots, "snapshot_every": snapshot_every}
    if snapshot_every < 1:
        fail(f"--snapshot-every must be at least 1, got {snapshot_every}")
    chosen = observers.chosen({"--trace": trace, "--plot": plot}, observe or ())
    settings = RunSettings.resolve(
        loaded.task,
        backend=world,
        seed=seed,
        start=start,
        max_steps=max_steps,
        params=bullet_only,
        validated=loaded.world_params,
        trace=None if trace is None else TraceOptions(trace, _bytes(trace_part_mb), trace_keep),
        serve=ServeOptions(port, speed, paused, exit_when_done) if serve else None,
    )
    if learn is not None or learn_ap is not None:  # learning while it runs, docs/online-learning.md
        others: dict[str, object] = {"--agents": agents, "--json": json_file, "--gui": gui}
        others.update({"--trace": trace, "--plot": plot, "--observe": observe, "--serve": serve})
        run_learning(task, loaded, settings, learn, learn_ap, {**others, "--snapshots": snapshots})
    if agents is not None or json_file is not None:
        _many(loaded, settings, agents, json_file, bool(chosen or serve or bullet_only))
    the_world = make_world(loaded, settings)
    with ExitStack() as stack:  # the observers finish their output (file, plot) at its end
        try:
            with about(task):
                result = _run(loaded, the_world, settings, stack, chosen)
        finally:
            the_world.close()
        if quiet:
            verdict = "success" if result.success else "failure"
            console().print(f"{verdict}: {result.message} after {result.steps} primitives")
        else:
            print_summary(loaded.task.name, result)
    failure = getattr(the_world, "failure", None)  # a robot that went silent (docs/ros2.md)
    if isinstance(failure, EthobtError):  # reported once its trace is finished
        raise failure
    raise typer.Exit(EXIT_OK if result.success else EXIT_FAILED)


def _many(
    loaded: LoadedTask, settings: RunSettings, agents: int | None, out: Path | None, extra: bool
) -> None:
    """``--agents N``: the batch of :mod:`ethobt.cli.agents` instead of one episode."""
    if agents is None:
        fail("--json needs --agents N")
    if extra:
        fail("--agents runs the batch alone: drop --trace, --plot, --observe, --serve, --gui")
    from ethobt.cli.agents import run_agents

    raise typer.Exit(EXIT_OK if run_agents(loaded, settings, agents, out) else EXIT_FAILED)


def _needs(serve: bool, trace: Path | None, snapshots: Path | None) -> dict[str, str]:
    """The options that apply only with another one, and which that is (none when given)."""
    needs = {}
    if not serve:
        needs.update(dict.fromkeys(("port", "speed", "paused", "exit_when_done"), "needs --serve"))
    if trace is None:
        needs.update(dict.fromkeys(("trace_part_mb", "trace_keep"), "needs --trace FILE"))
    if snapshots is None:
        needs["snapshot_every"] = "needs --snapshots DIR"
    return needs


def _bytes(megabytes: float | None) -> int | None:
    return None if megabytes is None else int(megabytes * 1e6)


def _run(
    loaded: LoadedTask,
    the_world: World,
    settings: RunSettings,
    stack: ExitStack,
    chosen: observers.Chosen,
) -> RunResult:
    """The episode with the chosen observers, serving the monitor if the settings ask; else
    what the API runs (:func:`ethobt.run`)."""
    import ethobt
    from ethobt.traces.observing import ObserverContext

    source = trace_source(loaded, the_world, settings)
    context = ObserverContext(loaded.task, settings, source, console().print)
    watching = observers.opened(stack, chosen, context)
    if settings.serve is not None:
        from ethobt.monitor.session import serve_run

        return serve_run(interpreter(loaded), the_world, source, settings, watching)
    return ethobt.run(loaded, the_world, settings=settings, observers=watching)


def print_summary(task_name: str, result: RunResult) -> None:
    """The run's timeline (its last segments) and the verdict line."""
    shown, total = len(result.timeline), result.switches + 1
    title = f"{task_name}: timeline" + (f" (last {shown} of {total})" if total > shown else "")
    from rich.table import Table

    table = Table(title=title, show_lines=False)
    for col in ("ticks", "SBM", "DBM", "AP", "mode"):
        table.add_column(col)
    for seg in result.timeline:
        table.add_row(
            f"{seg.start}-{seg.end - 1}", seg.sbm, seg.dbm or "-", seg.ap or "(learner)", seg.mode
        )
    console().print(table)
    per_ap = ", ".join(f"{ap} {n}" for ap, n in result.primitives_per_ap().items())
    verdict = "[bold green]success[/]" if result.success else "[bold red]failure[/]"
    console().print(
        f"{verdict}: {result.message} after {result.steps} primitives ({per_ap})", soft_wrap=True
    )
