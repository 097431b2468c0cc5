"""A user's plug-in for ethobt: a one-dimensional corridor world and a ``toward`` pattern kind.

``toward: {percept: corridor.x, target: 1.5, ahead: MOVE_F, back: BACK}`` steps towards a
target value of a percept. Installed, it is found through the ``ethobt.worlds`` and
``ethobt.patterns`` entry points; nothing in ethobt names it.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from ethobt.dsl.registry import BuildContext, PatternKind, Percept, Reference, WorldKind
from ethobt.dsl.spec import Name, PatternSpec
from ethobt.dsl.world import Percepts, Primitive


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


class TowardSpec(BaseModel):
    model_config = ConfigDict(extra="forbid")
    percept: str
    target: float
    ahead: Name
    back: Name


class TowardPattern(PatternSpec):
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


def _refs(ap: TowardPattern) -> Iterator[Reference]:
    yield Reference(("toward", "ahead"), ap.toward.ahead, "primitive")
    yield Reference(("toward", "back"), ap.toward.back, "primitive")


def _expressions(ap: TowardPattern) -> Iterator[tuple[tuple[str, ...], str]]:
    yield ("toward", "percept"), ap.toward.percept


TOWARD = PatternKind(
    "toward",
    "step towards a target value of a percept (plug-in)",
    TowardPattern,
    _build,
    _refs,
    _expressions,
)
