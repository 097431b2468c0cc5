"""The ``ethobt`` command line: parses, calls the ethobt library, prints.

Bad input is one line per error (``FILE:LINE:COL: message``) and exit status 2.
:class:`_Boundary` is the one error boundary: every error becomes one line and an exit status
(docs/errors.md).
"""

from __future__ import annotations

import os
import signal
import sys


def _interrupted_while_starting(signum: int, frame: object) -> None:
    """Ctrl-C before a command runs (while the imports below load): no traceback."""
    os.write(2, b"interrupted\n")
    os._exit(130)


signal.signal(signal.SIGINT, _interrupted_while_starting)

import json
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from functools import partial
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, NoReturn

import typer
from rich.console import Console
from rich.table import Table
from typer.core import TyperGroup

import ethobt.sims  # registers the built-in world backends (ethobt never imports a simulator)
from ethobt.base import errors as codes
from ethobt.base.errors import EthobtError
from ethobt.base.fileio import locked, write_atomic
from ethobt.dsl import registry
from ethobt.dsl.expr.compiler import ExpressionRuntimeError
from ethobt.dsl.loading import LoadedTask, TaskValidationError, load_task
from ethobt.dsl.spec import json_schema
from ethobt.dsl.world import World
from ethobt.engine.interpreter import Interpreter, RunStopped
from ethobt.engine.observers import Observer, RunResult
from ethobt.engine.patterns import PatternNotAvailable
from ethobt.rnnpb.cli import imitate_app
from ethobt.traces.files import trace_output
from ethobt.traces.reader import Trace
from ethobt.traces.writer import TraceSource, TraceWriter
from ethobt.views.render import FORMATS, render_dot, render_json, render_mermaid, render_text

if TYPE_CHECKING:
    from ethobt.learning import Comparison, LearnRun


class _Boundary(TyperGroup):
    """The one error boundary of the command line (docs/errors.md): every command runs inside
    :meth:`invoke`, which turns every error into one line on stderr and a documented status."""

    def invoke(self, ctx: Any) -> Any:  # usage errors and typer.Exit pass through
        signal.signal(signal.SIGINT, signal.default_int_handler)
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt:
            code, line = codes.EXIT_INTERRUPTED, "interrupted"
        except EthobtError as err:
            code, line = err.exit_code, str(err)
        except MemoryError:
            code = codes.EXIT_RESOURCES
            line = "ethobt: out of memory; try smaller sizes (--steps, --hidden, --networks)"
        except RecursionError:
            code, line = codes.EXIT_RESOURCES, "ethobt: input nested too deeply (recursion limit)"
        except UnicodeError as err:
            code, line = codes.EXIT_BAD_INPUT, f"ethobt: text is not valid UTF-8: {err}"
        except OSError as err:
            code, line = codes.EXIT_OS, codes.os_error_line(err)
        _say(line)
        ctx.exit(code)


def _say(message: str) -> None:
    try:
        sys.stderr.write(" ".join(message.split("\n")) + "\n")
        sys.stderr.flush()
    except (OSError, ValueError):
        pass


app = typer.Typer(
    cls=_Boundary,
    help="ethobt: motivation-based behaviour trees (SBM/DBM) with SPRL and RNNPB learning.",
    no_args_is_help=True,
    add_completion=False,
)
#: ``--world`` help, from the registry (plug-in backends included).
WORLD_HELP = "world backend: " + " | ".join(registry.worlds())
console = Console()
errors = Console(stderr=True)
#: The schema ships inside the package (``schemas/ethobt.schema.json`` links to it in a checkout).
SCHEMA_PATH = Path(str(resources.files("ethobt").joinpath("ethobt.schema.json")))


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


def load(path: Path, backend: str | None = None) -> LoadedTask:
    """Load and check a task (against ``backend`` if given, else its own world backend)."""
    with user_errors(path):
        return load_task(path, backend)
    raise AssertionError("unreachable")


def check_start(loaded: LoadedTask, backend: str | None, start: str | None) -> None:
    """Refuse a ``--start`` that the world backend does not declare."""
    kind = registry.world(backend or loaded.task.world.backend)
    if start is not None and kind.starts and start not in kind.starts:
        where = f" for world '{kind.name}'"
        fail(f"--start: {registry.unknown('start', start, kind.starts, where)}")


