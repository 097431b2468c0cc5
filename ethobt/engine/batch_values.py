"""Eqs. (1)-(2) of one SBM for a batch of agents, bitwise the reference loop for each agent.

Arrays are node-major, ``pf[i, k]`` is DBM i's PF for agent k. :class:`BatchValues` mirrors
:func:`~ethobt.engine.motivation.dbm_values`: one depth level at a time for any in-tree, and
for a chain a cumulative sum down the nodes for the agents whose PFs and releasers are all
``>= 0`` (the loop's additions in the loop's order, see :meth:`BatchValues._chain`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ethobt.engine.motivation import DbmGraph


@dataclass(frozen=True)
class _Level:
    """One depth level: its nodes (grouped by child) and their children."""

    nodes: np.ndarray | int
    kids: np.ndarray | int
    distinct: np.ndarray | int  # each child once (an int where the level has one node)
    starts: np.ndarray | None  # where each child's parents start (None: one parent each)
    leaves: bool  # the goal leaves: nothing passes on


def _levels(graph_levels: Sequence[tuple[np.ndarray, ...]]) -> list[_Level]:
    out = []
    for nodes, kids, distinct, starts in graph_levels:
        one = len(nodes) == 1
        out.append(
            _Level(
                int(nodes[0]) if one else nodes,
                int(kids[0]) if one else kids,
                int(distinct[0]) if one else distinct,
                None if len(distinct) == len(nodes) else starts,
                bool(len(distinct) and distinct[0] < 0),
            )
        )
    return out


class BatchValues:
    """V (eq. (1)) and V̂ (eq. (2)) of every DBM of one SBM for a batch of agents."""

    def __init__(self, graph: DbmGraph):
        self.n = len(graph)
        self.chain = graph.is_chain and self.n > 1
        self._levels = _levels(graph.levels) if self.n else []
        self._rows = np.arange(self.n)[:, None]

    def __call__(
        self, pf: np.ndarray, releaser: np.ndarray, passed: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(V, V̂)``; without ``passed`` a chain skips V̂ and gives V twice (the selection
        reads V alone)."""
        if not self.chain:
            return self._by_level(pf, releaser)
        ok = (pf >= 0.0).all(axis=0)
        if releaser is not pf:
            ok &= (releaser >= 0.0).all(axis=0)
        if ok.all():
            return self._chain(pf, releaser, passed)
        value, vh = np.empty_like(pf), np.empty_like(pf)
        for part, chain in ((ok, True), (~ok, False)):
            if part.any():
                p, r = pf[:, part], releaser[:, part]
                value[:, part], vh[:, part] = self._chain(p, r) if chain else self._by_level(p, r)
        return value, vh

    def _by_level(self, pf: np.ndarray, releaser: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The loop one depth level at a time (a node's parents all lie one level deeper): the
        same additions in the same order; a link passes ``acc`` when the releasers downstream
        are active and it is larger than what came in so far (from 0.0), so what comes in is
        the largest passing value > 0, else 0.0: the same bits in any order."""
        downstream = np.zeros_like(pf)
        for level in reversed(self._levels[:-1]):  # goal side first; leaves have no child
            downstream[level.nodes] = releaser[level.kids] + downstream[level.kids]
        incoming = np.zeros_like(pf)
        acc = np.empty_like(pf)
        for level in self._levels:
            level_acc = incoming[level.nodes] + pf[level.nodes]
            acc[level.nodes] = level_acc
            if level.leaves:
                break
            sent = np.where((downstream[level.nodes] > 0.0) & (level_acc > 0.0), level_acc, 0.0)
            if level.starts is not None:
                sent = np.maximum.reduceat(sent, level.starts, axis=0)
            incoming[level.distinct] = sent
        return np.where(pf > 0.0, acc, 0.0), np.where(downstream > 0.0, acc, 0.0)

    def _chain(
        self, pf: np.ndarray, releaser: np.ndarray, passed: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """A chain (node i's child is i + 1) whose values are all >= 0. With ``last`` the last
        node j >= 1 with an active releaser, the links out of nodes 0 .. last - 1 pass, so
        the loop's ``acc`` is the running PF sum up to ``last`` (each step adds the next PF
        to what came in, an accumulate does the same) and the node's own ``0.0 + PF`` after
        it. ``pf + 0.0`` turns -0.0 into 0.0 as the loop's ``0.0 + PF`` does."""
        p = pf + 0.0
        # the running sum down each agent's column: an accumulate adds row i to the sum of rows
        # 0 .. i - 1, in that order (it is not a pairwise reduction), as the loop does
        total = np.add.accumulate(p, axis=0)
        rows = self._rows
        last = np.where(releaser[1:] > 0.0, rows[1:], -1).max(axis=0)
        acc = np.where(rows <= last, total, p)
        value = np.where(pf > 0.0, acc, 0.0)
        return value, np.where(rows < last, acc, 0.0) if passed else value
