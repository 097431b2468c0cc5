"""Fig. 8: reliable LTM tuples become DBMs, grown from the goal backwards into an in-tree."""

from __future__ import annotations

from ethobt.learning.insert import LearnedNode, grow_in_tree
from ethobt.learning.ltm import GOAL, LongTermMemory


def fig8_ltm(v3: float) -> LongTermMemory:
    ltm = LongTermMemory()
    values = {("s1", "a1", "s2"): 0.3, ("s2", "a2", "s3"): 0.5, ("s3", "a3", "s4"): v3}
    values[("s4", "a4", GOAL)] = 0.85
    values[("s2", "a5", "s4")] = 0.2
    for (s, a, t), v in values.items():
        ltm.add(s, a, t)
        ltm.graph.edges[s, t, a]["v"] = v
    return ltm


def test_fig8a_only_the_goal_tuple_is_inserted() -> None:
    assert grow_in_tree(fig8_ltm(0.6), 0.8) == [LearnedNode("s4", "a4", GOAL, 0.85)]


def test_fig8b_a_tuple_crossing_the_threshold_becomes_the_parent() -> None:
    nodes = grow_in_tree(fig8_ltm(0.82), 0.8)
    assert nodes == [LearnedNode("s4", "a4", GOAL, 0.85), LearnedNode("s3", "a3", "s4", 0.82)]


def test_one_node_per_state_the_most_reliable_and_unusable_states_skipped() -> None:
    ltm = fig8_ltm(0.82)
    for s, a, t, v in [("s3", "b3", "s4", 0.9), ("s9", "a9", "s3", 0.95), ("s3", "c", "s3", 0.99)]:
        ltm.add(s, a, t)
        ltm.graph.edges[s, t, a]["v"] = v
    nodes = grow_in_tree(ltm, 0.8, usable=lambda s: s != "s9")
    assert nodes == [LearnedNode("s4", "a4", GOAL, 0.85), LearnedNode("s3", "b3", "s4", 0.9)]
