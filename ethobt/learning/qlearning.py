"""Baselines in the SPRL interface: one-step Q-learning and tabular Dyna-Q.

Q-learning (Watkins; Sutton & Barto eq. 6.8): ``Q(s,a) ← Q(s,a) + α[r + γ max Q(s',·) − Q(s,a)]``
with reward r = 1 on reaching the goal and 0 otherwise; goal and failure are terminal (no
successor value). Dyna-Q (Sutton & Barto §8.2): the same update, plus a model that remembers the
last (r, s', terminal) seen after each (s, a) and ``planning_steps`` simulated updates of
previously seen pairs drawn at random after every real step. Unlike SPRL, both learn from
failed episodes too (that is what the reward-driven update is for).
"""

from __future__ import annotations

from collections.abc import Sequence

from ethobt.dsl.registry import LearnerKind
from ethobt.dsl.spec import LearningSpec
from ethobt.learning.tabular import Learner, LearnerState, Outcome


class QLearning(Learner):
    method = "q"

    def step(self, s: str, a: str, s_next: str, outcome: Outcome) -> None:
        self._update(s, a, 1.0 if outcome == "goal" else 0.0, s_next, outcome is not None)

    def _update(self, s: str, a: str, reward: float, s_next: str, terminal: bool) -> None:
        target = reward + (0.0 if terminal else self.spec.gamma * self.q.max(s_next))
        q = self.q.get(s, a)
        self.q.set(s, a, q + self.spec.alpha * (target - q))


class DynaQ(QLearning):
    method = "dyna"

    def __init__(self, actions: Sequence[str], spec: LearningSpec, seed: int) -> None:
        super().__init__(actions, spec, seed)
        self.model: dict[tuple[str, str], tuple[float, str, bool]] = {}

    def step(self, s: str, a: str, s_next: str, outcome: Outcome) -> None:
        super().step(s, a, s_next, outcome)
        self.model[s, a] = (1.0 if outcome == "goal" else 0.0, s_next, outcome is not None)
        pairs = list(self.model)
        for index in self.rng.integers(len(pairs), size=self.spec.planning_steps):
            ps, pa = pairs[int(index)]
            reward, ps_next, terminal = self.model[ps, pa]
            self._update(ps, pa, reward, ps_next, terminal)

    def to_json(self) -> LearnerState:
        model: list[list[str | float | bool]] = [
            [s, a, r, t, done] for (s, a), (r, t, done) in self.model.items()
        ]
        return {**super().to_json(), "model": model}

    def load_json(self, data: LearnerState) -> None:
        super().load_json(data)
        self.model = {
            (str(s), str(a)): (float(r), str(t), bool(done))
            for s, a, r, t, done in data.get("model", [])
        }


#: The ``q`` and ``dyna`` learning methods, registered through ``ethobt.learners`` entry points.
Q = LearnerKind("q", "Q-learning", QLearning)
DYNA = LearnerKind("dyna", "Dyna-Q", DynaQ)
