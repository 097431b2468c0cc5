"""All signals (perception filters and releasers) of one tick, evaluated as one batch.

Many PFs have the shape ``percept OP number``; with enough of them, one C-level
gather of their percepts and one numpy comparison per operator replace the
closures (docs/performance.md). The values always equal calling each expression.
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ethobt.expr.compiler import Expression
from ethobt.world import Percepts

_UFUNCS: dict[str, Callable[[Any, Any], Any]] = {
    "<": np.less,
    "<=": np.less_equal,
    ">": np.greater,
    ">=": np.greater_equal,
    "==": np.equal,
    "!=": np.not_equal,
}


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
        self._count = len(keys)
        self._gather: Callable[[Percepts], Any] | None = (
            operator.itemgetter(*keys) if len(keys) > 1 else None
        )
        self._groups: list[tuple[Any, Any, Callable[[Any, Any], Any] | None, Any]] = []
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