def make_world(loaded: LoadedTask, backend: str | None, seed: int | None, **extra: object) -> World:
    """Build the task's world (ethobt itself never imports a simulator). ``world.params`` go
    through the backend's declared model (checked by load), so ``lag: 2`` arrives as an int."""
    spec = loaded.task.world
    with user_errors(loaded.path):
        return ethobt.sims.make_world(
            backend or spec.backend,
            primitives=loaded.task.primitive_table(),
            seed=spec.seed if seed is None else seed,
            start=spec.start,
            **_world_params(loaded, backend, extra),
        )
    raise AssertionError("unreachable")


def _world_params(
    loaded: LoadedTask, backend: str | None, extra: dict[str, object]
) -> dict[str, object]:
    """The task's ``world.params`` as the backend declares them (``lag: 2`` an int), and
    the command line's on top."""
    spec = loaded.task.world
    declared = registry.world(backend or spec.backend).params.model_validate(spec.params)
    given = declared.model_dump(exclude_unset=True)
    return {**given, **{k: v for k, v in extra.items() if v is not None}}


def trace_source(
    loaded: LoadedTask,
    the_world: World,
    backend: str | None,
    seed: int | None,
    extra: dict[str, object],
) -> TraceSource:
    """What the trace header records beyond the run itself (task file, world, its scene)."""
    from ethobt.sims.scene import describe

    spec = loaded.task.world
    return TraceSource(
        loaded.path,
        backend or spec.backend,
        _world_params(loaded, backend, extra),
        spec.seed if seed is None else seed,
        describe(the_world),
    )


def print_summary(task_name: str, result: RunResult) -> None:
    shown, total = len(result.timeline), result.switches + 1
    title = f"{task_name}: timeline" + (f" (last {shown} of {total})" if total > shown else "")
    table = Table(title=title, show_lines=False)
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
    world: Annotated[str | None, typer.Option(help=WORLD_HELP)] = None,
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
) -> None:
    """Run a task on a simulated world and print what the robot did."""
    loaded = load(task, world)
    check_start(loaded, world, start)
    bullet_only: dict[str, object] = {}
    if gui or snapshots is not None:
        if (world or loaded.task.world.backend) != "bullet":
            fail("--gui and --snapshots need the physics world: add --world bullet")
        bullet_only = {"gui": gui, "snapshots": snapshots, "snapshot_every": snapshot_every}
    if snapshot_every < 1:
        fail(f"--snapshot-every must be at least 1, got {snapshot_every}")
    recorder = None
    if plot is not None:
        from ethobt.views.plots import PathRecorder, figure_format

        figure_format(plot)  # a bad extension is refused before the run
        recorder = PathRecorder()
    the_world = make_world(loaded, world, seed, **bullet_only)
    interp = _interpreter(loaded)
    source = trace_source(loaded, the_world, world, seed, bullet_only)
    try:
        with user_errors(task), ExitStack() as stack:
            observers: list[Observer] = [recorder] if recorder is not None else []
            if trace is not None:
                part = None if trace_part_mb is None else int(trace_part_mb * 1e6)
                opened = stack.enter_context(trace_output(trace, part, trace_keep))
                observers.append(TraceWriter(opened, source))
            if serve:
                from ethobt.monitor.session import serve_run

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
        the_world.close()
    if quiet:
        verdict = "success" if result.success else "failure"
        console.print(f"{verdict}: {result.message} after {result.steps} primitives")
    else:
        print_summary(loaded.task.name, result)
    if plot is not None:
        from ethobt.views.plots import plot_trajectory

        assert recorder is not None
        title = f"{loaded.task.name} ({start or 'default start'})"
        plot_trajectory(recorder, result, plot, title=title)
        console.print(f"trajectory plot: {plot}")
    raise typer.Exit(0 if result.success else 1)


