"""``ethobt run TASK --learn SBM`` / ``--learn-ap NAME``: run the task and learn while it runs
(:mod:`ethobt.learning.online`, docs/online-learning.md)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from ethobt.base.errors import EXIT_FAILED, EXIT_OK
from ethobt.base.fileio import locked
from ethobt.cli.boundary import about, fail
from ethobt.cli.common import console, errors, make_world

if TYPE_CHECKING:
    from ethobt.dsl.loading import LoadedTask
    from ethobt.engine.settings import RunSettings
    from ethobt.learning.online import OnlineRun

LearnOption = Annotated[
    str | None,
    typer.Option(
        "--learn",
        metavar="SBM",
        help="learn this SBM's DBMs while the task runs (Fig. 5); --max-steps is the budget",
    ),
]
LearnApOption = Annotated[
    str | None,
    typer.Option(
        "--learn-ap",
        metavar="NAME",
        help="learn this action pattern while the task runs; --max-steps is the budget",
    ),
]


def run_learning(
    task: Path,
    loaded: LoadedTask,
    settings: RunSettings,
    sbm: str | None,
    ap: str | None,
    others: dict[str, object],
) -> None:
    """Learn while running, then exit: 0 if the last instance the budget did not cut short
    reached its goal, else 1."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from ethobt.learning.online import Instance, learn_online

    if sbm is not None and ap is not None:
        fail(f"{task}: give one of --learn and --learn-ap")
    given = [name for name, value in others.items() if value not in (None, False, [], ())]
    if given:
        fail(f"{task}: --learn runs the task alone: drop {', '.join(given)}")
    spec = loaded.task.learning
    budget = settings.max_steps or spec.episodes * spec.max_steps
    what = f"sbm {sbm}" if sbm is not None else f"ap {ap}"
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn())
    with locked(task):  # a second learn or run --learn on this file refuses at once
        the_world = make_world(loaded, settings)
        try:
            with Progress(
                *columns, console=errors(), transient=True, disable=not errors().is_terminal
            ) as bar:
                job = bar.add_task(f"learning {what} while running", total=budget)

                def advance(done: Instance, run: OnlineRun) -> None:
                    verdict = "goal" if done.success else done.reason
                    shown = f"{what}: {done.mode} {verdict}, record {done.record}/{run.confirm}"
                    bar.update(job, completed=done.total, description=shown)

                with about(task):
                    run = learn_online(
                        loaded,
                        the_world,
                        sbm=sbm,
                        ap=ap,
                        budget=budget,
                        seed=settings.world_seed,
                        starts=None if settings.start is None else [settings.start],
                        on_instance=advance,
                    )
        finally:
            the_world.close()
    _report(task, what, run)
    whole = [i for i in run.instances if not i.cut]
    raise typer.Exit(EXIT_OK if whole and whole[-1].success else EXIT_FAILED)


def _report(task: Path, what: str, run: OnlineRun) -> None:
    instances = run.instances
    reached = sum(i.success for i in instances)
    alone = sum(i.success and i.explored == 0 for i in instances)
    head = (
        f"{what}: {len(instances)} instance{'' if len(instances) == 1 else 's'} in "
        f"{run.primitives} primitives, {reached} reached "
        f"the goal ({alone} by the learned result alone)"
    )
    if run.writes:
        at = ", ".join(f"primitive {w.total}" for w in run.writes)
        tail = f"wrote {task} at {at} (each after {run.confirm} goals in a row)"
    else:
        tail = f"nothing written: record {run.record.goals}/{run.confirm} goals in a row"
    console().print(f"{head}; {tail}; learner state beside it", soft_wrap=True)
