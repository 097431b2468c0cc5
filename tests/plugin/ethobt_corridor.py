"""A user's plug-in for ethobt: a one-dimensional corridor world, a ``toward`` pattern kind
and a ``ticks`` observer kind (``run --observe ticks=FILE`` writes how many ticks ran).

``toward: {percept: corridor.x, target: 1.5, ahead: MOVE_F, back: BACK}`` steps towards a
target value of a percept. Installed, it is found through the ``ethobt.worlds``,
``ethobt.patterns`` and ``ethobt.observers`` entry points; nothing in ethobt names it. Each
kind is one declaration (:data:`TOWARD`, :data:`TICKS`) and one entry-point line
(``pyproject.toml``).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field

from ethobt.dsl.ports import EXPRESSION
from ethobt.dsl.registry import BuildContext, ObserverKind, PatternKind, Percept, WorldKind
from ethobt.dsl.spec import PatternSpec, PrimitiveName, Strict
from ethobt.dsl.world import Percepts, Primitive
from ethobt.engine.observers import RunInfo, RunResult, TickRecord
from ethobt.traces.observing import ObserverContext


class CorridorWorld:
    """A robot on a line: each primitive moves it by its ``forward`` millimetres."""

    def __init__(
        self,
        primitives: Mapping[str, Primitive],
        seed: int = 0,
        start: str | None = None,
        length: float = 2.0,
    ) -> None:
        self.primitives = dict(primitives)
        self.length = length
        self.start = start or "near"
        self.reset(seed, start)

    def reset(self, seed: int | None = None, start: str | None = None) -> Percepts:
        self.x = {"near": 0.0, "middle": 1.0}[start or self.start]
        return self._percepts()

    def act(self, primitive: str) -> Percepts:
        self.x = min(self.length, max(0.0, self.x + self.primitives[primitive].forward / 1000))
        return self._percepts()

    def _percepts(self) -> Percepts:
        return {"corridor.x": self.x, "at_end": self.x >= self.length - 1e-9}

    def close(self) -> None:
        pass


class CorridorParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    length: float = Field(2.0, gt=0.0, description="corridor length, m")


CORRIDOR = WorldKind(
    "corridor",
    "a robot on a line (plug-in)",
    lambda primitives, params, **kw: CorridorWorld(primitives, **dict(params), **kw),
    (
        Percept("corridor.x", "m", "position along the corridor"),
        Percept("at_end", "flag", "the far end is reached"),
    ),
    {"near": "at 0 m", "middle": "at 1 m"},
    "near",
    CorridorParams,
)


class TowardSpec(Strict):
    """Where to go: a percept, its target value, and the primitive for each way."""

    percept: Annotated[str, EXPRESSION] = Field(description="the percept that is steered")
    target: float = Field(description="the value to reach")
    ahead: PrimitiveName = Field(description="primitive while the percept is below the target")
    back: PrimitiveName = Field(description="primitive once it is not")


class TowardPattern(PatternSpec):
    """``toward``: step towards a target value of a percept."""

    toward: TowardSpec


class TowardAP:
    def __init__(self, name: str, spec: TowardSpec, reduces: Mapping[str, float]) -> None:
        self.name, self.spec, self.reduces = name, spec, reduces

    def reset(self) -> None:
        pass

    def step(self, percepts: Percepts) -> Any:
        below = float(percepts[self.spec.percept]) < self.spec.target
        return self.spec.ahead if below else self.spec.back


def _build(name: str, ap: TowardPattern, ctx: BuildContext) -> TowardAP:
    return TowardAP(name, ap.toward, dict(ap.reduces))


#: One declaration: the model's ports give the references, expressions, schema and reference.
TOWARD = PatternKind(
    "toward",
    "step towards a target value of a percept (plug-in)",
    TowardPattern,
    _build,
    examples={TowardPattern: "walk: {toward: {percept: x, target: 9, ahead: MOVE_F, back: BACK}}"},
    notes={"TowardPattern.toward": "the percept, its target and the two primitives"},
)


class TickCounter:
    """An observer that counts the ticks of a run."""

    def __init__(self) -> None:
        self.ticks = 0

    def start(self, info: RunInfo) -> None:
        self.ticks = 0

    def tick(self, record: TickRecord) -> None:
        self.ticks += 1

    def end(self, result: RunResult) -> None:
        pass


@contextmanager
def _count_ticks(context: ObserverContext, arg: str | None) -> Iterator[TickCounter]:
    counter = TickCounter()
    yield counter
    assert arg is not None
    Path(arg).write_text(f"{context.task.name}: {counter.ticks} ticks\n")
    context.report(f"ticks counted: {arg}")


#: One declaration: ``run --help``, the reference and ``run --observe ticks=FILE`` read it.
TICKS = ObserverKind(
    "ticks", "count the ticks of a run into a file (plug-in)", _count_ticks, arg="FILE"
)
