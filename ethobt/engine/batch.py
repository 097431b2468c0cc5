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
DBM graph is a contiguous block of rows. Large batches run in equal chunks of agents so
that the per-node arrays stay near :data:`CHUNK_ELEMENTS` numbers (between one and two
times; a batch under twice that runs whole).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ethobt.dsl.world import PerceptLayout, PerceptVector
from ethobt.engine.batch_expr import BatchExpression, Memo
from ethobt.engine.batch_values import BatchValues
from ethobt.engine.evaluation import Evaluator
from ethobt.engine.motivation import disjoint_union
from ethobt.engine.values import CompiledSbm, Evaluation

#: Numbers per node-major work array of one chunk of agents (2 MB of float64: in cache) ...
CHUNK_ELEMENTS = 1 << 18
#: ... but at least this many agents per chunk (deep graphs pay per level, not per agent)
CHUNK_AGENTS = 1024

_UFUNCS = {"<": np.less, "<=": np.less_equal, ">": np.greater, ">=": np.greater_equal,
           "==": np.equal, "!=": np.not_equal}  # fmt: skip


@dataclass
class BatchEvaluation:
    """One tick of N agents: ``sbm`` and ``dbm`` (-1: none) per agent, eq. (5) per SBM and
    agent (``sbm_values[j, k]``); with ``keep``, every signal, V and V̂ (node-major)."""

    sbm: np.ndarray
    dbm: np.ndarray
    sbm_values: np.ndarray
    goal_active: np.ndarray  # the chosen SBM's goal signal is > 0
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
            (_rows_of([r for r, _, _ in g]), _rows_of([s for _, s, _ in g]),
             None if op is None else _UFUNCS[op], np.array([[v] for _, _, v in g]))
            for op, g in groups.items()
        ]  # fmt: skip
        done = {i for i, _ in simple}
        self._others = [
            (i, BatchExpression(s, layout)) for i, s in enumerate(signals) if i not in done
        ]
        graph, self.bounds = disjoint_union([s.graph for s in self.sbms])
        #: per SBM: eqs. (1)-(2), and how its PF and releaser rows are read from the signals
        self._values = [BatchValues(s.graph) for s in self.sbms]
        self._reads = [(_rows_of(s.pf), None if s.releaser == s.pf else _rows_of(s.releaser))
                       for s in self.sbms]  # fmt: skip
        #: per SBM: each DBM's rank by (depth, index), eq. (4)'s tie order, and its inverse
        self._ranks = []
        for sbm in self.sbms:
            depth = sbm.graph.depth
            order = sorted(range(len(depth)), key=lambda i: (depth[i], i))
            rank = np.empty(len(order), dtype=np.intp)
            rank[order] = np.arange(len(order))
            self._ranks.append((rank[:, None], np.array(order, dtype=np.intp)))
        self._goal = np.array([-1 if s.goal is None else s.goal for s in self.sbms], np.intp)
        self._goals = any(s.goal is not None for s in self.sbms)
        self._width = len(signals) + 4 * len(graph)

    def evaluate(
        self,
        columns: np.ndarray,
        levels: Mapping[str, np.ndarray],
        rows: Callable[[int], PerceptVector],
        *,
        keep: bool = False,
    ) -> BatchEvaluation:
        """Eqs. (1)-(5) for every agent: ``columns[slot, k]`` is agent k's percept in that slot,
        ``levels[name][k]`` its drive level, ``rows(k)`` its percepts as a vector (for
        expressions numpy cannot mirror). ``keep``: also every signal, V and V̂."""
        n = columns.shape[1]
        count = n // max(CHUNK_AGENTS, CHUNK_ELEMENTS // max(self._width, 1))
        if count <= 1:
            return self._chunk(columns, levels, rows, keep)
        chunk = -(-n // count)  # ``count`` equal chunks: no short one paying its calls for few
        parts = [
            self._chunk(
                columns[:, a : a + chunk],
                {k: v[a : a + chunk] for k, v in levels.items()},
                lambda k, a=a: rows(a + k),  # type: ignore[misc]
                keep,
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
            out[rows_of] = got if compare is None else compare(got, limits)  # True -> 1.0
        memo: Memo = {}  # the PFs' shared subexpressions, computed once
        for i, expr in self._others:
            out[i] = expr(columns, rows, memo)
        return out

    def _chunk(
        self,
        columns: np.ndarray,
        levels: Mapping[str, np.ndarray],
        rows: Callable[[int], PerceptVector],
        keep: bool,
    ) -> BatchEvaluation:
        n = columns.shape[1]
        sig = self.signals(columns, rows)
        sbm_values = np.empty((len(self.sbms), n))
        dbm_of = np.empty((len(self.sbms), n), dtype=np.intp)
        per_v, per_vh = [], []
        for j, sbm in enumerate(self.sbms):
            pf_rows, releaser_rows = self._reads[j]
            pf = sig[pf_rows]
            releaser = pf if releaser_rows is None else sig[releaser_rows]
            v, vh = self._values[j](pf, releaser, keep)
            per_v.append(v)
            per_vh.append(vh)
            best = v.max(axis=0) if len(v) else np.zeros(n)
            sbm_values[j] = self._eq5(sbm, levels, sig, sbm.effect_gain * best)
            dbm_of[j] = self._select_dbm(j, v, best) if len(v) else -1
        chosen = np.zeros(n, dtype=np.intp)  # the first strict maximum, as select_sbm
        top = sbm_values[0]
        for j in range(1, len(self.sbms)):
            better = sbm_values[j] > top
            chosen[better] = j
            top = np.where(better, sbm_values[j], top)
        agents = np.arange(n)
        dbm = dbm_of[chosen, agents]
        if self._goals:
            goal = self._goal[chosen]
            goal_active = (goal >= 0) & (sig[np.maximum(goal, 0), agents] > 0.0)
        else:
            goal_active = np.zeros(n, dtype=bool)
        if not keep:
            return BatchEvaluation(chosen, dbm, sbm_values, goal_active, sig)
        value, passed = np.concatenate(per_v), np.concatenate(per_vh)
        return BatchEvaluation(chosen, dbm, sbm_values, goal_active, sig, value, passed)

    @staticmethod
    def _eq5(
        sbm: CompiledSbm, levels: Mapping[str, np.ndarray], sig: np.ndarray, effect: np.ndarray
    ) -> np.ndarray:
        """Eq. (5) as :func:`~ethobt.engine.motivation.sbm_value` sums it: ``(sum(drives) +
        sum(PFs)) + effect``, each sum left to right from 0."""
        if not sbm.drives and not sbm.perception:
            return 0.0 + effect  # type: ignore[no-any-return]
        total = np.zeros(len(effect))
        for name in sbm.drives:
            total = total + levels[name]
        pfs = np.zeros(len(effect))
        for i in sbm.perception:
            pfs = pfs + sig[i]
        return (total + pfs) + effect  # type: ignore[no-any-return]

    def _select_dbm(self, j: int, v: np.ndarray, best: np.ndarray) -> np.ndarray:
        """Eq. (4) in SBM j: the largest V, ties to the node nearer the goal, then declaration
        order (:func:`~ethobt.engine.motivation.select_dbm`); -1 where no V is > 0."""
        rank, order = self._ranks[j]
        least = np.where(v == best, rank, len(order)).min(axis=0)  # the tie of least rank
        return np.where(best > 0.0, order[np.minimum(least, len(order) - 1)], -1)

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


def _rows_of(indices: Sequence[int]) -> slice | np.ndarray:
    """Signal rows to read: a slice (a view, no copy) where they are consecutive."""
    if indices and list(indices) == list(range(indices[0], indices[0] + len(indices))):
        return slice(indices[0], indices[0] + len(indices))
    return np.array(indices, dtype=np.intp)


_ALWAYS = ("sbm", "dbm", "sbm_values", "goal_active", "signals")
_KEPT = ("values", "passed")
