"""A learned AP's subgoal hand-over: the goal only if the task does not hand back (issue 23)."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

from ethobt.learning.episodes import PolicyTrial
from ethobt.learning.ltm import GOAL


class Recorder:
    """A learner that always picks ``A`` and records what it is taught."""

    def __init__(self) -> None:
        self.steps: list[tuple[str, str, str, str | None]] = []
        self.ended: list[bool] = []

    def act(self, s: str) -> str:
        return "A"

    def step(self, s: str, a: str, s_next: str, outcome: str | None) -> None:
        self.steps.append((s, a, s_next, outcome))

    def end_episode(self, success: bool) -> None:
        self.ended.append(success)


class ByName:
    def encode(self, percepts: Any) -> str:
        return str(percepts["state"])


def trial() -> tuple[PolicyTrial, Recorder]:
    learner = Recorder()
    made = PolicyTrial("turn", learner, ByName(), subgoal=[0])  # type: ignore[arg-type]
    made.start(None)  # type: ignore[arg-type]
    return made, learner


def handed_to_push(made: PolicyTrial, subgoal: bool) -> None:
    evaluation = SimpleNamespace(signal=lambda i: 1.0 if subgoal else 0.0)
    made.tick(SimpleNamespace(ap="push", evaluation=evaluation, percepts={"state": "s9"}))


def test_a_hand_over_at_the_subgoal_that_holds_ends_in_the_goal() -> None:
    made, learner = trial()
    made.step({"state": "s1"})
    handed_to_push(made, subgoal=True)
    assert learner.steps == []  # held back until the episode shows whether it holds
    made.end(SimpleNamespace(success=True, terminated=False))  # type: ignore[arg-type]
    assert learner.steps == [("s1", "A", GOAL, "goal")] and learner.ended == [True]


def test_a_hand_over_that_comes_back_ends_where_the_ap_is_handed_back() -> None:
    made, learner = trial()
    made.step({"state": "s1"})
    handed_to_push(made, subgoal=True)  # lined up at the edge; the push loses it at once
    made.step({"state": "s2"})
    assert learner.steps == [("s1", "A", "s2", None)]  # not the goal
    handed_to_push(made, subgoal=True)
    made.end(SimpleNamespace(success=True, terminated=False))  # type: ignore[arg-type]
    assert learner.steps[-1] == ("s2", "A", GOAL, "goal")


def test_a_hand_over_without_the_subgoal_ends_in_the_state_at_that_tick() -> None:
    made, learner = trial()
    made.step({"state": "s1"})
    handed_to_push(made, subgoal=False)
    assert learner.steps == [("s1", "A", "s9", None)]
