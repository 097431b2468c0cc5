"""Eqs. (1)-(5) of the ASM paper for a whole task, compiled once and evaluated per tick.

Speed (docs/performance.md): expressions are compiled once; the signals of a tick
are one :class:`~ethobt.dsl.expr.signals.ExpressionBatch` (numpy for many simple
comparisons); each SBM's PF and releaser values are gathered by index in C; large
DBM graphs use the vectorised :func:`~ethobt.engine.motivation.dbm_values_array` (many
small SBMs together, as one disjoint union), small ones the list loop of
:func:`~ethobt.engine.motivation.dbm_values`; a small task is one generated function
(:mod:`ethobt.engine.unrolled`). Percepts handed over as a :class:`~ethobt.dsl.world.PerceptVector`
are read by slot: the slots are looked up once per layout (:meth:`Evaluator.bind`).
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from ethobt.dsl.expr.compiler import Expression, ExpressionRuntimeError, compile_expression
from ethobt.dsl.expr.signals import BoundBatch, ExpressionBatch
from ethobt.dsl.spec import Task, dbm_children
from ethobt.dsl.world import PerceptLayout, Percepts, PerceptVector
from ethobt.engine.motivation import (
    DbmGraph,
    dbm_values,
    dbm_values_array,
    disjoint_union,
    pays_to_vectorise,
    sbm_value,
    select_dbm,
    select_sbm,
)
from ethobt.engine.named import Names
from ethobt.engine.unrolled import Unrolled, closure_signals, simple_keys, unroll
from ethobt.engine.values import CompiledSbm, Evaluation, Values

#: What a failing unrolled tick may raise; the general path then raises the error that
#: the expression concerned raises (a missing or non-numeric percept, a closure's error).
_FALL_BACK = (LookupError, TypeError, ValueError, ArithmeticError, ExpressionRuntimeError)


_Pick = Callable[[Any], tuple[float, ...]]
#: Per SBM: V (eq. (1)), V̂ (eq. (2)) and max V (a list, or an array from numpy).
_PerSbm = tuple[list[Values], list[Values], Values]


def _picker(keys: Sequence[int] | Sequence[str]) -> _Pick:
    """``values -> tuple(values[k] for k in keys)``, done in C by ``itemgetter``."""
    if len(keys) > 1:
        return operator.itemgetter(*keys)
    if keys:
        only = keys[0]
        return lambda values: (values[only],)
    return lambda values: ()


#: Signal indices to gather into an array, or None where they are all signals in order.
_Index = np.ndarray | None


def _index(indices: Sequence[int], n_signals: int) -> _Index:
    return None if list(indices) == list(range(n_signals)) else np.array(indices, dtype=np.intp)


def _crisp(signals: Sequence[Expression], indices: Sequence[int]) -> bool:
    """Whether all these signals are comparisons (``percept OP number``: 1.0 or 0.0)."""
    return all((s := signals[i].simple) is not None and s[1] is not None for i in indices)


def _take(array: np.ndarray, index: _Index) -> np.ndarray:
    """The signals ``index`` names (the array itself for None: eqs. (1)-(2) never write it)."""
    return array if index is None else array[index]


@dataclass(frozen=True)
class _Gathers:
    """How one SBM reads the tick's signals, prepared once."""

    pf: _Pick
    releaser: _Pick | None  # None: every releaser is the DBM's own PF
    perception: _Pick
    drives: _Pick
    vector: bool  # a large graph: numpy arrays of its PF and releaser values
    pf_index: _Index
    releaser_index: _Index
    crisp: bool  # every PF and releaser is a comparison: 0.0 or 1.0

    @classmethod
    def of(cls, sbm: CompiledSbm, signals: Sequence[Expression]) -> _Gathers:
        return cls(
            _picker(sbm.pf),
            None if sbm.releaser == sbm.pf else _picker(sbm.releaser),
            _picker(sbm.perception),
            _picker(sbm.drives),
            pays_to_vectorise(sbm.graph),
            _index(sbm.pf, len(signals)),
            _index(sbm.releaser, len(signals)),
            _crisp(signals, (*sbm.pf, *sbm.releaser)),
        )


