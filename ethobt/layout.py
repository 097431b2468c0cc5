"""Where to draw each DBM: a tidy layout of each SBM's in-tree, computed once in Python.

The DBMs of an SBM form an in-tree rooted at its goal leaf (DESIGN: every node has one path to
the goal), so it lays out as a tree without any graph-layout search: column = links from the
first behaviour's end, i.e. ``max depth - depth`` (the goal on the right, as in ``show-tree
--format dot``), row = consecutive rows for nodes without parents in depth-first order from the
goal, and every other node centred on its parents. O(nodes), iterative (a 4,000-DBM chain is
4,000 deep). The monitor, ``show-tree --format svg/png`` and the plots all use it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ethobt.motivation import DbmGraph
from ethobt.spec import Task


@dataclass(frozen=True)
class SbmLayout:
    """One SBM's DBMs: column and row of each node, in declaration order, and the extent."""

    name: str
    names: tuple[str, ...]
    child: tuple[int, ...]  # -1 for a goal leaf
    x: tuple[float, ...]
    y: tuple[float, ...]
    columns: int
    rows: int


def tree_positions(children: Sequence[int | None]) -> tuple[list[float], list[float]]:
    """(column, row) of every node of an in-tree given by each node's child (None: a goal)."""
    graph = DbmGraph.from_children(children)
    n = len(children)
    parents: list[list[int]] = [[] for _ in range(n)]
    for i, c in enumerate(graph.child):
        if c >= 0:
            parents[c].append(i)
    deepest = max(graph.depth, default=0)
    x = [float(deepest - d) for d in graph.depth]
    y = [0.0] * n
    row = 0
    for goal in (i for i in range(n) if graph.child[i] < 0):
        stack: list[tuple[int, bool]] = [(goal, False)]
        while stack:
            node, done = stack.pop()
            if done:
                ps = parents[node]
                y[node] = (y[ps[0]] + y[ps[-1]]) / 2.0
            elif parents[node]:
                stack.append((node, True))
                stack.extend((p, False) for p in reversed(parents[node]))
            else:
                y[node] = float(row)
                row += 1
    return x, y


def structure_layout(structure: Mapping[str, Mapping[str, Any]]) -> list[SbmLayout]:
    """Every SBM's layout from a trace header's ``sbms`` (DBM names and ``next`` names)."""
    out = []
    for name, sbm in structure.items():
        names = list(sbm["dbms"])
        where = {n: i for i, n in enumerate(names)}
        children = [None if nxt is None else where[nxt] for nxt in sbm["next"]]
        x, y = tree_positions(children)
        out.append(
            SbmLayout(
                name,
                tuple(names),
                tuple(-1 if c is None else c for c in children),
                tuple(x),
                tuple(y),
                int(max(x, default=0.0)) + 1,
                int(max(y, default=0.0)) + 1,
            )
        )
    return out


def task_layout(task: Task) -> list[SbmLayout]:
    """Every SBM's layout, in declaration order (each SBM's rows start at 0)."""
    from ethobt.trace import structure

    return structure_layout(structure(task))


def selected_path(child: Sequence[int], start: int | None) -> list[int]:
    """The nodes from the selected DBM to its goal leaf (empty when nothing is selected)."""
    path: list[int] = []
    node = -1 if start is None else start
    while node >= 0:
        path.append(node)
        node = child[node]
    return path


def layout_json(layouts: Sequence[SbmLayout]) -> list[dict[str, Any]]:
    """The layouts as the monitor's page reads them."""
    return [
        {
            "name": s.name,
            "dbms": list(s.names),
            "child": list(s.child),
            "x": list(s.x),
            "y": list(s.y),
            "columns": s.columns,
            "rows": s.rows,
        }
        for s in layouts
    ]
