"""Shortest-path-based reinforcement learning, Fig. 6 of the ASM paper.

Per step: ``Q(s, a) ← Q(s, a) + α[γ max_a' Q(s', a') − Q(s, a)]`` (Fig. 6 has no reward
term, and neither has this). The transition into the goal has no successor value and is not
TD-updated; a transition into failure (out of the arena) is updated towards 0. Each episode's
transitions are kept aside and, only if the episode reached the goal, added to the LTM (failed
episodes are excluded from the model, Sec. 5.4); then the shortest paths from all LTM states to
the goal are found (Fig. 7) and every (s, a) on them gets ``Q = η(1 − Q) + Q`` and
``v_LTM = η(1 − v_LTM) + v_LTM``. Pure: no I/O.
"""

from __future__ import annotations

from collections.abc import Sequence

from ethobt.dsl.registry import LearnerKind
from ethobt.dsl.spec import LearningSpec
from ethobt.learning.ltm import GOAL, LongTermMemory, Tuple
from ethobt.learning.tabular import Learner, LearnerState, Outcome


class Sprl(Learner):
    """The SPRL process of Fig. 6 over string states and actions."""

    method = "sprl"

    def __init__(self, actions: Sequence[str], spec: LearningSpec, seed: int) -> None:
        super().__init__(actions, spec, seed)
        self.ltm = LongTermMemory()
        self._episode: list[Tuple] = []

    def step(self, s: str, a: str, s_next: str, outcome: Outcome) -> None:
        """One TD update without reward; the tuple waits for the episode's verdict."""
        if outcome != "goal":
            successor = 0.0 if outcome == "fail" else self.q.max(s_next)
            q = self.q.get(s, a)
            self.q.set(s, a, q + self.spec.alpha * (self.spec.gamma * successor - q))
        self._episode.append((s, a, GOAL if outcome == "goal" else s_next))

    def end_episode(self, success: bool) -> None:
        super().end_episode(success)
        transitions, self._episode = self._episode, []
        if not success:
            return
        for s, a, s_next in transitions:
            self.ltm.add(s, a, s_next)
        self.reinforce_shortest_paths()

    def reinforce_shortest_paths(self) -> list[Tuple]:
        """Fig. 6, on reaching the goal: raise Q and v_LTM of every (s, a) on a shortest path."""
        eta = self.spec.eta
        tuples = self.ltm.shortest_path_tuples(GOAL)
        for s, a, _ in tuples:
            q = self.q.get(s, a)
            self.q.set(s, a, eta * (1.0 - q) + q)
        self.ltm.reinforce(tuples, eta)
        return tuples

    def to_json(self) -> LearnerState:
        return {**super().to_json(), "ltm": self.ltm.to_json()}

    def load_json(self, data: LearnerState) -> None:
        super().load_json(data)
        self.ltm = LongTermMemory.from_json(data.get("ltm", {}))


#: The ``sprl`` learning method, registered through the ``ethobt.learners`` entry point.
SPRL = LearnerKind("sprl", "Fig. 6", Sprl)
