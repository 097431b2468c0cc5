"""``ethobt learn``: learn an action pattern (Sec. 5.4) or a DBM sequence (Sec. 5.5) and
write it into the task file only if the whole task then does better."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from ethobt.base.errors import EXIT_FAILED, EXIT_NOT_WRITTEN
from ethobt.base.fileio import locked
from ethobt.cli.boundary import about, fail
from ethobt.cli.choices import parse_method
from ethobt.cli.common import WorldOption, check_start, console, errors, load
from ethobt.dsl import registry

if TYPE_CHECKING:
    from ethobt.learning import Comparison, LearnRun


def learn(
    ctx: typer.Context,
    task: Annotated[Path, typer.Argument(help="task YAML file; learned nodes are written into it")],
    ap: Annotated[str | None, typer.Option(help="learn this action pattern (Sec. 5.4)")] = None,
    sbm: Annotated[
        list[str] | None,
        typer.Option(help="learn this SBM's DBMs (Sec. 5.5); repeat it to learn several at once"),
    ] = None,
    method: Annotated[
        str | None,
        typer.Option(
            help="the learner: " + " | ".join(registry.learner_names()), parser=parse_method()
        ),
    ] = None,
    episodes: Annotated[
        int | None,
        typer.Option(min=1, help="budget of episodes (default: the task's learning.episodes)"),
    ] = None,
    seed: Annotated[int, typer.Option(help="seed of the learner and the world")] = 0,
    world: WorldOption = None,
    start: Annotated[
        str | None, typer.Option(help="learn and check from this start only (default: all)")
    ] = None,
    compete: Annotated[
        bool, typer.Option(help="--sbm: the other SBMs compete during episodes (Sec. 5.5)")
    ] = False,
    force: Annotated[
        bool, typer.Option(help="write even if the learned task does no better than the file")
    ] = False,
    dry_run: Annotated[bool, typer.Option(help="print the diff; write nothing")] = False,
    resume: Annotated[bool, typer.Option(help="continue from the saved TASK.ltm.json")] = False,
    plot: Annotated[Path | None, typer.Option(help="save a learning-curve PNG here")] = None,
) -> None:
    """Learn an action pattern or a DBM sequence by SPRL (or a baseline) and write it into TASK.

    Learning stops once the learned behaviour, run greedily, reaches its goal from every start
    for every check seed, or when the budget is spent. Before writing, the whole task (every
    SBM competing) is run from every start, as read and as it would be written; the file is
    replaced only if the learned task reaches its goal in more of these runs, or in all of
    them, unless --force is given (otherwise exit 1, nothing written).
    """
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    import ethobt
    from ethobt import learning
    from ethobt.views.plots import figure_format, plot_curves

    if (ap is None) == (not sbm):
        fail(f"{task}: give exactly one of --ap and --sbm")
    if compete and ap is not None:
        fail(f"{task}: --compete is for --sbm (an AP is always learned inside the whole task)")
    if not dry_run:  # a second learn on this file refuses now, not after its episodes
        ctx.with_resource(locked(task))
    if plot is not None:
        figure_format(plot)  # a bad extension is refused before learning
    loaded = load(task, world)
    check_start(world or loaded.task.world.backend, start, "start configuration", str(task))
    with about(task):
        the_world = ethobt.learning_world(loaded, world, seed=seed, start=start)
    budget = episodes or loaded.task.learning.episodes
    sbms = list(dict.fromkeys(sbm or []))
    target = f"ap {ap}" if ap else f"sbm {'+'.join(sbms)}"
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn())
    try:
        with Progress(
            *columns, console=errors(), transient=True, disable=not errors().is_terminal
        ) as bar:
            job = bar.add_task(f"learning {target}", total=budget)

            def advance(i: int, ep: learning.Episode) -> None:
                verdict = "goal" if ep.success else ep.reason
                shown = f"learning {target}: {ep.steps} steps, {verdict}"
                bar.update(job, advance=1, description=shown)

            with about(task):
                result = ethobt.learn(
                    loaded,
                    the_world,
                    ap=ap,
                    sbm=sbms,
                    seed=seed,
                    start=start,
                    write=False,
                    method=method,
                    episodes=budget,
                    resume=resume,
                    on_episode=advance,
                    compete=compete,
                )
        _print_learning(target, result, budget)
        if not result.edits:
            for line in result.why_not:
                console().print(f"  {line}", soft_wrap=True)
            console().print(f"{task}: nothing to write. {_LEARN_HINT}", soft_wrap=True)
            raise typer.Exit(EXIT_FAILED)
        with about(task):
            comparison = learning.compare(loaded, result, the_world)
    finally:
        the_world.close()
    _print_comparison(comparison)
    if not comparison.helps and not force:
        console().print(
            f"{task}: not written: the learned task reaches its goal in "
            f"{comparison.after.successes}/{comparison.after.runs} runs, the file as it is in "
            f"{comparison.before.successes}/{comparison.before.runs}; it is written only if "
            f"it reaches the goal in more runs or in all. {_LEARN_HINT} "
            "(--force writes it anyway)",
            soft_wrap=True,
        )
        raise typer.Exit(EXIT_NOT_WRITTEN)
    if dry_run:
        sys.stdout.write(result.diff(loaded) or "(no change)\n")
        return
    backup, ltm = learning.save(loaded, result)
    wrote = f"wrote {task} (previous version in {backup})" if backup else f"{task} unchanged"
    console().print(f"{wrote}; learner state {ltm}", soft_wrap=True)
    if plot is not None:
        plot_curves(
            {result.learner.method: result.curve}, plot, title=f"{loaded.task.name}: {target}"
        )
        console().print(f"learning curve {plot}", soft_wrap=True)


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
    console().print(f"{head}; {rule}", soft_wrap=True)


def _print_comparison(comparison: Comparison) -> None:
    from rich.table import Table

    table = Table(title="whole task, every SBM competing: runs reaching the goal")
    for column in ("start", "file as read", "learned"):
        table.add_column(column)
    for before, after in zip(comparison.before.scores, comparison.after.scores, strict=True):
        table.add_row(
            before.start, f"{before.successes}/{before.runs}", f"{after.successes}/{after.runs}"
        )
    console().print(table)
