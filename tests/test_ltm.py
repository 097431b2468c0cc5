"""The long-term memory of Fig. 6: tuples, shortest paths to the goal (Fig. 7), JSON."""

from __future__ import annotations

import json

from ethobt.learning.ltm import GOAL, LongTermMemory


def small_ltm() -> LongTermMemory:
    ltm = LongTermMemory()
    for s, a, t in [
        ("s0", "a", "s1"),
        ("s1", "a", "s1"),
        ("s1", "b", "s2"),
        ("s2", "a", GOAL),
        ("s0", "b", "s3"),
        ("s3", "a", "s2"),
        ("s1", "b", "s2"),
        ("s1", "c", "s2"),
        ("s1", "c", "s0"),
    ]:
        ltm.add(s, a, t)
    return ltm


def test_tuples_count_repeats_and_start_unreliable() -> None:
    ltm = small_ltm()
    rows = {(s, a, t): (v, n) for s, a, t, v, n in ltm.tuples()}
    assert rows[("s1", "b", "s2")] == (0.0, 2)
    assert rows[("s0", "a", "s1")] == (0.0, 1)
    assert len(rows) == 8
    assert sorted(ltm.into("s2")) == [("s1", "b", 0.0), ("s1", "c", 0.0), ("s3", "a", 0.0)]


def test_shortest_paths_from_every_state_pick_the_most_reliable_action() -> None:
    tuples = set(small_ltm().shortest_path_tuples())
    # s1 -> s2: b always led there (2/2), c only half the time (1/2)
    assert ("s1", "b", "s2") in tuples and ("s1", "c", "s2") not in tuples
    assert ("s2", "a", GOAL) in tuples and ("s3", "a", "s2") in tuples
    # s0 has two 3-step paths; exactly one of its actions is on the shortest-path tree
    assert len([t for t in tuples if t[0] == "s0"]) == 1
    assert len(tuples) == 4
    assert LongTermMemory().shortest_path_tuples() == []


def test_reinforce_and_json_round_trip() -> None:
    ltm = small_ltm()
    ltm.reinforce([("s2", "a", GOAL)], 0.2)
    ltm.reinforce([("s2", "a", GOAL)], 0.2)
    assert abs(ltm.reliability("s2", "a", GOAL) - 0.36) < 1e-12
    again = LongTermMemory.from_json(json.loads(json.dumps(ltm.to_json())))
    assert again.tuples() == ltm.tuples()
    assert again.reliability("s2", "a", GOAL) == ltm.reliability("s2", "a", GOAL)


def test_a_reliable_longer_path_beats_an_unreliable_shortcut() -> None:
    ltm = LongTermMemory()
    ltm.add("s", "push", GOAL)  # the shortcut worked once in four tries
    for _ in range(3):
        ltm.add("s", "push", "s")
    for _ in range(4):
        ltm.add("s", "turn", "m")  # expected tries: 1 + 1 = 2 < 4
        ltm.add("m", "push", GOAL)
    assert set(ltm.shortest_path_tuples()) == {("s", "turn", "m"), ("m", "push", GOAL)}
    for _ in range(3):
        ltm.add("s", "push", GOAL)  # now 4 in 7 tries: 1.75 expected tries
    assert ("s", "push", GOAL) in set(ltm.shortest_path_tuples())


def test_reliability_falls_again_once_a_tuple_leaves_the_shortest_paths() -> None:
    ltm = small_ltm()
    for _ in range(8):
        ltm.reinforce([("s2", "a", GOAL), ("s1", "b", "s2")], 0.2)
    assert ltm.reliability("s1", "b", "s2") > 0.8
    ltm.reinforce([("s2", "a", GOAL), ("s1", "c", "s2")], 0.2)
    assert abs(ltm.reliability("s1", "b", "s2") - 0.8 * (1 - 0.8**8)) < 1e-12  # v - ηv
    assert ltm.reliability("s1", "c", "s2") == 0.2
