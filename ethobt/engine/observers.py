"""Observers of the tick loop, in the manner of BehaviorTree.CPP's loggers.

:meth:`ethobt.engine.interpreter.Interpreter.run` is the one tick loop of ethobt (runs, learning
episodes, the monitor, the benchmarks). Anything that wants to watch it (the trace writer, the
live monitor, plots) implements :class:`Observer` and is passed as ``observers=[...]``; the loop
calls ``start`` once, ``tick`` after every selection (before the action reaches the world) and
``end`` with the result. Observers only watch: they never change what the robot does.
``ethobt run`` attaches them as kinds (:class:`ethobt.dsl.registry.ObserverKind`, the
``ethobt.observers`` entry points), a plug-in's as the built-in trace writer and plot.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal, Protocol

from ethobt.dsl.registry import Action
from ethobt.dsl.world import Percepts, World

if TYPE_CHECKING:
    from ethobt.dsl.spec import Task
    from ethobt.engine.values import Evaluation

Mode = Literal["exploit", "explore"]


@dataclass(frozen=True)
class RunInfo:
    """What a run starts from: enough to replay it against a fresh run."""

    task: Task
    world: World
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


@dataclass
class Segment:
    """A stretch of ticks during which the same SBM/DBM/AP was active."""

    start: int
    end: int
    sbm: str
    dbm: str | None
    ap: str | None
    mode: Mode


#: Segments kept in ``RunResult.timeline``: a run's memory stays bounded however long it is
#: (the whole run goes to the trace, or to :class:`ethobt.views.plots.PathRecorder` for --plot).
TIMELINE_LIMIT = 1000


def _recent() -> deque[Segment]:
    return deque(maxlen=TIMELINE_LIMIT)


@dataclass
class RunResult:
    """What a run did, in bounded memory: primitives per AP, switches, the recent timeline."""

    success: bool
    reason: str  # goal | max_steps | stopped | a world terminal's reason (WorldKind.terminals)
    steps: int
    message: str = ""
    #: ended by a goal or a world's terminal percept (gymnasium's ``terminated``); a run that
    #: hit ``max_steps`` is truncated instead (reason ``max_steps``)
    terminated: bool = False
    timeline: deque[Segment] = field(default_factory=_recent)  # the last TIMELINE_LIMIT
    counts: dict[str, int] = field(default_factory=dict)  # primitives per AP ("(explore)")
    switches: int = 0  # changes of the active SBM/DBM/AP/mode
    final: dict[str, float | bool] = field(default_factory=dict)

    def primitives_per_ap(self) -> dict[str, int]:
        return dict(self.counts)
