"""Fig. 8 of the ASM paper: reliable LTM tuples become DBMs, grown from the goal backwards.

A tuple (s, a, s') whose v_LTM exceeds the threshold is inserted as the parent of the DBM whose
PF state is s' -- the goal leaf first, so the learned nodes form an in-tree rooted at the goal
(docs/dsl.md "DBM order"). A state gets at most one node: among its qualifying tuples the most
reliable wins (ties: the first seen). For action-pattern learning the result is a policy table.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ethobt.learning.ltm import GOAL, LongTermMemory


@dataclass(frozen=True)
class LearnedNode:
    """One DBM to insert: in state ``state`` run ``action``; it leads to ``next_state``."""

    state: str
    action: str
    next_state: str  # GOAL for a goal leaf
    reliability: float


def grow_in_tree(
    ltm: LongTermMemory,
    threshold: float,
    *,
    goal: str = GOAL,
    usable: Callable[[str], bool] = lambda s: True,
) -> list[LearnedNode]:
    """Fig. 8: the in-tree of tuples with v_LTM > threshold, in insertion order (goal leaf first).

    ``usable(s)`` says whether state s can be a DBM's PF at all (an empty PF pattern cannot).
    """
    placed: dict[str, LearnedNode] = {}
    frontier = [goal]
    while frontier:
        target = frontier.pop(0)
        best: dict[str, LearnedNode] = {}
        for s, a, v in ltm.into(target):
            if v <= threshold or s in placed or s in (goal, target) or not usable(s):
                continue
            if s not in best or v > best[s].reliability:
                best[s] = LearnedNode(s, a, target, v)
        for s, node in best.items():
            placed[s] = node
            frontier.append(s)
    return list(placed.values())
