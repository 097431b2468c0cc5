"""ethobt: a declarative behaviour-tree DSL and interpreter for motivation-based action selection.

The Python API mirrors the CLI::

    ethobt.validate("tasks/pbig.yaml")            # [] or the positioned errors of `validate`
    loaded = ethobt.load_task("tasks/pbig.yaml")
    ev = ethobt.evaluate(loaded.task, percepts)   # eqs. (1)-(5) and the selection
    ev.sbms["pbig"].dbms["push"].value, ev.selected.dbm
    ethobt.run(loaded.task, world)                # one episode on a World
    print(ethobt.render(loaded, "mermaid"))       # show-tree
    ethobt.learn("tasks/pbig_learn.yaml", world, ap="move_to_box")   # and write it back
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ethobt.base.errors import TaskFileError
from ethobt.base.version import __version__
from ethobt.dsl.loading import LoadedTask, TaskValidationError, load_task
from ethobt.dsl.spec import Task
from ethobt.dsl.world import Percepts, World
from ethobt.engine.interpreter import Interpreter
from ethobt.engine.observers import RunResult
from ethobt.engine.values import Evaluation
from ethobt.views.render import FORMATS, render_dot, render_json, render_mermaid, render_text

__all__ = [
    "__version__",
    "Evaluation",
    "Interpreter",
    "LoadedTask",
    "RunResult",
    "Task",
    "TaskFileError",
    "TaskValidationError",
    "evaluate",
    "learn",
    "load_task",
    "render",
    "run",
    "validate",
]


_compiled: dict[int, tuple[Task, Interpreter]] = {}


def validate(path: str | Path, backend: str | None = None) -> list[TaskFileError]:
    """What ``ethobt validate`` reports for one file: no errors (ok) or the positioned ones.

    ``backend`` checks the task against another world backend than its own; a backend that
    is not registered raises :class:`ethobt.dsl.registry.RegistryError`.
    """
    try:
        load_task(path, backend)
    except TaskValidationError as err:
        return list(err.errors)
    return []


def evaluate(task: Task, percepts: Percepts, drives: dict[str, float] | None = None) -> Evaluation:
    """Values of eqs. (1)-(5) for one set of percepts, and the selected SBM and DBM.

    The compiled interpreter of the last few tasks is kept, so that calling this per tick
    costs what :meth:`Interpreter.evaluate` costs.
    """
    hit = _compiled.get(id(task))
    if hit is None or hit[0] is not task:
        if len(_compiled) >= 8:
            _compiled.pop(next(iter(_compiled)))
        hit = _compiled[id(task)] = (task, Interpreter(task))
    return hit[1].evaluate(percepts, drives)


def run(task: Task, world: World, base_dir: Path | None = None, **options: Any) -> RunResult:
    """Run one episode of ``task`` on ``world`` (see :meth:`Interpreter.run` for options)."""
    return Interpreter(task, base_dir).run(world, **options)


def render(
    task: Task | LoadedTask, format: str = "text", percepts: Mapping[str, float] | None = None
) -> str:
    """What ``ethobt show-tree`` prints: ``text``, ``json``, ``dot`` or ``mermaid``, with the
    values of eqs. (1)-(5) and the selection when ``percepts`` are given."""
    from rich.console import Console

    if format not in FORMATS:
        raise ValueError(f"unknown format '{format}' (known: {', '.join(FORMATS)})")
    if isinstance(task, LoadedTask):
        interp = Interpreter(task.task, task.path.parent)
    else:
        interp = Interpreter(task)
    ev = None if percepts is None else interp.evaluate(percepts)
    if format != "text":
        draw = {"json": render_json, "dot": render_dot, "mermaid": render_mermaid}
        return draw[format](interp, ev)
    out = io.StringIO()
    Console(file=out, width=100, color_system=None).print(render_text(interp, ev))
    return out.getvalue()


def learn(
    path: str | Path,
    world: World,
    *,
    ap: str | None = None,
    sbm: str | None = None,
    write: bool = True,
    force: bool = False,
    **options: Any,
) -> Any:
    """What ``ethobt learn`` does: learn action pattern ``ap`` (Sec. 5.4) or the DBMs of
    ``sbm`` (Sec. 5.5) on ``world`` up to the stopping rule and, with ``write``, write them
    into the task file, unless the whole task would then do worse than the file (``force``
    writes anyway; ``run.written`` says which happened).

    ``options`` are those of :func:`ethobt.learning.learn_ap` / ``learn_sbm`` (method,
    episodes, seed, start, resume, compete). Returns the learning run (episodes, the check,
    curve, learner).
    """
    from ethobt import learning

    if (ap is None) == (sbm is None):
        raise ValueError("give exactly one of ap and sbm")
    loaded = load_task(path)
    if ap is not None:
        result = learning.learn_ap(loaded, world, ap, **options)
    else:
        result = learning.learn_sbm(loaded, world, sbm or "", **options)
    if write and result.edits and (force or not learning.compare(loaded, result, world).worse):
        learning.save(loaded, result)
        result.written = True
    return result
