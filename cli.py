"""The ``ethobt`` command line: parses, calls the ethobt library, prints.

Bad input is one line per error (``FILE:LINE:COL: message``) and exit status 2.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Annotated, NoReturn

import typer
from rich.console import Console
from rich.table import Table

from cli_imitate import imitate_app
from ethobt.expr.compiler import ExpressionRuntimeError
from ethobt.interpreter import Interpreter, RunResult, RunStopped
from ethobt.loading import LoadedTask, TaskValidationError, load_task
from ethobt.observers import Observer
from ethobt.patterns import PatternNotAvailable
from ethobt.render import FORMATS, render_dot, render_json, render_mermaid, render_text
from ethobt.spec import json_schema
from ethobt.trace import Trace, TraceSource, TraceWriter
from ethobt.world import World

app = typer.Typer(
    help="ethobt: motivation-based behaviour trees (SBM/DBM) with SPRL and RNNPB learning.",
    no_args_is_help=True,
    add_completion=False,
)
console = Console()
errors = Console(stderr=True)
SCHEMA_PATH = Path(__file__).resolve().parent / "schemas" / "ethobt.schema.json"


def fail(message: str, code: int = 2) -> NoReturn:
    """Print a one-line error (never a traceback) and exit."""
    errors.print(message, markup=False, highlight=False, soft_wrap=True)
    raise typer.Exit(code)


@contextmanager
def user_errors(path: Path) -> Iterator[None]:
    """Turn the library's user-facing errors into one line and exit status 2."""
    try:
        yield
    except TaskValidationError as err:
        fail(str(err))
    except (ExpressionRuntimeError, PatternNotAvailable, RunStopped, ValueError, TypeError) as err:
        fail(f"{path}: {err}")


def load(path: Path) -> LoadedTask:
    with user_errors(path):
        return load_task(path)
    raise AssertionError("unreachable")


def make_world(loaded: LoadedTask, backend: str | None, seed: int | None, **extra: object) -> World:
    """Build the task's world (ethobt itself never imports a simulator)."""
    import sims

    spec = loaded.task.world
    with user_errors(loaded.path):
        return sims.make_world(
            backend or spec.backend,
            primitives=loaded.task.primitive_table(),
            seed=spec.seed if seed is None else seed,
            start=spec.start,
            **_world_params(loaded, extra),
        )
    raise AssertionError("unreachable")


def _world_params(loaded: LoadedTask, extra: dict[str, object]) -> dict[str, object]:
    return {**loaded.task.world.params, **{k: v for k, v in extra.items() if v is not None}}


def trace_source(
    loaded: LoadedTask, the_world: World, backend: str | None, seed: int | None, extra: dict
) -> TraceSource:
    """What the trace header records beyond the run itself (task file, world, its scene)."""
    from sims.scene import describe

    spec = loaded.task.world
    return TraceSource(
        loaded.path,
        backend or spec.backend,
        _world_params(loaded, extra),
        spec.seed if seed is None else seed,
        describe(the_world),
    )


def print_summary(task_name: str, result: RunResult) -> None:
    table = Table(title=f"{task_name}: timeline", show_lines=False)
    for col in ("ticks", "SBM", "DBM", "AP", "mode"):
        table.add_column(col)
    for seg in result.timeline:
        table.add_row(
            f"{seg.start}-{seg.end - 1}", seg.sbm, seg.dbm or "-", seg.ap or "(learner)", seg.mode
        )
    console.print(table)
    per_ap = ", ".join(f"{ap} {n}" for ap, n in result.primitives_per_ap().items())
    verdict = "[bold green]success[/]" if result.success else "[bold red]failure[/]"
    console.print(
        f"{verdict}: {result.message} after {result.steps} primitives ({per_ap})", soft_wrap=True
    )


@app.command()
def run(
    task: Annotated[Path, typer.Argument(help="task YAML file")],
    world: Annotated[str | None, typer.Option(help="kinematic | bullet")] = None,
    seed: Annotated[int | None, typer.Option(help="world seed")] = None,
    start: Annotated[str | None, typer.Option(help="named start configuration")] = None,
    max_steps: Annotated[int | None, typer.Option(help="stop after this many primitives")] = None,
    trace: Annotated[Path | None, typer.Option(help="write a per-tick JSON Lines trace")] = None,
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
) -> None:
    """Run a task on a simulated world and print what the robot did."""
    loaded = load(task)
    bullet_only: dict[str, object] = {}
    if gui or snapshots is not None:
        if (world or loaded.task.world.backend) != "bullet":
            fail("--gui and --snapshots need the physics world: add --world bullet")
        bullet_only = {"gui": gui, "snapshots": snapshots, "snapshot_every": snapshot_every}
    the_world = make_world(loaded, world, seed, **bullet_only)
    interp = _interpreter(loaded)
    out: IO[str] | None = trace.open("w", encoding="utf-8") if trace else None
    source = trace_source(loaded, the_world, world, seed, bullet_only)
    try:
        with user_errors(task):
            observers: list[Observer] = [TraceWriter(out, source)] if out is not None else []
            if serve:
                from ethobt.monitor.live import serve_run

                result = serve_run(
                    interp,
                    the_world,
                    source,
                    port=port,
                    speed=speed,
                    paused=paused,
                    run=dict(seed=seed, start=start, max_steps=max_steps),
                    observers=observers,
                )
            else:
                result = interp.run(
                    the_world, seed=seed, start=start, max_steps=max_steps, observers=observers
                )
    finally:
        if out is not None:
            out.close()
        the_world.close()
    if quiet:
        verdict = "success" if result.success else "failure"
        console.print(f"{verdict}: {result.message} after {result.steps} primitives")
    else:
        print_summary(loaded.task.name, result)
    if plot is not None:
        from ethobt.plots import plot_trajectory

        plot_trajectory(result, plot, title=f"{loaded.task.name} ({start or 'default start'})")
        console.print(f"trajectory plot: {plot}")
    raise typer.Exit(0 if result.success else 1)


