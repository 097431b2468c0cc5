"""The long-term memory (LTM) of Fig. 6 of the ASM paper: tuples (s, a, s') with reliability.

States are the nodes of a networkx ``MultiDiGraph`` and every action observed from s to s' is
an edge keyed by the action's name, carrying ``v`` (v_LTM) and ``count`` (how often it was
seen). The LTM is the model of SPRL: shortest paths from every state to the goal are found in
it (Fig. 7), and tuples whose reliability exceeds the threshold become DBMs (Fig. 8). It is
saved as plain JSON (never pickle) so that learning can resume.
"""

from __future__ import annotations

from typing import Any

import networkx as nx

#: The node every successful episode ends in (the subgoal PF or the SBM goal became active).
GOAL = "GOAL"

Tuple = tuple[str, str, str]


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

        networkx gives one shortest state path per state (unweighted, ties by insertion order).
        Where several actions lead from s to the path's next state, the one that most often
        produced that transition (count(s, a, s') / count(s, a, ·)) is on the path.
        """
        if goal not in self.graph:
            return []
        steps: dict[tuple[str, str], None] = {}
        for path in nx.shortest_path(self.graph, target=goal).values():
            for s, s_next in zip(path, path[1:], strict=False):
                steps[s, s_next] = None
        return [(s, self._most_reliable_action(s, s_next), s_next) for s, s_next in steps]

    def _most_reliable_action(self, s: str, s_next: str) -> str:
        def ratio(a: str) -> float:
            total = sum(
                d["count"] for _, _, k, d in self.graph.out_edges(s, keys=True, data=True) if k == a
            )
            return float(self.graph.edges[s, s_next, a]["count"]) / float(total)

        actions = list(self.graph[s][s_next])
        return str(max(actions, key=lambda a: (ratio(a), -actions.index(a))))

    def reinforce(self, tuples: list[Tuple], eta: float) -> None:
        """Fig. 6: ``v = η(1 − v) + v`` for every tuple on a shortest path."""
        for s, a, s_next in tuples:
            edge = self.graph.edges[s, s_next, a]
            edge["v"] = eta * (1.0 - edge["v"]) + edge["v"]

    def to_json(self) -> dict[str, Any]:
        """States (their order breaks ties between equally short paths) and tuples."""
        return {"states": list(self.graph), "tuples": [list(row) for row in self.tuples()]}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> LongTermMemory:
        ltm = cls()
        ltm.graph.add_nodes_from(str(s) for s in data.get("states", []))
        for s, a, t, v, n in data.get("tuples", []):
            ltm.graph.add_edge(str(s), str(t), key=str(a), v=float(v), count=int(n))
        return ltm