@app.command()
def learn(
    ctx: typer.Context,
    task: Annotated[Path, typer.Argument(help="task YAML file; learned nodes are written into it")],
    ap: Annotated[str | None, typer.Option(help="learn this action pattern (Sec. 5.4)")] = None,
    sbm: Annotated[str | None, typer.Option(help="learn this SBM's DBMs (Sec. 5.5)")] = None,
    method: Annotated[str | None, typer.Option(help="sprl | q | dyna")] = None,
    episodes: Annotated[
        int | None,
        typer.Option(min=1, help="budget of episodes (default: the task's learning.episodes)"),
    ] = None,
    seed: Annotated[int, typer.Option(help="seed of the learner and the world")] = 0,
    world: Annotated[str | None, typer.Option(help=WORLD_HELP)] = None,
    start: Annotated[
        str | None, typer.Option(help="learn and check from this start only (default: all)")
    ] = None,
    compete: Annotated[
        bool, typer.Option(help="--sbm: the other SBMs compete during episodes (Sec. 5.5)")
    ] = False,
    force: Annotated[
        bool, typer.Option(help="write even if the learned task does worse than the file")
    ] = False,
    dry_run: Annotated[bool, typer.Option(help="print the diff; write nothing")] = False,
    resume: Annotated[bool, typer.Option(help="continue from the saved TASK.ltm.json")] = False,
    plot: Annotated[Path | None, typer.Option(help="save a learning-curve PNG here")] = None,
) -> None:
    """Learn an action pattern or a DBM sequence by SPRL (or a baseline) and write it into TASK.

    Learning stops once the learned behaviour, run greedily, reaches its goal from every start
    for every check seed, or when the budget is spent. Before writing, the whole task (every
    SBM competing) is run from every start, as read and as it would be written; a file is never
    replaced by one that does worse unless --force is given.
    """
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from ethobt import learning
    from ethobt.base.errors import TaskFileError
    from ethobt.views.plots import figure_format, plot_curves

    if (ap is None) == (sbm is None):
        fail(f"{task}: give exactly one of --ap and --sbm")
    if compete and ap is not None:
        fail(f"{task}: --compete is for --sbm (an AP is always learned inside the whole task)")
    if method is not None and method not in learning.METHODS:
        fail(f"{task}: unknown method '{method}' (known: {', '.join(learning.METHODS)})")
    if not dry_run:  # a second learn on this file refuses now, not after its episodes
        ctx.with_resource(locked(task))
    if plot is not None:
        figure_format(plot)  # a bad extension is refused before learning
    loaded = load(task, world)
    the_world = make_world(loaded, world, seed)
    budget = episodes or loaded.task.learning.episodes
    target = f"ap {ap}" if ap else f"sbm {sbm}"
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn())
    try:
        with Progress(*columns, console=errors, transient=True) as bar:
            job = bar.add_task(f"learning {target}", total=budget)

            def advance(i: int, ep: learning.Episode) -> None:
                verdict = "goal" if ep.success else ep.reason
                shown = f"learning {target}: {ep.steps} steps, {verdict}"
                bar.update(job, advance=1, description=shown)

            learn_one = (
                partial(learning.learn_ap, loaded, the_world, ap)
                if ap is not None
                else partial(learning.learn_sbm, loaded, the_world, sbm or "", compete=compete)
            )
            with user_errors(task):
                result = learn_one(
                    method=method,
                    episodes=budget,
                    seed=seed,
                    start=start,
                    resume=resume,
                    on_episode=advance,
                )
        _print_learning(target, result, budget)
        if not result.edits:
            for line in result.why_not:
                console.print(f"  {line}", soft_wrap=True)
            console.print(f"{task}: nothing to write. {_LEARN_HINT}", soft_wrap=True)
            raise typer.Exit(1)
        with user_errors(task):
            comparison = learning.compare(loaded, result, the_world)
    finally:
        the_world.close()
    _print_comparison(comparison)
    if comparison.worse and not force:
        console.print(
            f"{task}: not written: the learned task reaches its goal in "
            f"{comparison.after.successes}/{comparison.after.runs} runs, the file as it is in "
            f"{comparison.before.successes}/{comparison.before.runs}. {_LEARN_HINT} "
            "(--force writes it anyway)",
            soft_wrap=True,
        )
        raise typer.Exit(1)
    if dry_run:
        sys.stdout.write(result.diff(loaded) or "(no change)\n")
        return
    try:
        backup, ltm = learning.save(loaded, result)
    except TaskFileError as err:
        fail(str(err))
    wrote = f"wrote {task} (previous version in {backup})" if backup else f"{task} unchanged"
    console.print(f"{wrote}; learner state {ltm}", soft_wrap=True)
    if plot is not None:
        plot_curves(
            {result.learner.method: result.curve}, plot, title=f"{loaded.task.name}: {target}"
        )
        console.print(f"learning curve {plot}", soft_wrap=True)


