"""SPRL (Fig. 6) on a small hand-made graph world, and the Q-learning / Dyna-Q baselines."""

from __future__ import annotations

import pytest

from ethobt.dsl.spec import LearningSpec
from ethobt.learning.ltm import GOAL
from ethobt.learning.qlearning import DynaQ, QLearning
from ethobt.learning.sprl import Sprl
from ethobt.learning.tabular import Outcome

ALPHA, GAMMA, ETA = 0.8, 0.8, 0.2
SPEC = LearningSpec(alpha=ALPHA, gamma=GAMMA, eta=ETA, planning_steps=5)
# A graph world: s0 -a-> s1, s1 -a-> s1 (a detour), s1 -b-> s2, s2 -a-> goal.
EPISODE = [("s0", "a", "s1"), ("s1", "a", "s1"), ("s1", "b", "s2"), ("s2", "a", GOAL)]


def play(learner: Sprl | QLearning, path: list[tuple[str, str, str]], success: bool) -> None:
    for i, (s, a, t) in enumerate(path):
        last = i == len(path) - 1
        outcome: Outcome = ("goal" if success else "fail") if last else None
        learner.step(s, a, t, outcome)
    learner.end_episode(success)


def test_first_success_raises_q_and_reliability_on_the_shortest_path_only() -> None:
    sprl = Sprl(["a", "b"], SPEC, seed=0)
    play(sprl, EPISODE, True)
    boosted = ETA * (1 - 0.0) + 0.0  # Q = η(1 − Q) + Q from Q = 0 (TD without reward left 0)
    for s, a, t in [("s0", "a", "s1"), ("s1", "b", "s2"), ("s2", "a", GOAL)]:
        assert sprl.q.get(s, a) == pytest.approx(boosted)
        assert sprl.ltm.reliability(s, a, t) == pytest.approx(boosted)
    assert sprl.q.get("s1", "a") == 0.0  # the detour is not on a shortest path
    assert sprl.ltm.reliability("s1", "a", "s1") == 0.0


def test_second_success_combines_td_update_and_shortest_path_boost() -> None:
    sprl = Sprl(["a", "b"], SPEC, seed=0)
    play(sprl, EPISODE, True)
    play(sprl, EPISODE, True)
    q1 = ETA
    # TD, no reward: Q(s0,a) += α[γ max Q(s1,·) − Q(s0,a)], then the boost
    q_s0 = q1 + ALPHA * (GAMMA * q1 - q1)
    q_s0 = ETA * (1 - q_s0) + q_s0
    # the detour (s1,a) first moves towards γ max Q(s1,·) = γ·0.2, but is never boosted
    q_detour = 0.0 + ALPHA * (GAMMA * q1 - 0.0)
    # (s1,b) is TD-updated after the detour changed Q(s1,a): max Q(s2,·) = 0.2
    q_s1 = q1 + ALPHA * (GAMMA * q1 - q1)
    q_s1 = ETA * (1 - q_s1) + q_s1
    q_s2 = ETA * (1 - q1) + q1  # the step into the goal has no successor value: boost only
    assert sprl.q.get("s0", "a") == pytest.approx(q_s0)
    assert sprl.q.get("s1", "a") == pytest.approx(q_detour)
    assert sprl.q.get("s1", "b") == pytest.approx(q_s1)
    assert sprl.q.get("s2", "a") == pytest.approx(q_s2)
    v = ETA * (1 - ETA) + ETA
    assert sprl.ltm.reliability("s2", "a", GOAL) == pytest.approx(v) == pytest.approx(0.36)
    assert sprl.q.greedy() == {"s0": "a", "s1": "b", "s2": "a"}


def test_failed_episode_leaves_the_model_untouched() -> None:
    sprl = Sprl(["a", "b"], SPEC, seed=0)
    play(sprl, EPISODE, True)
    before = sprl.ltm.tuples()
    play(sprl, [("s0", "b", "s3"), ("s3", "a", "out")], False)
    assert sprl.ltm.tuples() == before
    assert ("s0", "b", "s3") not in {(s, a, t) for s, a, t, _, _ in sprl.ltm.tuples()}
    assert sprl.episodes == 2


def test_q_learning_rewards_the_goal_and_dyna_plans_from_its_model() -> None:
    q = QLearning(["a", "b"], SPEC, seed=0)
    play(q, EPISODE, True)
    assert q.q.get("s2", "a") == pytest.approx(ALPHA * 1.0)
    assert q.q.get("s0", "a") == 0.0  # one real episode propagates the reward one step
    dyna = DynaQ(["a", "b"], SPEC, seed=0)
    play(dyna, EPISODE, True)
    play(dyna, EPISODE, True)
    assert dyna.model["s2", "a"] == (1.0, GOAL, True)
    assert dyna.q.get("s0", "a") > 0.0  # planning carried the reward back to the start
    assert dyna.q.get("s0", "a") > q.q.get("s0", "a")


def test_learner_state_resumes_from_json() -> None:
    sprl = Sprl(["a", "b"], SPEC, seed=3)
    play(sprl, EPISODE, True)
    again = Sprl(["a", "b"], SPEC, seed=3)
    again.load_json(sprl.to_json())
    assert again.q.values == sprl.q.values and again.ltm.tuples() == sprl.ltm.tuples()
    assert again.episodes == 1
    with pytest.raises(ValueError, match="other actions"):
        Sprl(["a"], SPEC, seed=3).load_json(sprl.to_json())