@dataclass(frozen=True)
class _Union:
    """Every SBM's DBMs as one disjoint union: one pass of eqs. (1)-(2) per tick."""

    graph: DbmGraph
    bounds: list[tuple[int, int]]
    vector: bool  # numpy; else the list loop over the union
    pf: _Pick
    releaser: _Pick
    pf_index: _Index
    releaser_index: _Index
    starts: np.ndarray  # where each SBM with DBMs starts, for the max of eq. (5)
    filled: list[int]  # those SBMs
    crisp: bool  # every PF and releaser is a comparison: 0.0 or 1.0

    @classmethod
    def of(cls, sbms: Sequence[CompiledSbm], signals: Sequence[Expression]) -> _Union | None:
        """The union, or None where SBM by SBM is faster (one SBM, or some SBM is large
        enough for numpy on its own while the union is not)."""
        if len(sbms) < 2:
            return None
        graph, bounds = disjoint_union([s.graph for s in sbms])
        vector = pays_to_vectorise(graph)
        if not vector and any(pays_to_vectorise(s.graph) for s in sbms):
            return None
        pf = [i for s in sbms for i in s.pf]
        releaser = [i for s in sbms for i in s.releaser]
        filled = [j for j, (a, b) in enumerate(bounds) if b > a]
        pick = _picker(pf)
        return cls(
            graph,
            bounds,
            vector,
            pick,
            pick if releaser == pf else _picker(releaser),  # the same: one array per tick
            _index(pf, len(signals)),
            _index(releaser, len(signals)),
            np.array([bounds[j][0] for j in filled], dtype=np.intp),
            filled,
            _crisp(signals, (*pf, *releaser)),
        )

    def values(self, sig: list[float] | None, array: np.ndarray | None) -> _PerSbm:
        """Per SBM: V, V̂ and max V (0 for an SBM without DBMs)."""
        bounds = self.bounds
        if array is None:
            v, vh = dbm_values(self.graph, self.pf(sig), self.releaser(sig))
            per_v: list[Values] = [v[a:b] for a, b in bounds]
            best = [max(v[a:b], default=0.0) for a, b in bounds]
            return per_v, [vh[a:b] for a, b in bounds], best
        pf = _take(array, self.pf_index)
        releaser = pf if self.releaser is self.pf else _take(array, self.releaser_index)
        va, vha = dbm_values_array(self.graph, pf, releaser, self.crisp)
        maxima = np.zeros(len(bounds))
        maxima[self.filled] = np.maximum.reduceat(va, self.starts)
        return [va[a:b] for a, b in bounds], [vha[a:b] for a, b in bounds], maxima


def signal_names(task: Task) -> list[str]:
    """The task's signals (every PF, then every releaser) in signal-index order."""
    return [*task.perception, *task.releasers]


