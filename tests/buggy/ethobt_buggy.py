"""A plug-in world with a bug: its ``act`` raises a plain ``ValueError``.

Found through an ``ethobt.worlds`` entry point, as a user's package is
(tests/test_error_boundary.py).
"""

from __future__ import annotations

from collections.abc import Mapping

from ethobt.dsl.registry import Percept, WorldKind
from ethobt.dsl.world import Percepts, Primitive


class BuggyWorld:
    """Starts fine; its first step fails the way a bug does."""

    def __init__(
        self, primitives: Mapping[str, Primitive], seed: int = 0, start: str | None = None
    ) -> None:
        self.primitives = dict(primitives)

    def reset(self, seed: int | None = None, start: str | None = None) -> Percepts:
        return {"buggy.done": False}

    def act(self, primitive: str) -> Percepts:
        raise ValueError("a bug inside act")

    def close(self) -> None:
        pass


BUGGY = WorldKind(
    "buggy",
    "a world whose act raises ValueError (test plug-in)",
    lambda primitives, params, **kw: BuggyWorld(primitives, **kw),
    (Percept("buggy.done", "flag", "never true"),),
)
