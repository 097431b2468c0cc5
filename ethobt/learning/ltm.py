"""The long-term memory (LTM) of Fig. 6 of the ASM paper: tuples (s, a, s') with reliability.

States are the nodes of a networkx ``MultiDiGraph`` and every action observed from s to s' is
an edge keyed by the action's name, carrying ``v`` (v_LTM) and ``count`` (how often it was
seen). The LTM is the model of SPRL: shortest paths from every state to the goal are found in
it (Fig. 7), and tuples whose reliability exceeds the threshold become DBMs (Fig. 8). It is
saved as plain JSON (never pickle) so that learning can resume.
"""

from __future__ import annotations

from typing import TypedDict

import networkx as nx

#: The node every successful episode ends in (the subgoal PF or the SBM goal became active).
GOAL = "GOAL"

Tuple = tuple[str, str, str]


class LtmState(TypedDict, total=False):
    """A long-term memory as saved: states in first-seen order, rows ``[s, a, s', v, count]``."""

    states: list[str]
    tuples: list[list[str | float]]


class LongTermMemory:
    """Tuples (s, a, s') with reliability v_LTM and an observation count."""

    def __init__(self) -> None:
        self.graph: nx.MultiDiGraph = nx.MultiDiGraph()

    def add(self, s: str, a: str, s_next: str) -> None:
        """Record one observed transition (a new tuple starts with v_LTM = 0)."""
        if self.graph.has_edge(s, s_next, key=a):
            self.graph.edges[s, s_next, a]["count"] += 1
        else:
            self.graph.add_edge(s, s_next, key=a, v=0.0, count=1)

    def reliability(self, s: str, a: str, s_next: str) -> float:
        if not self.graph.has_edge(s, s_next, key=a):
            return 0.0
        return float(self.graph.edges[s, s_next, a]["v"])

    def tuples(self) -> list[tuple[str, str, str, float, int]]:
        """Every (s, a, s', v_LTM, count), by state in the order states were first seen."""
        edges = self.graph.edges(keys=True, data=True)
        return [(s, a, t, d["v"], d["count"]) for s, t, a, d in edges]

    def into(self, s_next: str) -> list[tuple[str, str, float]]:
        """(s, a, v_LTM) of every tuple that leads into ``s_next``."""
        if s_next not in self.graph:
            return []
        return [(s, a, d["v"]) for s, _, a, d in self.graph.in_edges(s_next, keys=True, data=True)]

    def shortest_path_tuples(self, goal: str = GOAL) -> list[Tuple]:
        """Fig. 7: the (s, a, s') on the shortest paths from every state to ``goal``.

        A step s -> s' costs the expected number of tries of its most reliable action,
        ``1 / P(s' | s, a)`` with ``P = count(s, a, s') / count(s, a, ·)``. Where every action
        always leads to the same state this is the paper's hop count; where an action only
        sometimes gets there (a push that may lose the box), a longer but reliable path wins
        (docs/learning.md). Ties go to insertion order.
        """
        if goal not in self.graph:
            return []
        best = self._best_actions()
        backwards = self.graph.reverse(copy=False)  # edge t -> s for every step s -> t
        paths = nx.single_source_dijkstra_path(
            backwards, goal, weight=lambda t, s, _: 1.0 / best[s, t][1]
        )
        steps: dict[tuple[str, str], None] = {}
        for path in paths.values():
            forward = path[::-1]
            for s, s_next in zip(forward, forward[1:], strict=False):
                steps[s, s_next] = None
        return [(s, best[s, s_next][0], s_next) for s, s_next in steps]

    def _best_actions(self) -> dict[tuple[str, str], tuple[str, float]]:
        """For every observed step s -> s': the action most likely to make it, and P."""
        tries: dict[tuple[str, str], int] = {}
        for s, _, a, d in self.graph.edges(keys=True, data=True):
            tries[s, a] = tries.get((s, a), 0) + d["count"]
        best: dict[tuple[str, str], tuple[str, float]] = {}
        for s, t, a, d in self.graph.edges(keys=True, data=True):
            p = d["count"] / tries[s, a]
            if (s, t) not in best or p > best[s, t][1]:
                best[s, t] = (a, p)
        return best

    def reinforce(self, tuples: list[Tuple], eta: float) -> None:
        """Fig. 6: ``v = η(1 − v) + v`` for every tuple on a shortest path.

        Every other tuple moves towards 0 by the same rule, ``v = v − η v``, so that v_LTM is
        how steadily a tuple has stayed on the shortest paths, and a tuple that was on them
        once but no longer is drops back under the Fig. 8 threshold (docs/learning.md).
        """
        on_path = set(tuples)
        for s, t, a, edge in self.graph.edges(keys=True, data=True):
            target = 1.0 if (s, a, t) in on_path else 0.0
            edge["v"] += eta * (target - edge["v"])

    def to_json(self) -> LtmState:
        """States (their order breaks ties between equally short paths) and tuples."""
        return {"states": list(self.graph), "tuples": [list(row) for row in self.tuples()]}

    @classmethod
    def from_json(cls, data: LtmState) -> LongTermMemory:
        ltm = cls()
        ltm.graph.add_nodes_from(str(s) for s in data.get("states", []))
        for s, a, t, v, n in data.get("tuples", []):
            ltm.graph.add_edge(str(s), str(t), key=str(a), v=float(v), count=int(n))
        return ltm