class Evaluator:
    """Eqs. (1)-(5) of a task compiled for speed: signals, SBMs and their DBM graphs."""

    def __init__(self, task: Task):
        sources = [*task.perception.values(), *task.releasers.values()]
        self.signal_index = {name: i for i, name in enumerate(signal_names(task))}
        self.signals = [compile_expression(s) for s in sources]
        self._batch = ExpressionBatch(self.signals)
        self.sbms = [self._compile_sbm(task, name) for name in task.sbms]
        self._gathers = [_Gathers.of(sbm, self.signals) for sbm in self.sbms]
        self.names = Names(
            tuple(signal_names(task)),
            tuple(s.name for s in self.sbms),
            tuple(s.dbm_names for s in self.sbms),
        )
        self._union = _Union.of(self.sbms, self.signals)
        if self._union is not None:
            self._arrays = self._union.vector
            lists = not self._union.vector
        else:
            self._arrays = any(g.vector for g in self._gathers)
            lists = not all(g.vector for g in self._gathers)
        #: whether a tick reads the signals as a list (list-loop SBMs, SBM perception)
        self._lists_read = lists or any(sbm.perception for sbm in self.sbms)
        self._raw = _picker(simple_keys(self.signals))
        plain = not any(sbm.drives or sbm.perception for sbm in self.sbms)
        #: effect gains, where eq. (5) is the effect term alone for every SBM
        self._gains = np.array([s.effect_gain for s in self.sbms]) if plain else None
        self._unrolled: Unrolled | None = (
            None if self._arrays else unroll(self.signals, self.sbms, Evaluation, self.names)
        )
        self._fns = tuple(self.signals[k]._fn for k in closure_signals(self.signals))
        self._bound: _Bound | None = None

    def bind(self, layout: PerceptLayout) -> _Bound:
        """The slots of every percept the signals read, in vectors of ``layout`` (once per
        layout; :class:`~ethobt.dsl.expr.compiler.MissingPerceptError` if one is missing)."""
        bound = self._bound
        if bound is None or bound.layout is not layout:
            bound = self._bound = _Bound(self._batch.bind(layout), layout, self.signals)
        return bound

    def _compile_sbm(self, task: Task, name: str) -> CompiledSbm:
        sbm = task.sbms[name]
        idx = self.signal_index
        return CompiledSbm(
            name=name,
            graph=DbmGraph.from_children(dbm_children(sbm)),
            dbm_names=tuple(d.name for d in sbm.dbms),
            dbm_aps=tuple(d.ap for d in sbm.dbms),
            pf=tuple(idx[d.pf] for d in sbm.dbms),
            releaser=tuple(idx[d.releaser_name] for d in sbm.dbms),
            perception=tuple(idx[p] for p in sbm.perception),
            drives=tuple(sbm.drives),
            effect_gain=sbm.effect_gain,
            goal=None if sbm.goal is None else idx[sbm.goal],
            terminal=sbm.terminal,
            explore=sbm.explore,
        )

    def evaluate(self, percepts: Percepts, levels: Mapping[str, float]) -> Evaluation:
        """All values of eqs. (1)-(5) for these percepts and drive levels, and eq. (4)."""
        if type(percepts) is PerceptVector:
            bound = self._bound
            if bound is None or bound.layout is not percepts.layout:
                bound = self.bind(percepts.layout)
            if self._unrolled is not None:
                try:  # the closures (if any) read the vector's list by slot
                    values = percepts.as_list() if bound.fns else None
                    return self._unrolled(bound.raw(percepts), values, levels, bound.fns)
                except _FALL_BACK:
                    pass  # the general path raises the expression's own error
            return self._general(bound.batch, percepts, levels)
        if self._unrolled is not None:
            try:
                return self._unrolled(self._raw(percepts), percepts, levels, self._fns)
            except _FALL_BACK:
                pass
        return self._general(self._batch, percepts, levels)

    def _general(
        self, batch: ExpressionBatch | BoundBatch, percepts: Any, levels: Mapping[str, float]
    ) -> Evaluation:
        """:meth:`evaluate` of the general path: the signals (by name from a mapping, or by
        slot from a vector with a bound batch), then :meth:`_evaluate_signals`."""
        array: np.ndarray | None = None
        sig: list[float] | None = None
        if self._arrays:
            array = batch.array(percepts)
            if self._lists_read:
                sig = array.tolist()
        else:
            sig = batch.values(percepts)
        return self._evaluate_signals(sig, array, levels)

    def _evaluate_signals(
        self, sig: list[float] | None, array: np.ndarray | None, levels: Mapping[str, float]
    ) -> Evaluation:
        """Eqs. (1)-(5) and eq. (4) from the tick's signals (a list, an array or both)."""
        if self._union is not None:
            all_v, all_vh, best = self._union.values(sig, array)
        else:
            all_v, all_vh, best = self._sbm_by_sbm(sig, array)
        if self._gains is not None and isinstance(best, np.ndarray):
            # eq. (5) without drives and SBM perception: 0 + 0 + effect, as sbm_value sums it
            sbm_vals = (self._gains * best + 0.0).tolist()
        else:
            best = best.tolist() if isinstance(best, np.ndarray) else best
            sbm_vals = [
                sbm_value(get.drives(levels), get.perception(sig), sbm.effect_gain, (m,))
                for sbm, get, m in zip(self.sbms, self._gathers, best, strict=True)
            ]
        chosen = select_sbm(sbm_vals)
        dbm = select_dbm(self.sbms[chosen].graph, all_v[chosen])
        signals = sig if sig is not None else cast(np.ndarray, array)
        return Evaluation(signals, sbm_vals, all_v, all_vh, chosen, dbm, self.names)

    def _sbm_by_sbm(self, sig: list[float] | None, array: np.ndarray | None) -> _PerSbm:
        """Eqs. (1)-(2) per SBM: numpy for a large graph, the list loop for a small one."""
        all_v: list[Values] = []
        all_vh: list[Values] = []
        best: list[float] = []
        for sbm, get in zip(self.sbms, self._gathers, strict=True):
            if get.vector and array is not None:
                pfs = _take(array, get.pf_index)
                rels = pfs if get.releaser is None else _take(array, get.releaser_index)
                va, vha = dbm_values_array(sbm.graph, pfs, rels, get.crisp)
                best.append(float(va.max()))
                all_v.append(va)
                all_vh.append(vha)
            else:
                pf = get.pf(sig)
                releaser = pf if get.releaser is None else get.releaser(sig)
                v, vh = dbm_values(sbm.graph, pf, releaser)
                best.append(max(v, default=0.0))
                all_v.append(v)
                all_vh.append(vh)
        return all_v, all_vh, best


class _Bound:
    """An :class:`Evaluator` bound to one percept layout: the signals' slots, and the slots
    of the simple signals' percepts (the ``raw`` of :mod:`ethobt.engine.unrolled`)."""

    def __init__(self, batch: BoundBatch, layout: PerceptLayout, signals: Sequence[Expression]):
        self.batch = batch
        self.layout = layout
        #: the closures of :mod:`ethobt.engine.unrolled`, reading the vector's list by slot
        self.fns = tuple(signals[k].bind(layout.index) for k in closure_signals(signals))
        keys = simple_keys(signals)
        self._raw = _picker(layout.slots(keys))
        self._small = len(layout) <= 4 * len(keys)  # read from a list, else from the array

    def raw(self, vector: PerceptVector) -> tuple[float, ...]:
        """The values of the simple signals' percepts (``raw`` of :mod:`ethobt.engine.unrolled`)."""
        if vector._list is not None or self._small:
            return self._raw(vector.as_list())
        return self._raw(vector.data)