@app.command()
def learn(
    task: Annotated[Path, typer.Argument(help="task YAML file; learned nodes are written into it")],
    ap: Annotated[str | None, typer.Option(help="learn this action pattern (Sec. 5.4)")] = None,
    sbm: Annotated[str | None, typer.Option(help="learn this SBM's DBMs (Sec. 5.5)")] = None,
    method: Annotated[str | None, typer.Option(help="sprl | q | dyna")] = None,
    episodes: Annotated[int | None, typer.Option(min=1, help="learning episodes")] = None,
    seed: Annotated[int, typer.Option(help="seed of the learner and the world")] = 0,
    world: Annotated[str | None, typer.Option(help="kinematic | bullet")] = None,
    start: Annotated[str | None, typer.Option(help="start (default: alternate)")] = None,
    dry_run: Annotated[bool, typer.Option(help="print the diff; write nothing")] = False,
    resume: Annotated[bool, typer.Option(help="continue from the saved TASK.ltm.json")] = False,
    plot: Annotated[Path | None, typer.Option(help="learning-curve PNG path")] = None,
) -> None:
    """Learn an action pattern or a DBM sequence by SPRL (or a baseline) and write it into TASK."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from ethobt import learning
    from ethobt.plots import plot_curves
    from ethobt.yamlio.document import TaskFileError

    if (ap is None) == (sbm is None):
        fail(f"{task}: give exactly one of --ap and --sbm")
    if method is not None and method not in learning.METHODS:
        fail(f"{task}: unknown method '{method}' (known: {', '.join(learning.METHODS)})")
    loaded = load(task)
    the_world = make_world(loaded, world, seed)
    total = episodes or loaded.task.learning.episodes
    target = f"ap {ap}" if ap else f"sbm {sbm}"
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn())
    with Progress(*columns, console=errors, transient=True) as bar:
        job = bar.add_task(f"learning {target}", total=total)

        def advance(i: int, ep: learning.Episode) -> None:
            verdict = "goal" if ep.success else ep.reason
            shown = f"learning {target}: {ep.steps} steps, {verdict}"
            bar.update(job, advance=1, description=shown)

        learn_one = learning.learn_ap if ap is not None else learning.learn_sbm
        try:
            with user_errors(task):
                result = learn_one(
                    loaded,
                    the_world,
                    ap or sbm or "",
                    method=method,
                    episodes=total,
                    seed=seed,
                    start=start,
                    resume=resume,
                    on_episode=advance,
                )
        finally:
            the_world.close()
    steps = ", ".join(f"{e.steps}{'' if e.success else '×'}" for e in result.episodes)
    console.print(
        f"{target} ({result.learner.method}): steps per episode {steps}  (× = failed)",
        soft_wrap=True,
    )
    if dry_run:
        sys.stdout.write(result.diff(loaded) or "(no change)\n")
        return
    try:
        backup, ltm = learning.save(loaded, result)
    except TaskFileError as err:
        fail(str(err))
    out = plot or task.with_name(f"{task.stem}.{ap or sbm}.png")
    plot_curves({result.learner.method: result.curve}, out, title=f"{loaded.task.name}: {target}")
    wrote = f"wrote {task} (previous version in {backup})" if backup else f"{task} unchanged"
    console.print(f"{wrote}; learner state {ltm}; learning curve {out}", soft_wrap=True)


def _interpreter(loaded: LoadedTask) -> Interpreter:
    with user_errors(loaded.path):
        return Interpreter(loaded.task, loaded.path.parent)
    raise AssertionError("unreachable")


@app.command("show-tree")
def show_tree(
    task: Annotated[Path, typer.Argument(help="task YAML file")],
    format: Annotated[
        str, typer.Option("--format", help="text | json | dot | mermaid | svg | png")
    ] = "text",
    at: Annotated[
        str | None,
        typer.Option(help="percepts (JSON file or inline), a trace line, or a trace file"),
    ] = None,
    tick: Annotated[int | None, typer.Option(help="with a trace file: this tick")] = None,
    out: Annotated[Path | None, typer.Option(help="write here (svg/png) instead of stdout")] = None,
) -> None:
    """Show the SBM/DBM structure, and with --at the values and the selection."""
    from ethobt.trace import TraceFormatError, state_at

    if format not in (*FORMATS, "svg", "png"):
        fail(f"unknown format '{format}' (known: {', '.join(FORMATS)}, svg, png)")
    if format == "png" and out is None:
        fail("--format png needs --out FILE")
    loaded = load(task)
    interp = _interpreter(loaded)
    ev = None
    if at is not None:
        try:
            percepts, drives = state_at(at, tick)
        except TraceFormatError as err:
            fail(str(err))
        with user_errors(Path(at) if not at.lstrip().startswith("{") else task):
            ev = interp.evaluate(percepts, drives)
    if format in ("svg", "png"):
        from ethobt.fileio import write_atomic
        from ethobt.treeview import render_figure

        picture = render_figure(interp, ev, format)
        if out is None:
            sys.stdout.write(picture.decode("utf-8"))
        else:
            write_atomic(out, picture)
    elif format == "text":
        console.print(render_text(interp, ev))
    else:
        render = {"json": render_json, "dot": render_dot, "mermaid": render_mermaid}[format]
        sys.stdout.write(render(interp, ev) + ("\n" if format == "json" else ""))


@app.command()
def plot(
    trace: Annotated[Path, typer.Argument(help="a trace written by 'ethobt run --trace'")],
    out: Annotated[Path, typer.Option(help="directory for the PNGs")] = Path("plots"),
) -> None:
    """PNGs of a trace: V_SBM and V / V̂ over time with the switches, and the arena and path."""
    from ethobt.trace import TraceFormatError, read_trace
    from ethobt.trace_plots import plot_trace

    try:
        written = plot_trace(read_trace(trace), out)
    except TraceFormatError as err:
        fail(str(err))
    console.print("wrote " + ", ".join(map(str, written)), highlight=False, soft_wrap=True)


@app.command()
def replay(
    trace: Annotated[Path, typer.Argument(help="a trace written by 'ethobt run --trace'")],
    serve: Annotated[bool, typer.Option(help="serve the monitor page over the trace")] = True,
    port: Annotated[int, typer.Option(help="monitor port on 127.0.0.1 (0: any free)")] = 8765,
    check: Annotated[
        bool, typer.Option(help="run the task again as the header says; exit 1 if it differs")
    ] = False,
) -> None:
    """Step through a recorded trace in the browser monitor (scrubber, jumps to switches)."""
    from ethobt.trace import TraceFormatError, read_trace

    try:
        recorded = read_trace(trace)
    except TraceFormatError as err:
        fail(str(err))
    if check:
        _check_replay(trace, recorded)
    elif serve:
        from ethobt.monitor.server import MonitorError, serve_replay

        try:
            serve_replay(recorded, port=port)
        except MonitorError as err:
            fail(f"{trace}: {err}")


def _check_replay(path: Path, recorded: Trace) -> None:
    """Run the trace's task again (same file, world, parameters, seed, start) and compare."""
    from ethobt.trace_check import TraceCheckError, first_difference, rerun

    def build(loaded: LoadedTask, backend: str, seed: int | None, params: dict) -> tuple:
        the_world = make_world(loaded, backend, seed, **params)
        return the_world, trace_source(loaded, the_world, backend, seed, params)

    try:
        with user_errors(path):
            fresh = rerun(recorded, build)
    except TraceCheckError as err:
        fail(str(err), 1)
    difference = first_difference(recorded, fresh)
    if difference is not None:
        fail(f"{path}: a fresh run differs at {difference}", 1)
    console.print(
        f"{path}: a fresh run gives the same {len(recorded.ticks)} ticks", highlight=False
    )