_LEARN_HINT = "Try a larger --episodes budget, another --seed, or --resume to go on learning."


def _print_learning(target: str, result: LearnRun, budget: int) -> None:
    runs = result.episodes
    reached = sum(e.success for e in runs)
    head = f"{target} ({result.learner.method}): {len(runs)} episodes, {reached} reached the goal"
    if result.verified:
        rule = f"stopping rule met: every start reaches the goal ({result.check})"
    elif result.check is not None:
        rule = f"budget of {budget} spent; best check: {result.check}"
    else:
        rule = f"budget of {budget} spent; nothing learned reached the goal"
    console.print(f"{head}; {rule}", soft_wrap=True)


def _print_comparison(comparison: Comparison) -> None:
    table = Table(title="whole task, every SBM competing: runs reaching the goal")
    for column in ("start", "file as read", "learned"):
        table.add_column(column)
    for before, after in zip(comparison.before.scores, comparison.after.scores, strict=True):
        table.add_row(
            before.start, f"{before.successes}/{before.runs}", f"{after.successes}/{after.runs}"
        )
    console.print(table)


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
    from ethobt.traces.reader import state_at
    from ethobt.traces.records import TraceFormatError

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
        from ethobt.base.fileio import write_atomic
        from ethobt.views.treeview import render_figure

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
    from ethobt.traces.reader import read_trace
    from ethobt.traces.records import TraceFormatError
    from ethobt.views.trace_plots import plot_trace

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
    from ethobt.traces.reader import read_trace
    from ethobt.traces.records import TraceFormatError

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
    from ethobt.traces.check import TraceCheckError, first_difference, rerun

    def build(
        loaded: LoadedTask, backend: str, seed: int | None, params: dict[str, object]
    ) -> tuple[World, TraceSource]:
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
def validate(
    tasks: Annotated[list[Path], typer.Argument(help="task YAML files")],
    world: Annotated[
        str | None, typer.Option(help=f"check against this {WORLD_HELP} (default: the file's)")
    ] = None,
) -> None:
    """Check task files, and each against its world; print 'ok' or positioned errors (exit 2)."""
    bad = False
    for path in tasks:
        try:
            load_task(path, world)
        except TaskValidationError as err:
            errors.print(str(err), markup=False, highlight=False, soft_wrap=True)
            bad = True
        except registry.RegistryError as err:
            errors.print(f"{path}: {err}", markup=False, highlight=False, soft_wrap=True)
            bad = True
        else:
            console.print(f"{path}: ok", highlight=False)
    raise typer.Exit(2 if bad else 0)


@app.command()
def schema(
    check: Annotated[bool, typer.Option(help="exit 1 if the committed schema is stale")] = False,
    out: Annotated[Path, typer.Option(help="where to write the JSON Schema")] = SCHEMA_PATH,
) -> None:
    """Write the JSON Schema of the DSL (generated from ethobt/dsl/spec.py)."""
    text = json.dumps(json_schema(), indent=2) + "\n"
    _write_or_check(out, text, check, "schema")


@app.command()
def reference(
    check: Annotated[bool, typer.Option(help="exit 1 if the committed reference is stale")] = False,
    out: Annotated[Path, typer.Option(help="where to write it")] = Path("docs/dsl-reference.md"),
) -> None:
    """Write the DSL reference (fields, percepts, starts, functions) from the code."""
    from ethobt.dsl.docgen import reference as generate

    text = generate()
    _write_or_check(out, text, check, "reference")


def _write_or_check(out: Path, text: str, check: bool, command: str) -> None:
    """Write a generated file, or (``check``) exit 1 if the committed one differs."""
    if check:
        current = out.read_text(encoding="utf-8") if out.exists() else ""
        if current != text:
            fail(f"{out} is stale: run 'ethobt {command}' to regenerate it", code=1)
        console.print(f"{out}: up to date", highlight=False)
        return
    write_atomic(out, text)
    console.print(f"wrote {out}", highlight=False)


app.add_typer(imitate_app, name="imitate", help="RNNPB imitation learning of arm movements.")


if __name__ == "__main__":
    app()
