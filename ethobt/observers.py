"""Observers of the tick loop, in the manner of BehaviorTree.CPP's loggers.

:meth:`ethobt.interpreter.Interpreter.run` is the one tick loop of ethobt (runs, learning
episodes, the monitor, the benchmarks). Anything that wants to watch it (the trace writer, the
live monitor, plots) implements :class:`Observer` and is passed as ``observers=[...]``; the loop
calls ``start`` once, ``tick`` after every selection (before the action reaches the world) and
``end`` with the result. Observers only watch: they never change what the robot does.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, Protocol

from ethobt.world import Percepts

if TYPE_CHECKING:
    from ethobt.evaluation import Evaluation
    from ethobt.interpreter import RunResult
    from ethobt.patterns import Action
    from ethobt.spec import Task

Mode = Literal["exploit", "explore"]


@dataclass(frozen=True)
class RunInfo:
    """What a run starts from: enough to replay it against a fresh run."""

    task: Task
    world: object
    seed: int | None
    start: str | None
    max_steps: int


@dataclass(slots=True)
class TickRecord:
    """One tick of the loop: what was perceived, valued, selected and done (Fig. 5).

    Not frozen: a frozen dataclass is about five times slower to build (``python -m timeit``:
    4.6 µs against 0.9 µs here), which is a tenth of a small task's tick; observers only read it.
    """

    tick: int
    percepts: Percepts
    drives: Mapping[str, float]
    evaluation: Evaluation  # eqs. (1)-(5), the selection of eq. (4)
    sbm: str
    dbm: str | None
    ap: str | None  # None when a learner chose the action (explore)
    mode: Mode
    action: Action


class Observer(Protocol):
    """Watches a run; every method is called from the tick loop."""

    def start(self, info: RunInfo) -> None: ...

    def tick(self, record: TickRecord) -> None: ...

    def end(self, result: RunResult) -> None: ...


class EachTick:
    """An observer that calls one function per tick (for quick recorders and tests)."""

    def __init__(self, on_tick: Callable[[TickRecord], None]) -> None:
        self.on_tick = on_tick

    def start(self, info: RunInfo) -> None:
        pass

    def tick(self, record: TickRecord) -> None:
        self.on_tick(record)

    def end(self, result: RunResult) -> None:
        pass