@app.command()
def validate(tasks: Annotated[list[Path], typer.Argument(help="task YAML files")]) -> None:
    """Check task files; print 'ok' or positioned errors (exit status 2)."""
    bad = False
    for path in tasks:
        try:
            load_task(path)
        except TaskValidationError as err:
            errors.print(str(err), markup=False, highlight=False, soft_wrap=True)
            bad = True
        else:
            console.print(f"{path}: ok", highlight=False)
    raise typer.Exit(2 if bad else 0)


@app.command()
def schema(
    check: Annotated[bool, typer.Option(help="exit 1 if the committed schema is stale")] = False,
    out: Annotated[Path, typer.Option(help="where to write the JSON Schema")] = SCHEMA_PATH,
) -> None:
    """Write the JSON Schema of the DSL (generated from ethobt/spec.py)."""
    text = json.dumps(json_schema(), indent=2) + "\n"
    if check:
        current = out.read_text(encoding="utf-8") if out.exists() else ""
        if current != text:
            fail(f"{out} is stale: run 'ethobt schema' to regenerate it", code=1)
        console.print(f"{out}: up to date", highlight=False)
        return
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text, encoding="utf-8")
    console.print(f"wrote {out}", highlight=False)


app.add_typer(imitate_app, name="imitate", help="RNNPB imitation learning of arm movements.")

if __name__ == "__main__":
    app()
