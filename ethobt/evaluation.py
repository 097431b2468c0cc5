"""Eqs. (1)-(5) of the ASM paper for a whole task, compiled once and evaluated per tick.

Speed (docs/performance.md): expressions are compiled once; the signals of a tick
are one :class:`~ethobt.expr.signals.ExpressionBatch` (numpy for many simple
comparisons); each SBM's PF and releaser values are gathered by index in C; large
DBM graphs use the vectorised :func:`~ethobt.motivation.dbm_values_array` (many
small SBMs together, as one disjoint union), small ones the list loop of
:func:`~ethobt.motivation.dbm_values`.
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from ethobt.expr.compiler import compile_expression
from ethobt.expr.signals import ExpressionBatch
from ethobt.motivation import (
    DbmGraph,
    dbm_values,
    dbm_values_array,
    disjoint_union,
    pays_to_vectorise,
    sbm_value,
    select_dbm,
    select_sbm,
)
from ethobt.spec import Task, dbm_children
from ethobt.world import Percepts


@dataclass(frozen=True)
class CompiledSbm:
    name: str
    graph: DbmGraph
    dbm_names: tuple[str, ...]
    dbm_aps: tuple[str, ...]
    pf: tuple[int, ...]  # signal index of each DBM's PF
    releaser: tuple[int, ...]  # signal index of each DBM's releaser
    perception: tuple[int, ...]  # signal indices summed in eq. (5)
    drives: tuple[str, ...]
    effect_gain: float
    goal: int | None
    terminal: bool
    explore: str | None


_Pick = Callable[[Any], tuple[float, ...]]
#: One SBM's values: a list, or an array where numpy computed them (see :class:`Evaluation`).
_Values = list[float] | np.ndarray
#: Per SBM: V (eq. (1)), V̂ (eq. (2)) and max V.
_PerSbm = tuple[list[_Values], list[_Values], list[float]]


def _picker(keys: Sequence[int] | Sequence[str]) -> _Pick:
    """``values -> tuple(values[k] for k in keys)``, done in C by ``itemgetter``."""
    if len(keys) > 1:
        return operator.itemgetter(*keys)
    if keys:
        only = keys[0]
        return lambda values: (values[only],)
    return lambda values: ()


@dataclass(frozen=True)
class _Gathers:
    """How one SBM reads the tick's signals, prepared once."""

    pf: _Pick
    releaser: _Pick | None  # None: every releaser is the DBM's own PF
    perception: _Pick
    drives: _Pick
    vector: bool  # a large graph: numpy arrays of its PF and releaser values
    pf_index: np.ndarray
    releaser_index: np.ndarray

    @classmethod
    def of(cls, sbm: CompiledSbm) -> _Gathers:
        return cls(
            _picker(sbm.pf),
            None if sbm.releaser == sbm.pf else _picker(sbm.releaser),
            _picker(sbm.perception),
            _picker(sbm.drives),
            pays_to_vectorise(sbm.graph),
            np.array(sbm.pf, dtype=np.intp),
            np.array(sbm.releaser, dtype=np.intp),
        )


@dataclass(frozen=True)
class _Union:
    """Every SBM's DBMs as one disjoint union: one pass of eqs. (1)-(2) per tick."""

    graph: DbmGraph
    bounds: list[tuple[int, int]]
    vector: bool  # numpy; else the list loop over the union
    pf: _Pick
    releaser: _Pick
    pf_index: np.ndarray
    releaser_index: np.ndarray
    starts: np.ndarray  # where each SBM with DBMs starts, for the max of eq. (5)
    filled: list[int]  # those SBMs

    @classmethod
    def of(cls, sbms: Sequence[CompiledSbm]) -> _Union | None:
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
        return cls(
            graph,
            bounds,
            vector,
            _picker(pf),
            _picker(releaser),
            np.array(pf, dtype=np.intp),
            np.array(releaser, dtype=np.intp),
            np.array([bounds[j][0] for j in filled], dtype=np.intp),
            filled,
        )

    def values(self, sig: list[float] | None, array: np.ndarray | None) -> _PerSbm:
        """Per SBM: V, V̂ and max V (0 for an SBM without DBMs)."""
        bounds = self.bounds
        if array is None:
            v, vh = dbm_values(self.graph, self.pf(sig), self.releaser(sig))
            per_v: list[_Values] = [v[a:b] for a, b in bounds]
            best = [max(v[a:b], default=0.0) for a, b in bounds]
            return per_v, [vh[a:b] for a, b in bounds], best
        va, vha = dbm_values_array(self.graph, array[self.pf_index], array[self.releaser_index])
        best = [0.0] * len(bounds)
        for j, m in zip(self.filled, np.maximum.reduceat(va, self.starts).tolist(), strict=True):
            best[j] = m
        return [va[a:b] for a, b in bounds], [vha[a:b] for a, b in bounds], best


