"""Where to draw each DBM: a tidy layout of each SBM's in-tree, computed once in Python.

The DBMs of an SBM form an in-tree rooted at its goal leaf (docs/dsl.md, "DBM order": every
node has one path to the goal), so it lays out as a tree without any graph-layout search:
column = links from the first behaviour's end, i.e. ``max depth - depth`` (the goal on the
right, as in ``show-tree --format dot``), row = consecutive rows for nodes without parents in
depth-first order from the goal, and every other node centred on its parents. O(nodes),
iterative (a 4,000-DBM chain is 4,000 deep). The monitor, ``show-tree --format svg/png``
and the plots all use it.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import TypedDict

from ethobt.dsl.spec import Task
from ethobt.engine.motivation import DbmGraph
from ethobt.traces.records import SbmStructure


class Placement(TypedDict):
    """Column and row of each node, in declaration order, and the extent of the drawing."""

    x: list[float]
    y: list[float]
    columns: int
    rows: int


class LayoutJson(Placement):
    """One SBM's layout as the monitor's page reads it."""

    name: str
    dbms: list[str]
    child: list[int]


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


def tree_positions(
    children: Sequence[int | None], collapsed: Collection[int] = ()
) -> tuple[list[float], list[float]]:
    """(column, row) of every node of an in-tree given by each node's child (None: a goal).

    A ``collapsed`` node hides everything upstream of it; hidden nodes get NaN and the rest is
    laid out as if they did not exist, so collapsing makes the picture smaller.
    """
    graph = DbmGraph.from_children(children)
    n = len(children)
    parents: list[list[int]] = [[] for _ in range(n)]
    for i, c in enumerate(graph.child):
        if c >= 0 and c not in collapsed:
            parents[c].append(i)
    x = [math.nan] * n
    y = [math.nan] * n
    row = 0
    for goal in (i for i in range(n) if graph.child[i] < 0):
        stack: list[tuple[int, bool]] = [(goal, False)]
        while stack:
            node, done = stack.pop()
            x[node] = -float(graph.depth[node])
            if done:
                ps = parents[node]
                y[node] = (y[ps[0]] + y[ps[-1]]) / 2.0
            elif parents[node]:
                stack.append((node, True))
                stack.extend((p, False) for p in reversed(parents[node]))
            else:
                y[node] = float(row)
                row += 1
    left = min((v for v in x if not math.isnan(v)), default=0.0)
    return [v - left for v in x], y


def structure_layout(structure: Mapping[str, SbmStructure]) -> list[SbmLayout]:
    """Every SBM's layout from a trace header's ``sbms`` (DBM names and ``next`` names)."""
    out = []
    for name, sbm in structure.items():
        names = list(sbm["dbms"])
        where = {n: i for i, n in enumerate(names)}
        at = relayout(sbm, ())
        out.append(
            SbmLayout(
                name,
                tuple(names),
                tuple(-1 if c is None else where[c] for c in sbm["next"]),
                tuple(at["x"]),
                tuple(at["y"]),
                at["columns"],
                at["rows"],
            )
        )
    return out


def _extent(values: Sequence[float]) -> int:
    return int(max((v for v in values if not math.isnan(v)), default=0.0)) + 1


def task_layout(task: Task) -> list[SbmLayout]:
    """Every SBM's layout, in declaration order (each SBM's rows start at 0)."""
    from ethobt.traces.writer import structure

    return structure_layout(structure(task))


def selected_path(child: Sequence[int], start: int | None) -> list[int]:
    """The nodes from the selected DBM to its goal leaf (empty when nothing is selected)."""
    path: list[int] = []
    node = -1 if start is None else start
    while node >= 0:
        path.append(node)
        node = child[node]
    return path


def relayout(sbm: SbmStructure, collapsed: Collection[int]) -> Placement:
    """One SBM (a trace header's entry) laid out with some nodes collapsed, for the page."""
    where = {n: i for i, n in enumerate(sbm["dbms"])}
    x, y = tree_positions([None if c is None else where[c] for c in sbm["next"]], collapsed)
    return {"x": x, "y": y, "columns": _extent(x), "rows": _extent(y)}


def layout_json(layouts: Sequence[SbmLayout]) -> list[LayoutJson]:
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
