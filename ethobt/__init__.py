"""ethobt: a declarative behaviour-tree DSL and interpreter for motivation-based action selection.

The Python API mirrors the CLI::

    loaded = ethobt.load_task("tasks/pbig.yaml")
    ethobt.evaluate(loaded.task, percepts)        # eqs. (1)-(5) and the selection
    ethobt.run(loaded.task, world)                # one episode on a World
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ethobt.interpreter import Evaluation, Interpreter, RunResult
from ethobt.loading import LoadedTask, TaskValidationError, load_task
from ethobt.spec import Task
from ethobt.world import Percepts, World

__all__ = [
    "Evaluation",
    "Interpreter",
    "LoadedTask",
    "RunResult",
    "Task",
    "TaskValidationError",
    "evaluate",
    "load_task",
    "run",
]
__version__ = "0.1.0"


_compiled: dict[int, tuple[Task, Interpreter]] = {}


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
