"""All signals (perception filters and releasers) of one tick, evaluated as one batch.

Many PFs have the shape ``percept OP number``; with enough of them, one C-level
gather of their percepts and one numpy comparison per operator replace the
closures (docs/performance.md). The values always equal calling each expression.
A batch bound to a :class:`~ethobt.dsl.world.PerceptLayout` (:meth:`ExpressionBatch.bind`)
reads a :class:`~ethobt.dsl.world.PerceptVector` by slot instead of by name.
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Iterable, Sequence

import numpy as np

from ethobt.dsl.expr.compiler import Expression, MissingPerceptError
from ethobt.dsl.world import PerceptLayout, Percepts, PerceptVector

_UFUNCS: dict[str, np.ufunc] = {
    "<": np.less,
    "<=": np.less_equal,
    ">": np.greater,
    ">=": np.greater_equal,
    "==": np.equal,
    "!=": np.not_equal,
}


#: a slice of all rows or columns, or an index array
_Index = slice | np.ndarray


class ExpressionBatch:
    """Many expressions evaluated on the same percepts: all signals of one interpreter tick.

    With at least :attr:`VECTOR_MIN` expressions of the simple shape ``percept OP number``
    (or a bare percept), those are evaluated with numpy: one C-level gather of their percepts,
    one comparison per operator. The rest run their closures. The values equal calling each
    expression; on any problem (a missing or non-numeric percept) every expression is called
    in turn, so the error is the one that expression raises.
    """

    VECTOR_MIN = 32

    def __init__(self, expressions: Sequence[Expression]):
        self.expressions = tuple(expressions)
        simple = [(i, e.simple) for i, e in enumerate(self.expressions) if e.simple is not None]
        if len(simple) < self.VECTOR_MIN:
            simple = []
        vectorised = {i for i, _ in simple}
        self._closures = [(i, e) for i, e in enumerate(self.expressions) if i not in vectorised]
        self._fns = [e._fn for e in self.expressions]
        keys = [form[0] for _, form in simple]
        self._keys = tuple(keys)
        self._count = len(keys)
        self._gather: Callable[[Percepts], tuple[float, ...]] | None = (
            operator.itemgetter(*keys) if len(keys) > 1 else None
        )
        #: (rows of the output, columns of the gathered percepts, comparison or None, limits)
        self._groups: list[tuple[_Index, _Index, np.ufunc | None, np.ndarray]] = []
        by_op: dict[str | None, list[int]] = {}
        for k, (_, form) in enumerate(simple):
            by_op.setdefault(form[1], []).append(k)
        whole = len(by_op) == 1 and len(simple) == len(self.expressions)
        for op, members in by_op.items():
            rows = slice(None) if whole else np.array([simple[k][0] for k in members])
            cols = slice(None) if len(by_op) == 1 else np.array(members)
            limits = np.array([simple[k][1][2] for k in members])
            self._groups.append((rows, cols, None if op is None else _UFUNCS[op], limits))

    def array(self, percepts: Percepts) -> np.ndarray:
        """Every expression's value, as a float array in the given order."""
        if self._gather is None:
            return np.array([e(percepts) for e in self.expressions], dtype=float)
        try:
            raw = np.fromiter(self._gather(percepts), dtype=float, count=self._count)
        except (KeyError, TypeError, ValueError, OverflowError):
            return np.array([e(percepts) for e in self.expressions], dtype=float)
        return self._combine(raw, percepts)

    def _combine(self, raw: np.ndarray, percepts: Percepts) -> np.ndarray:
        """Every value, from the gathered simple percepts ``raw`` and the other closures."""
        out = np.empty(len(self.expressions))
        for rows, cols, compare, limits in self._groups:
            got = raw[cols]
            out[rows] = got if compare is None else compare(got, limits)
        for i, e in self._closures:
            out[i] = e(percepts)
        return out

    def values(self, percepts: Percepts) -> list[float]:
        """Every expression's value, as a list in the given order."""
        if self._gather is not None:
            values: list[float] = self.array(percepts).tolist()
            return values
        try:  # the closures directly; on any error the Expression raises its own message
            return [float(fn(percepts)) for fn in self._fns]
        except Exception:
            return [e(percepts) for e in self.expressions]

    def bind(self, layout: PerceptLayout) -> BoundBatch:
        """This batch reading vectors of ``layout``; :class:`MissingPerceptError` (of the
        first expression concerned) if the layout lacks a percept some expression reads."""
        return BoundBatch(self, layout)


class BoundBatch:
    """An :class:`ExpressionBatch` for the vectors of one layout: the slots are looked up once.

    The simple expressions of a vectorised batch are one fancy index of the vector's array;
    everything else runs the closures on a dict of just the percepts the expressions read.
    """

    def __init__(self, batch: ExpressionBatch, layout: PerceptLayout):
        for e in batch.expressions:
            for name in sorted(e.names):
                if name not in layout.index:
                    raise MissingPerceptError(e.source, name)
        self.batch = batch
        self.layout = layout
        slots = layout.slots(batch._keys)
        #: None where the simple expressions read the whole vector in order
        self._index = None if slots == tuple(range(len(layout))) else np.array(slots, np.intp)
        self.mapping = percept_reader(layout, (e for _, e in batch._closures))
        """The percepts the closures read, as a dict."""

    def array(self, vector: PerceptVector) -> np.ndarray:
        """Every expression's value, as :meth:`ExpressionBatch.array` gives it."""
        batch = self.batch
        if batch._gather is None:
            return batch.array(self.mapping(vector))
        raw = vector.as_array()
        raw = raw if self._index is None else raw[self._index]
        return batch._combine(raw, self.mapping(vector))

    def values(self, vector: PerceptVector) -> list[float]:
        """Every expression's value, as :meth:`ExpressionBatch.values` gives it."""
        if self.batch._gather is not None:
            values: list[float] = self.array(vector).tolist()
            return values
        return self.batch.values(self.mapping(vector))


def percept_reader(
    layout: PerceptLayout, expressions: Iterable[Expression]
) -> Callable[[PerceptVector], dict[str, float | bool]]:
    """``vector -> {name: value}`` for just the percepts these expressions read: what their
    closures need, made in one C-level gather of the slots."""
    names = sorted({n for e in expressions for n in e.names})
    if not names:
        return lambda vector: {}
    if len(names) == 1:
        name, slot = names[0], layout.index[names[0]]
        return lambda vector: {name: vector.as_list()[slot]}
    gather = operator.itemgetter(*layout.slots(names))
    return lambda vector: dict(zip(names, gather(vector.as_list()), strict=True))
