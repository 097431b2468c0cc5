"""What SPRL and the Q-learning baselines share: a Q table, the exploration rule, the interface.

Every learner sees the same episodes: ``act(s)`` picks an action, ``step(s, a, s', outcome)``
learns from one transition (``outcome`` is ``"goal"``, ``"fail"`` or ``None`` while the episode
goes on) and ``end_episode(success)`` closes it. States and actions are strings, so the state
of a learner is plain JSON.
"""

from __future__ import annotations

import bisect
import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Literal, TypedDict

import numpy as np

from ethobt.base.errors import InvalidInput
from ethobt.dsl import registry
from ethobt.dsl.spec import ExplorationSpec, LearningSpec
from ethobt.learning.ltm import LtmState

Outcome = Literal["goal", "fail"] | None

_SUM = np.add.reduce  # numpy's own summation order, as ``weights.sum()``


class _TableState(TypedDict):
    method: str
    episodes: int
    actions: list[str]
    q: dict[str, dict[str, float]]


class LearnerState(_TableState, total=False):
    """A learner's saved state (one entry of ``learners`` in ``TASK.ltm.json``): the Q table
    every method saves, and what one method adds."""

    #: Dyna-Q's model: rows ``[s, a, reward, s', terminal]``
    model: list[list[str | float | bool]]
    #: SPRL's long-term memory (Sec. 5.4)
    ltm: LtmState


class QTable:
    """Q(s, a) with 0 for pairs never updated."""

    def __init__(self, actions: Sequence[str]) -> None:
        self.actions = tuple(actions)
        self.values: dict[str, dict[str, float]] = {}

    def get(self, s: str, a: str) -> float:
        return self.values.get(s, {}).get(a, 0.0)

    def set(self, s: str, a: str, q: float) -> None:
        self.values.setdefault(s, {})[a] = q

    def row(self, s: str) -> list[float]:
        known = self.values.get(s, {})
        return [known.get(a, 0.0) for a in self.actions]

    def max(self, s: str) -> float:
        return max(self.row(s))

    def greedy(self) -> dict[str, str]:
        """argmax_a Q(s, a) for every state with a positive value (ties: action order)."""
        out = {}
        for s in sorted(self.values):
            row = self.row(s)
            best = max(row)
            if best > 0.0:
                out[s] = self.actions[row.index(best)]
        return out


def choose(row: Sequence[float], spec: ExplorationSpec, rng: np.random.Generator) -> int:
    """Index of the action to try: softmax ``p ∝ exp(Q / T)`` or ε-greedy (ties at random).

    The softmax draw is ``rng.choice(len(row), p=weights / weights.sum())`` without its
    checks of ``p`` (a quarter of the time): the same steps as numpy's ``choice`` (the sum by
    numpy, ``cdf = p.cumsum(); cdf /= cdf[-1]``, one ``rng.random()``, ``searchsorted(u,
    side="right")``), so the same index and the same generator state
    (tests/test_batched_experiments.py pins it against ``rng.choice``).
    """
    if spec.kind == "softmax":
        top = max(row)
        weights = [math.exp((q - top) / spec.temperature) for q in row]
        total = float(_SUM(weights))
        cdf, acc = [], 0.0
        for w in weights:  # numpy's cumsum adds in order
            acc += w / total
            cdf.append(acc)
        return bisect.bisect_right([c / acc for c in cdf], rng.random())
    if rng.random() < spec.epsilon:
        return int(rng.integers(len(row)))
    best = max(row)
    ties = [i for i, q in enumerate(row) if q == best]
    return int(ties[rng.integers(len(ties))])


class Learner(ABC):
    """Base of SPRL, Q-learning and Dyna-Q: a Q table, its settings and a seeded generator."""

    method = ""

    def __init__(self, actions: Sequence[str], spec: LearningSpec, seed: int) -> None:
        self.spec = spec
        self.q = QTable(actions)
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        self.episodes = 0

    @property
    def actions(self) -> tuple[str, ...]:
        return self.q.actions

    def act(self, s: str) -> str:
        return self.q.actions[choose(self.q.row(s), self.spec.exploration, self.rng)]

    @abstractmethod
    def step(self, s: str, a: str, s_next: str, outcome: Outcome) -> None:
        """Learn from one transition."""

    def end_episode(self, success: bool) -> None:
        self.episodes += 1

    def to_json(self) -> LearnerState:
        return {
            "method": self.method,
            "episodes": self.episodes,
            "actions": list(self.actions),
            "q": self.q.values,
        }

    def load_json(self, data: LearnerState) -> None:
        """Continue from a saved state (``--resume``); the actions must be the same."""
        if list(data.get("actions", [])) != list(self.actions):
            raise InvalidInput("the saved learner has other actions; start without --resume")
        self.episodes = int(data.get("episodes", 0))
        self.rng = np.random.default_rng([self.seed, self.episodes])
        self.q.values = {
            str(s): {str(a): float(q) for a, q in row.items()} for s, row in data["q"].items()
        }


def make_learner(method: str, actions: Sequence[str], spec: LearningSpec, seed: int) -> Learner:
    """A fresh learner of the registered learning method ``method`` (``ethobt.learners``)."""
    if method not in registry.learner_names():
        raise InvalidInput(registry.unknown("method", method, registry.learner_names()))
    made = registry.learner(method).make(actions, spec, seed)
    if not isinstance(made, Learner):
        raise registry.RegistryError(f"learning method '{method}' made {made!r}, not a Learner")
    return made