class Evaluation:
    """Values of eqs. (1)-(5) for one set of percepts and the selection of eq. (4).

    ``signals`` (every PF and releaser, by signal index), ``dbm_values`` (V of eq. (1),
    per SBM) and ``dbm_passed`` (V̂ of eq. (2), per SBM) are lists of floats. Where
    numpy computed them they are kept as arrays and converted on first access, so a
    tick that only acts on the selection builds no per-DBM lists.
    """

    __slots__ = ("_signals", "sbm_values", "_v", "_vh", "_lists", "sbm", "dbm")

    def __init__(
        self,
        signals: _Values,
        sbm_values: list[float],
        dbm_values: list[_Values],
        dbm_passed: list[_Values],
        sbm: int,
        dbm: int | None,
    ):
        self._signals = signals
        self.sbm_values = sbm_values
        self._v, self._vh = dbm_values, dbm_passed
        self._lists = False
        self.sbm = sbm
        self.dbm = dbm

    @property
    def signals(self) -> list[float]:
        values = self._signals
        if isinstance(values, np.ndarray):
            values = self._signals = values.tolist()
        return values

    @property
    def dbm_values(self) -> list[list[float]]:
        return self._as_lists()[0]

    @property
    def dbm_passed(self) -> list[list[float]]:
        return self._as_lists()[1]

    def signal(self, index: int) -> float:
        """One signal's value, without building the list of all of them."""
        return float(self._signals[index])

    def _as_lists(self) -> tuple[list[list[float]], list[list[float]]]:
        if not self._lists:
            self._v = [x.tolist() if isinstance(x, np.ndarray) else x for x in self._v]
            self._vh = [x.tolist() if isinstance(x, np.ndarray) else x for x in self._vh]
            self._lists = True
        return self._v, self._vh  # type: ignore[return-value]

    def _fields(self) -> tuple[object, ...]:
        return (self.signals, self.sbm_values, self.dbm_values, self.dbm_passed, self.sbm, self.dbm)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Evaluation) and self._fields() == other._fields()

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        names = ("signals", "sbm_values", "dbm_values", "dbm_passed", "sbm", "dbm")
        shown = ", ".join(f"{n}={v!r}" for n, v in zip(names, self._fields(), strict=True))
        return f"Evaluation({shown})"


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
        self._gathers = [_Gathers.of(sbm) for sbm in self.sbms]
        self._union = _Union.of(self.sbms)
        if self._union is not None:
            self._arrays = self._union.vector
            lists = not self._union.vector
        else:
            self._arrays = any(g.vector for g in self._gathers)
            lists = not all(g.vector for g in self._gathers)
        #: whether a tick reads the signals as a list (list-loop SBMs, SBM perception)
        self._lists_read = lists or any(sbm.perception for sbm in self.sbms)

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
        array: np.ndarray | None = None
        sig: list[float] | None = None
        if self._arrays:
            array = self._batch.array(percepts)
            if self._lists_read:
                sig = array.tolist()
        else:
            sig = self._batch.values(percepts)
        if self._union is not None:
            all_v, all_vh, best = self._union.values(sig, array)
        else:
            all_v, all_vh, best = self._sbm_by_sbm(sig, array)
        sbm_vals = [
            sbm_value(get.drives(levels), get.perception(sig), sbm.effect_gain, (m,))
            for sbm, get, m in zip(self.sbms, self._gathers, best, strict=True)
        ]
        chosen = select_sbm(sbm_vals)
        dbm = select_dbm(self.sbms[chosen].graph, all_v[chosen])
        signals = sig if sig is not None else cast(np.ndarray, array)
        return Evaluation(signals, sbm_vals, all_v, all_vh, chosen, dbm)

    def _sbm_by_sbm(self, sig: list[float] | None, array: np.ndarray | None) -> _PerSbm:
        """Eqs. (1)-(2) per SBM: numpy for a large graph, the list loop for a small one."""
        all_v: list[_Values] = []
        all_vh: list[_Values] = []
        best: list[float] = []
        for sbm, get in zip(self.sbms, self._gathers, strict=True):
            if get.vector and array is not None:
                va, vha = dbm_values_array(
                    sbm.graph, array[get.pf_index], array[get.releaser_index]
                )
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
