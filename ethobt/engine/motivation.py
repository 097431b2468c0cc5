"""Eqs. (1)-(5) of the ASM paper: DBM and SBM values and selection, as pure functions.

The DBMs of one SBM form an in-tree rooted at the goal (docs/dsl.md "DBM order"):
each node has at most one child, the next node towards the goal. A
:class:`DbmGraph` stores that tree as flat arrays in topological order, so one
tick is two linear passes over the nodes (:func:`dbm_values`), or a few numpy
operations for a large graph (:func:`dbm_values_array`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np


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
    #: (node, child) for every node with a child, children before parents: the pass
    #: that sums releasers towards the root.
    down_links: tuple[tuple[int, int], ...] = field(init=False, repr=False, compare=False)
    #: (node, child or -1) for every node, parents before children: the pass of eq. (1)-(2).
    up_links: tuple[tuple[int, int], ...] = field(init=False, repr=False, compare=False)
    #: True when node i's child is i + 1 and the last node is the only goal leaf.
    is_chain: bool = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        up = tuple((i, self.child[i]) for i in self.order)
        n = len(self.child)
        object.__setattr__(self, "up_links", up)
        object.__setattr__(self, "down_links", tuple((i, c) for i, c in reversed(up) if c >= 0))
        chain = self.child == (*range(1, n), -1) if n else False
        object.__setattr__(self, "is_chain", chain)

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

    @cached_property
    def levels(self) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], ...]:
        """Per depth, deepest first: (nodes sorted by child, their children, the distinct
        children, where each distinct child's run starts) for the level-wise numpy pass."""
        child = np.array(self.child, dtype=np.intp)
        depth = np.array(self.depth, dtype=np.intp)
        out = []
        for d in range(int(depth.max(initial=0)), -1, -1):
            nodes = np.flatnonzero(depth == d)
            nodes = nodes[np.argsort(child[nodes], kind="stable")]
            kids = child[nodes]
            distinct, starts = np.unique(kids, return_index=True)
            out.append((nodes, kids, distinct, starts))
        return tuple(out)

    @cached_property
    def preorder(self) -> Preorder:
        """The graph as a forest rooted at its goal leaves, in depth-first preorder."""
        return Preorder.of(self.child)


@dataclass(frozen=True)
class Preorder:
    """Depth-first preorder of the in-tree seen from its goal leaves (a parent of the DBM
    graph is a descendant here), for :func:`_forest_values`.

    ``order[t]`` is the node at position t and ``position[i]`` the position of node i;
    the nodes upstream of the node at t (its subtree) sit at ``t .. end[t] - 1``. The range
    maxima over those subtrees use a sparse table of ``levels`` rows: the maximum over
    positions ``t .. end[t] - 1`` is the larger of the flat entries ``first[t]`` and
    ``second[t]``.
    """

    order: np.ndarray
    position: np.ndarray
    end: np.ndarray
    levels: int
    first: np.ndarray
    second: np.ndarray

    @classmethod
    def of(cls, child: Sequence[int]) -> Preorder:
        n = len(child)
        parents: list[list[int]] = [[] for _ in range(n)]
        for i, c in enumerate(child):
            if c >= 0:
                parents[c].append(i)
        order: list[int] = []
        size = [1] * n
        for root in (i for i, c in enumerate(child) if c < 0):
            stack = [root]
            while stack:
                node = stack.pop()
                order.append(node)
                stack.extend(reversed(parents[node]))
        for node in reversed(order):  # descendants come after their ancestor
            if child[node] >= 0:
                size[child[node]] += size[node]
        at = np.array(order, dtype=np.intp)
        sizes = np.array(size, dtype=np.intp)[at]
        start = np.arange(n, dtype=np.intp)
        k = np.zeros(n, dtype=np.intp)
        if n:
            k = np.floor(np.log2(sizes)).astype(np.intp)
        span = np.left_shift(1, k)
        position = np.empty(n, dtype=np.intp)
        position[at] = start
        return cls(
            at, position, start + sizes, int(k.max(initial=0)) + 1, k * n + start,
            k * n + start + sizes - span,
        )  # fmt: skip


#: Graphs at least this large go through numpy; where :func:`_forest_values` does not apply,
#: trees with fewer than VECTOR_LEVEL_WIDTH nodes per depth level on average take the list
#: loop instead of the level loop (measured: docs/performance.md).
VECTOR_MIN = 64
VECTOR_LEVEL_WIDTH = 40


def pays_to_vectorise(graph: DbmGraph) -> bool:
    """Whether :func:`dbm_values_array` beats the list loop of :func:`dbm_values` here."""
    return len(graph) >= VECTOR_MIN


def disjoint_union(graphs: Sequence[DbmGraph]) -> tuple[DbmGraph, list[tuple[int, int]]]:
    """The in-trees of several SBMs as one graph, and each one's ``(start, stop)`` in it.

    The trees share no node, so eqs. (1)-(2) on the union give each SBM's values in
    one pass: the interpreter evaluates many small SBMs this way.
    """
    children: list[int | None] = []
    bounds = []
    for g in graphs:
        base = len(children)
        children.extend(None if c < 0 else base + c for c in g.child)
        bounds.append((base, len(children)))
    return DbmGraph.from_children(children), bounds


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
    n = len(graph.child)
    downstream = [0.0] * n  # sum of releaser values strictly below each node
    for i, c in graph.down_links:
        downstream[i] = releaser[c] + downstream[c]
    incoming = [0.0] * n
    value = [0.0] * n
    passed = [0.0] * n
    for i, c in graph.up_links:
        p = pf[i]
        acc = incoming[i] + p
        if p > 0.0:
            value[i] = acc
        if downstream[i] > 0.0:  # so i has a child
            passed[i] = acc
            if acc > incoming[c]:
                incoming[c] = acc
    return value, passed


def dbm_values_array(
    graph: DbmGraph, pf: np.ndarray, releaser: np.ndarray, crisp: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`dbm_values` on float arrays, vectorised: in one cumulative sum for a chain of
    non-negative values; for other graphs with whole-number PFs in a few operations over the
    preorder (:func:`_forest_values`), else level by level (:func:`_tree_values`, for values
    that are not NaN). ``crisp`` promises that every value is 0.0 or 1.0 (comparisons), so
    that no value needs checking.

    On a chain with every ``V_R >= 0``, D(i) holds an active releaser exactly for
    the nodes before the last active releaser r (r > 0), so every V̂ up to r is the
    running sum of the PFs (the same additions in the same order as the loop) and
    after it each node has its own PF only. Other values on a chain go through
    :func:`dbm_values`, so the results are always identical.
    """
    n = len(pf)
    if n == 0:
        return np.zeros(0), np.zeros(0)
    if not graph.is_chain and ((crisp and n < CRISP_MAX) or _sums_exact(pf, releaser)):
        return _forest_values(graph.preorder, pf, releaser, crisp)
    wide = VECTOR_LEVEL_WIDTH * len(graph.levels) <= n
    if not graph.is_chain and wide and not (np.isnan(pf).any() or np.isnan(releaser).any()):
        return _tree_values(graph, pf, releaser)
    if not graph.is_chain or n < 2 or not (crisp or (pf.min() >= 0.0 and releaser.min() >= 0.0)):
        v, vh = dbm_values(graph, pf.tolist(), releaser.tolist())
        return np.array(v), np.array(vh)
    released = np.flatnonzero(releaser[1:] > 0.0)
    gated = int(released[-1]) + 1 if released.size else 0  # nodes 0 .. gated-1 pass on
    acc = pf + 0.0  # -0.0 becomes 0.0, as in the loop's ``0.0 + PF``
    np.cumsum(acc[: gated + 1], out=acc[: gated + 1])
    value = np.where(pf > 0.0, acc, 0.0)
    passed = np.zeros(n)
    passed[:gated] = acc[:gated]
    return value, passed


def _tree_values(
    graph: DbmGraph, pf: np.ndarray, releaser: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The loop of :func:`dbm_values` done one depth level at a time (same additions, same
    maxima): a node's parents all lie one level deeper, so each level is a few array ops."""
    n = len(pf)
    levels = graph.levels
    downstream = np.zeros(n)
    for nodes, kids, _, _ in reversed(levels[:-1]):  # goal side first; depth 0 has no child
        downstream[nodes] = releaser[kids] + downstream[kids]
    gate = downstream > 0.0
    incoming = np.zeros(n)
    acc = np.empty(n)
    for nodes, _, distinct, starts in levels:
        level_acc = incoming[nodes] + pf[nodes]
        acc[nodes] = level_acc
        if distinct.size and distinct[0] < 0:  # goal leaves (depth 0) pass nothing on
            break
        sent = np.where(gate[nodes], level_acc, 0.0)
        incoming[distinct] = np.maximum(np.maximum.reduceat(sent, starts), 0.0)
    value = np.where(pf > 0.0, acc, 0.0)
    passed = np.where(gate, acc, 0.0)
    return value, passed


#: Whole numbers up to this size, and their sums, are exact in float64.
_EXACT = float(2**53)
#: Crisp graphs smaller than this meet :func:`_sums_exact` whatever their values.
CRISP_MAX = 2**25


def _packing(n: int) -> float:
    """The power of two above n: the factor that packs a PF sum with a count <= n."""
    return float(1 << n.bit_length())


def _sums_exact(pf: np.ndarray, releaser: np.ndarray) -> bool:
    """Whether every PF is a whole number >= 0 and every releaser >= 0 (no NaN), with
    ``K * sum(PF) + n <= 2**53`` (K: the power of two above n): then every sum of PFs, also
    packed with a count of at most n as in :func:`_forest_values`, is exact in any order,
    and a sum of releasers is positive exactly when one of them is."""
    n = len(pf)
    return bool(
        releaser.min() >= 0.0
        and pf.min() >= 0.0
        and pf.sum() * _packing(n) + n <= _EXACT
        and np.array_equal(np.floor(pf), pf)
    )


def _forest_values(
    tree: Preorder, pf: np.ndarray, releaser: np.ndarray, crisp: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """The values of :func:`dbm_values` in a fixed number of array operations, whatever the
    depth, when :func:`_sums_exact` holds.

    Links into node i pass iff i's releaser or one downstream is active. Then every link
    upstream of i passes too, so ``in_i + V_PF_i`` is the largest PF sum along a path from
    some node u upstream of i down to i: ``max D(u) - D(i) + V_PF_i``, with D the PF sum from
    a node down to its goal leaf. D and A, the number of active releasers from a node down,
    are one prefix sum over the preorder of ``PF * K + active`` (K a power of two above n,
    so D and A are its exact quotient and remainder); the maximum over a subtree is a
    sparse-table range maximum.
    With exact sums these are the loop's values exactly. ``crisp``: every value is 0.0 or 1.0.
    """
    n = len(pf)
    at, end = tree.order, tree.end
    k = _packing(n)
    p = pf[at]  # in preorder
    on: np.ndarray
    if crisp and releaser is pf:  # each DBM's own PF releases it: active is the PF itself
        on = p
        packed = p * (k + 1.0)
    else:
        on = releaser[at] > 0.0
        p += 0.0  # -0.0 becomes 0.0, as in the loop's sums
        packed = p * k
        packed += on
    upstream = np.bincount(end, weights=packed, minlength=n + 1)[:n]
    np.subtract(packed, upstream, out=upstream)
    np.add.accumulate(upstream, out=upstream)  # PF sum * K + active count, node to goal
    down = upstream * (1.0 / k)
    np.floor(down, out=down)
    active = upstream - down * k
    table = np.empty((tree.levels, n))
    table[0] = down
    for k in range(1, tree.levels):
        half, valid = 1 << (k - 1), n - (1 << k) + 1
        np.maximum(table[k - 1, :valid], table[k - 1, half : half + valid], out=table[k, :valid])
    flat = table.ravel()
    acc = np.maximum(flat[tree.first], flat[tree.second])
    acc -= down
    acc += p
    np.copyto(acc, p, where=active == 0.0)  # links into the node do not pass: V_PF alone
    where = tree.position
    acc = acc[where]  # finite and >= 0, so masking by multiplication is exact
    gate = active > on  # an active releaser strictly downstream: STEP of eq. (2)
    return acc * (pf if crisp else pf > 0.0), acc * gate[where]


def select_dbm(graph: DbmGraph, value: Sequence[float] | np.ndarray) -> int | None:
    """Eq. (4): index of the largest-valued DBM, or ``None`` when no DBM has V > 0.

    Ties go to the node nearer the goal, then to declaration order.
    """
    if len(value) == 0:
        return None
    if isinstance(value, np.ndarray) and len(value) < VECTOR_MIN:
        value = value.tolist()  # the list path below is faster for a small SBM
    if isinstance(value, np.ndarray):
        first = int(value.argmax())  # the first maximum (the first NaN, if any)
        best = float(value[first])
        if not best > 0.0:
            return None
        if len(value) - 1 - int(value[::-1].argmax()) == first:  # also the last: no tie
            return first
        ties = np.flatnonzero(value == best).tolist()
    else:
        values = value if isinstance(value, list) else list(value)
        best = max(values)
        if not best > 0.0:
            return None
        first = values.index(best)
        if values.count(best) == 1:
            return first
        ties = [i for i in range(first, len(values)) if values[i] == best]
    if len(ties) == 1:
        return int(ties[0])
    depth = graph.depth
    return min(ties, key=lambda i: (depth[i], i))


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
