"""Eqs. (1)-(5) and eq. (4) for N agents of one task in one tick (docs/scaling.md).

The batch shares the compiled form of the single interpreter (:class:`~ethobt.engine.evaluation.
Evaluator`: its signals, compiled SBMs and DBM graphs), so the two cannot drift apart, and
mirrors the reference loop of :func:`~ethobt.engine.motivation.dbm_values` with one numpy
operation per depth level over all agents: the same additions on the same operands, maxima
of values that are all ``+0.0`` or positive (so any order gives the same bits), eq. (5) as
``sum(drives) + sum(PFs) + effect`` summed left to right, eq. (4) with its ties (nearer the
goal, then declaration order) and the SBM choice's first strict maximum. Agent k's values are
bitwise those :meth:`Evaluator.evaluate` gives for agent k's percepts alone.

Arrays are node-major: ``values[i, k]`` is DBM i's V for agent k, so one depth level of the
DBM graph is a contiguous block of rows. Large batches run in chunks of agents so that the
per-node arrays stay near :data:`CHUNK_ELEMENTS` numbers.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ethobt.dsl.world import PerceptLayout, PerceptVector
from ethobt.engine.batch_expr import BatchExpression
from ethobt.engine.evaluation import Evaluator
from ethobt.engine.motivation import disjoint_union
from ethobt.engine.values import Evaluation

#: Numbers per node-major work array of one chunk of agents (about 16 MB of float64).
CHUNK_ELEMENTS = 1 << 21

_UFUNCS = {"<": np.less, "<=": np.less_equal, ">": np.greater, ">=": np.greater_equal,
           "==": np.equal, "!=": np.not_equal}  # fmt: skip


@dataclass(frozen=True)
class _Level:
    """One depth level of the union graph: its nodes (grouped by child) and their children."""

    nodes: np.ndarray | int
    kids: np.ndarray | int
    distinct: np.ndarray | int  # each child once (an int where the level has one node)
    starts: np.ndarray | None  # where each child's parents start (None: one parent each)
    leaves: bool  # the goal leaves: nothing passes on


def _levels(graph_levels: Sequence[tuple[np.ndarray, ...]]) -> list[_Level]:
    out = []
    for nodes, kids, distinct, starts in graph_levels:
        one = len(nodes) == 1
        unique = len(distinct) == len(nodes)
        out.append(
            _Level(
                int(nodes[0]) if one else nodes,
                int(kids[0]) if one else kids,
                int(distinct[0]) if one else distinct,
                None if unique else starts,
                bool(len(distinct) and distinct[0] < 0),
            )
        )
    return out


@dataclass
class BatchEvaluation:
    """One tick of N agents: ``sbm`` and ``dbm`` (-1: none) per agent, eq. (5) per SBM and
    agent (``sbm_values[j, k]``); with ``keep``, every signal, V and V̂ (node-major)."""

    sbm: np.ndarray
    dbm: np.ndarray
    sbm_values: np.ndarray
    goal_active: np.ndarray  # the chosen SBM's goal signal is > 0
    watched: np.ndarray  # rows of the signals asked for (``watch``), one per agent
    signals: np.ndarray | None = None
    values: np.ndarray | None = None
    passed: np.ndarray | None = None


class BatchEvaluator:
    """A task's eqs. (1)-(5) for batches of agents whose percepts come in ``layout``."""

    def __init__(self, evaluator: Evaluator, layout: PerceptLayout):
        self.evaluator = evaluator
        self.layout = layout
        self.sbms = evaluator.sbms
        signals = evaluator.signals
        simple = [(i, s.simple) for i, s in enumerate(signals) if s.simple is not None]
        groups: dict[str | None, list[tuple[int, int, float]]] = {}
        for i, form in simple:
            assert form is not None
            groups.setdefault(form[1], []).append((i, layout.index[form[0]], form[2]))
        #: (signal rows, percept slots, comparison or None, limits) of the simple signals
        self._groups = [
            (np.array([r for r, _, _ in g]), np.array([s for _, s, _ in g]),
             None if op is None else _UFUNCS[op], np.array([[v] for _, _, v in g]))
            for op, g in groups.items()
        ]  # fmt: skip
        done = {i for i, _ in simple}
        self._others = [
            (i, BatchExpression(s, layout)) for i, s in enumerate(signals) if i not in done
        ]
        graph, self.bounds = disjoint_union([s.graph for s in self.sbms])
        self.graph = graph
        self._pf = np.array([i for s in self.sbms for i in s.pf], dtype=np.intp)
        self._releaser = np.array([i for s in self.sbms for i in s.releaser], dtype=np.intp)
        self._levels = _levels(graph.levels)
        #: per SBM: each DBM's rank by (depth, index), eq. (4)'s tie order, as a column
        self._ranks = []
        for sbm in self.sbms:
            depth = sbm.graph.depth
            order = sorted(range(len(depth)), key=lambda i: (depth[i], i))
            rank = np.empty(len(order), dtype=np.intp)
            rank[order] = np.arange(len(order))
            self._ranks.append(rank[:, None])
        self._goal = np.array([-1 if s.goal is None else s.goal for s in self.sbms], np.intp)
        self._width = len(signals) + 3 * len(graph)

    def evaluate(
        self,
        columns: np.ndarray,
        levels: Mapping[str, np.ndarray],
        rows: Callable[[int], PerceptVector],
        *,
        keep: bool = False,
        watch: Sequence[int] = (),
    ) -> BatchEvaluation:
        """Eqs. (1)-(5) for every agent: ``columns[slot, k]`` is agent k's percept in that slot,
        ``levels[name][k]`` its drive level, ``rows(k)`` its percepts as a vector (for
        expressions numpy cannot mirror). ``keep``: also every signal, V and V̂."""
        n = columns.shape[1]
        chunk = max(1, CHUNK_ELEMENTS // max(self._width, 1))
        if n <= chunk:
            return self._chunk(columns, levels, rows, keep, watch)
        parts = [
            self._chunk(
                columns[:, a : a + chunk],
                {k: v[a : a + chunk] for k, v in levels.items()},
                lambda k, a=a: rows(a + k),  # type: ignore[misc]
                keep,
                watch,
            )
            for a in range(0, n, chunk)
        ]
        return BatchEvaluation(
            *(np.concatenate([getattr(p, f) for p in parts], axis=-1) for f in _ALWAYS),
            *(np.concatenate([getattr(p, f) for p in parts], axis=1) if keep else None
              for f in _KEPT),
        )  # fmt: skip

    def signals(self, columns: np.ndarray, rows: Callable[[int], PerceptVector]) -> np.ndarray:
        """Every PF and releaser for every agent, ``out[signal, k]``, as each closure gives it."""
        n = columns.shape[1]
        out = np.empty((len(self.evaluator.signals), n))
        for rows_of, slots, compare, limits in self._groups:
            got = columns[slots]
            out[rows_of] = got if compare is None else np.where(compare(got, limits), 1.0, 0.0)
        for i, expr in self._others:
            out[i] = expr(columns, rows)
        return out

    def _chunk(
        self,
        columns: np.ndarray,
        levels: Mapping[str, np.ndarray],
        rows: Callable[[int], PerceptVector],
        keep: bool,
        watch: Sequence[int],
    ) -> BatchEvaluation:
        n = columns.shape[1]
        sig = self.signals(columns, rows)
        value, passed = self._dbm_values(sig[self._pf], sig[self._releaser])
        sbm_values = np.empty((len(self.sbms), n))
        dbm_of = np.empty((len(self.sbms), n), dtype=np.intp)
        for j, (sbm, (a, b)) in enumerate(zip(self.sbms, self.bounds, strict=True)):
            v = value[a:b]
            best = v.max(axis=0) if b > a else np.zeros(n)
            total = np.zeros(n)  # eq. (5): sum(drives) + sum(PFs) + effect, left to right
            for name in sbm.drives:
                total = total + levels[name]
            pfs = np.zeros(n)
            for i in sbm.perception:
                pfs = pfs + sig[i]
            sbm_values[j] = (total + pfs) + sbm.effect_gain * best
            dbm_of[j] = self._select_dbm(j, v, best) if b > a else -1
        chosen = np.zeros(n, dtype=np.intp)  # the first strict maximum, as select_sbm
        top = sbm_values[0].copy()
        for j in range(1, len(self.sbms)):
            better = sbm_values[j] > top
            chosen[better] = j
            top = np.where(better, sbm_values[j], top)
        agents = np.arange(n)
        dbm = dbm_of[chosen, agents]
        goal = self._goal[chosen]
        goal_active = (goal >= 0) & (sig[np.maximum(goal, 0), agents] > 0.0)
        watched = sig[list(watch)] if watch else np.zeros((0, n))
        if not keep:
            return BatchEvaluation(chosen, dbm, sbm_values, goal_active, watched)
        return BatchEvaluation(chosen, dbm, sbm_values, goal_active, watched, sig, value, passed)

    def _dbm_values(self, pf: np.ndarray, releaser: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:func:`~ethobt.engine.motivation.dbm_values` for every agent, one depth level at a
        time (a node's parents all lie one level deeper): the same additions in the same
        order; each link passes ``acc`` when the releasers downstream are active and it is
        larger than what already came in (from 0.0), so the maximum of the passing values
        that are > 0 (else 0.0) is the loop's, whatever the order."""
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
        value = np.where(pf > 0.0, acc, 0.0)
        passed = np.where(downstream > 0.0, acc, 0.0)
        return value, passed

    def _select_dbm(self, j: int, v: np.ndarray, best: np.ndarray) -> np.ndarray:
        """Eq. (4) in SBM j: the largest V, ties to the node nearer the goal, then declaration
        order (:func:`~ethobt.engine.motivation.select_dbm`); -1 where no V is > 0."""
        rank = self._ranks[j]
        picked = np.where(v == best, rank, len(rank)).argmin(axis=0)  # the tie of least rank
        return np.where(best > 0.0, picked, -1)

    def agent(self, ev: BatchEvaluation, k: int) -> Evaluation:
        """Agent k's tick as the single interpreter's :class:`Evaluation` (needs ``keep``)."""
        if ev.signals is None or ev.values is None or ev.passed is None:
            raise ValueError("evaluate(..., keep=True) keeps the values an Evaluation needs")
        v = ev.values[:, k].tolist()
        vh = ev.passed[:, k].tolist()
        dbm = int(ev.dbm[k])
        return Evaluation(
            ev.signals[:, k].tolist(),
            ev.sbm_values[:, k].tolist(),
            [v[a:b] for a, b in self.bounds],
            [vh[a:b] for a, b in self.bounds],
            int(ev.sbm[k]),
            None if dbm < 0 else dbm,
            self.evaluator.names,
        )


_ALWAYS = ("sbm", "dbm", "sbm_values", "goal_active", "watched")
_KEPT = ("signals", "values", "passed")
