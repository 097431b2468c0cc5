"""Greedy checks of learned behaviour: does it reach its goal from every start, for every seed?

Used twice by ``ethobt learn``: as the stopping rule (the learned AP or DBM sequence, run
greedily with no learner, reaches its goal or subgoal from every start of the world over
several world seeds) and before writing back (the whole task with every SBM competing, the
file as read against the file as it would be written).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from ethobt.base.errors import InvalidInput
from ethobt.dsl import registry
from ethobt.dsl.registry import ActionPattern
from ethobt.dsl.spec import Task
from ethobt.dsl.world import World
from ethobt.engine.interpreter import Interpreter
from ethobt.learning.batch_lane import Request
from ethobt.learning.batched import run_many

#: World seeds of the checks: apart from the seeds of learning episodes (``seed * 1000 + k``).
CHECK_SEED_BASE = 1_000_000


def check_seeds(count: int) -> list[int]:
    return [CHECK_SEED_BASE + k for k in range(count)]


def world_starts(task: Task) -> list[str]:
    """Every named start the task's world backend declares, in its order (learning episodes
    take them in turn; checks run from each)."""
    kind = registry.world(task.world.backend)
    if not kind.starts:
        raise InvalidInput(f"world backend '{kind.name}' declares no named starts: give --start")
    return list(kind.starts)


@dataclass(frozen=True)
class StartScore:
    """Greedy runs from one start: how many reached the goal, and their primitives."""

    start: str
    steps: tuple[int, ...]
    successes: int

    @property
    def runs(self) -> int:
        return len(self.steps)

    def __str__(self) -> str:
        return f"{self.start} {self.successes}/{self.runs}"


@dataclass(frozen=True)
class Verification:
    scores: tuple[StartScore, ...]

    @property
    def successes(self) -> int:
        return sum(s.successes for s in self.scores)

    @property
    def runs(self) -> int:
        return sum(s.runs for s in self.scores)

    @property
    def rate(self) -> float:
        return self.successes / self.runs if self.runs else 0.0

    @property
    def complete(self) -> bool:
        """Every run from every start reached the goal."""
        return self.runs > 0 and self.successes == self.runs

    def key(self) -> tuple[int, float]:
        """Order of merit: more successes, then fewer primitives."""
        steps = [n for s in self.scores for n in s.steps]
        return self.successes, -sum(steps) / max(1, len(steps))

    def failing_starts(self) -> list[str]:
        return [s.start for s in self.scores if s.successes < s.runs]

    def __str__(self) -> str:
        return ", ".join(map(str, self.scores))


def verify(
    interp: Interpreter,
    world: World,
    starts: Sequence[str],
    seeds: Sequence[int],
    *,
    max_steps: int | None = None,
    patterns: Mapping[str, ActionPattern] | None = None,
    until: Sequence[str] | None = None,
) -> Verification:
    """Run ``interp``'s task greedily (no learner) from every start with every seed; the
    runs are one batch where ``world`` is :func:`~ethobt.learning.batched.batchable`."""
    runs = [
        Request(interp, world, seed, start, max_steps, patterns=patterns, until=until)
        for start in starts
        for seed in seeds
    ]
    results = iter(run_many(runs))
    scores = []
    for start in starts:
        mine = [next(results) for _ in seeds]
        steps = tuple(r.steps for r in mine)
        scores.append(StartScore(start, steps, sum(r.success for r in mine)))
    return Verification(tuple(scores))
