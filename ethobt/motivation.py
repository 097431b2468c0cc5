"""Eqs. (1)-(5) of the ASM paper: DBM and SBM values and selection, as pure functions.

The DBMs of one SBM form an in-tree rooted at the goal (DESIGN.md "DBM order"):
each node has at most one child, the next node towards the goal. A
:class:`DbmGraph` stores that tree as flat arrays in topological order, so one
tick is two linear passes over the nodes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass


def step(x: float) -> float:
    """Eq. (3): STEP(x) = 1 for x > 0, else 0."""
    return 1.0 if x > 0.0 else 0.0


@dataclass(frozen=True)
class DbmGraph:
    """The DBM in-tree of one SBM.

    ``child[i]`` is the index of node i's child or -1 for a goal leaf; ``order``
    lists every node with parents before children; ``depth[i]`` is the number of
    links from i to its goal leaf (0 for the leaf).
    """

    child: tuple[int, ...]
    order: tuple[int, ...]
    depth: tuple[int, ...]

    @classmethod
    def from_children(cls, children: Sequence[int | None]) -> DbmGraph:
        """Build the graph from each node's child index (``None`` = goal leaf); must be acyclic."""
        n = len(children)
        child = tuple(-1 if c is None else c for c in children)
        depth = [-1] * n
        for i in range(n):
            path = []
            node = i
            while node != -1 and depth[node] < 0:
                path.append(node)
                node = child[node]
                if len(path) > n:
                    raise ValueError("DBM 'next' links contain a cycle")
            d = -1 if node == -1 else depth[node]
            for j in reversed(path):
                d += 1
                depth[j] = d
        # Deeper nodes come first: a parent is always one link further from the goal.
        order = tuple(sorted(range(n), key=lambda i: (-depth[i], i)))
        return cls(child=child, order=order, depth=tuple(depth))

    def __len__(self) -> int:
        return len(self.child)


def dbm_values(
    graph: DbmGraph, pf: Sequence[float], releaser: Sequence[float]
) -> tuple[list[float], list[float]]:
    """Eqs. (1)-(2) for every DBM of one SBM, in O(nodes).

    With ``in_i = max(V̂_p for p in P(i))`` (0 without parents) and D(i) the nodes
    strictly downstream of i on its path to the goal:

    - eq. (1): ``V_i = (in_i + V_PF_i) * STEP(V_PF_i)``
    - eq. (2): ``V̂_i = (in_i + V_PF_i) * STEP(sum of V_R_k for k in D(i))``

    Returns ``(V, V̂)`` indexed like the graph's nodes.
    """
    child, order = graph.child, graph.order
    n = len(child)
    downstream = [0.0] * n  # sum of releaser values strictly below each node
    for i in reversed(order):
        c = child[i]
        if c >= 0:
            downstream[i] = releaser[c] + downstream[c]
    incoming = [0.0] * n
    value = [0.0] * n
    passed = [0.0] * n
    for i in order:
        p = pf[i]
        acc = incoming[i] + p
        if p > 0.0:
            value[i] = acc
        if downstream[i] > 0.0:
            passed[i] = acc
            c = child[i]
            if c >= 0 and acc > incoming[c]:
                incoming[c] = acc
    return value, passed


def select_dbm(graph: DbmGraph, value: Sequence[float]) -> int | None:
    """Eq. (4): index of the largest-valued DBM, or ``None`` when no DBM has V > 0.

    Ties go to the node nearer the goal, then to declaration order.
    """
    best: int | None = None
    for i, v in enumerate(value):
        if v <= 0.0:
            continue
        if best is None or v > value[best]:
            best = i
        elif v == value[best] and graph.depth[i] < graph.depth[best]:
            best = i
    return best


def sbm_value(
    drives: Sequence[float], pfs: Sequence[float], effect_gain: float, dbm_value: Sequence[float]
) -> float:
    """Eq. (5): ``V_SBM = sum V_IS + sum V_PF + effect_DBM``.

    ``effect_DBM = effect_gain * max_i V_DBM_i`` (our choice; the paper only says
    it measures how easily the goal can be reached, see docs/choices.md).
    """
    effect = effect_gain * max(dbm_value, default=0.0)
    return sum(drives) + sum(pfs) + effect


def select_sbm(values: Sequence[float]) -> int:
    """The SBM with the largest value; ties go to declaration order."""
    best = 0
    for i, v in enumerate(values):
        if v > values[best]:
            best = i
    return best
