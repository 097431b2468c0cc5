"""The ``repeat`` action-pattern kind: a cyclic sequence of primitives."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from pydantic import Field

from ethobt.dsl.registry import Action, BuildContext, PatternKind
from ethobt.dsl.spec import PatternSpec, PrimitiveName
from ethobt.dsl.world import Percepts


class RepeatPattern(PatternSpec):
    """``repeat``: the primitives in turn, from the first again when the pattern restarts."""

    repeat: list[PrimitiveName] = Field(min_length=1, description="cyclic sequence of primitives")


@dataclass
class RepeatAP:
    name: str
    sequence: tuple[str, ...]
    reduces: Mapping[str, float] = field(default_factory=dict)
    _next: int = 0

    def reset(self) -> None:
        self._next = 0

    def step(self, percepts: Percepts) -> Action:
        prim = self.sequence[self._next]
        self._next = (self._next + 1) % len(self.sequence)
        return prim


def _build(name: str, ap: RepeatPattern, ctx: BuildContext) -> RepeatAP:
    return RepeatAP(name, tuple(ap.repeat), dict(ap.reduces))


REPEAT = PatternKind(
    "repeat",
    "a cyclic sequence of primitives",
    RepeatPattern,
    _build,
    examples={RepeatPattern: "search: {repeat: [TURN_L]}"},
)
