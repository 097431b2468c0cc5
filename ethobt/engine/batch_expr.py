"""Expressions evaluated for N agents at once: one numpy operation per node of the syntax tree.

The batch is an array of percepts, one row per agent, in the slots of a
:class:`~ethobt.dsl.world.PerceptLayout`, held column by column (``columns[slot]`` is every
agent's value of that percept). Every operation mirrors the closure of
:mod:`ethobt.dsl.expr.compiler` element by element, so agent k's value is bitwise the value
the closure gives on agent k's percepts: ``+ - * /``, comparisons, ``abs``, ``min``/``max``
(first extreme, as Python's builtins), ``and``/``or`` (``x if x <= y else y``), ``not``,
``ramp``, ``clip``, ``step``, ``sign``, ``wrap`` (``fmod``) and ``sqrt`` are exact in IEEE
arithmetic; ``sin cos atan2 hypot bell`` call the same ``math`` functions per element,
because numpy's may round differently. Where the closure would raise (a zero divisor, the
square root of a negative number, ``wrap`` of an infinity), every agent's value is taken from
the closure instead, so the error is the expression's own. See docs/scaling.md.
"""

from __future__ import annotations

import ast
from collections.abc import Callable, Sequence
from typing import cast

import numpy as np

from ethobt.dsl.expr.compiler import Expression
from ethobt.dsl.expr.library import FUNCTIONS, YAML_CONSTANTS
from ethobt.dsl.world import PerceptLayout, PerceptVector

#: Values of the subtrees already computed on one batch of columns, by subtree: expressions
#: evaluated on the same columns share them (a ``wrap(a - b)`` that several PFs or rules
#: contain is computed once for all of them).
Memo = dict[str, np.ndarray]
#: ``(columns, memo) -> values``: one expression (or subtree) over a batch of agents.
Column = Callable[[np.ndarray, Memo], np.ndarray]

_UFUNC_OF = {
    ast.Lt: np.less,
    ast.LtE: np.less_equal,
    ast.Gt: np.greater,
    ast.GtE: np.greater_equal,
    ast.Eq: np.equal,
    ast.NotEq: np.not_equal,
}
_BINARY = {ast.Add: np.add, ast.Sub: np.subtract, ast.Mult: np.multiply}


class _ClosureNeeded(Exception):
    """The closure would raise for some agent: take every value from the closure."""


def _first_min(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.where(b < a, b, a)  # min(a, b) keeps a unless b < a


def _first_max(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.where(b > a, b, a)


def _crisp(mask: np.ndarray) -> np.ndarray:
    return mask.astype(np.float64)  # True -> 1.0, False -> 0.0 (a third of np.where's time)


def wrap_degrees(a: np.ndarray) -> np.ndarray:
    """:func:`~ethobt.dsl.world.wrap_degrees` element by element: ``fmod(a + 180, 360)``, which
    is ``s - 360``, ``s + 360`` or ``s`` itself for ``|s| < 720`` (exact by Sterbenz's lemma; the
    one sign of zero that differs, ``-360``, meets ``<= 0`` as ``fmod``'s ``-0.0`` does)."""
    shifted = a + 180.0
    lo, hi = shifted.min(initial=0.0), shifted.max(initial=0.0)  # NaN in either: fmod
    if -720.0 < lo and hi < 720.0:
        r = shifted  # each step only where some element needs it (elsewhere it is the identity)
        if hi >= 360.0:
            r = np.where(r >= 360.0, r - 360.0, r)
        if lo <= -360.0:
            r = np.where(r <= -360.0, r + 360.0, r)
    else:
        r = np.fmod(shifted, 360.0)
    out: np.ndarray = np.where(r <= 0.0, r + 360.0, r) - 180.0
    return out


def _wrap(a: np.ndarray) -> np.ndarray:
    if np.isinf(a).any():  # math.fmod raises on an infinity
        raise _ClosureNeeded
    return wrap_degrees(a)


def _ramp(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    same = lo == hi
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (x - lo) / (hi - lo)
    graded = np.where(t <= 0.0, 0.0, np.where(t >= 1.0, 1.0, t))
    return np.where(same, _crisp(x >= lo), graded)


def _sqrt(x: np.ndarray) -> np.ndarray:
    if (x < 0.0).any():
        raise _ClosureNeeded
    out: np.ndarray = np.sqrt(x)
    return out


def _vectorised(name: str) -> Callable[..., np.ndarray]:
    table: dict[str, Callable[..., np.ndarray]] = {
        "abs": np.abs,
        "clip": lambda x, lo, hi: _first_max(lo, _first_min(x, hi)),
        "ramp": _ramp,
        "step": lambda x: _crisp(x > 0.0),
        "sign": lambda x: np.where(x > 0.0, 1.0, np.where(x < 0.0, -1.0, 0.0)),
        "wrap": _wrap,
        "sqrt": _sqrt,
    }
    if name in table:
        return table[name]
    impl = FUNCTIONS[name][0]

    def per_element(*args: np.ndarray) -> np.ndarray:
        rows = zip(*(a.tolist() for a in args), strict=True)
        return np.array([impl(*row) for row in rows], dtype=float)

    return per_element


class _Builder:
    """Walks an already validated expression's syntax tree into column operations."""

    def __init__(self, slots: dict[str, int]):
        self.slots = slots

    def node(self, node: ast.expr) -> Column:
        if isinstance(node, ast.Constant):
            return _constant(float(cast(float, node.value)))
        if isinstance(node, ast.Name) and node.id in YAML_CONSTANTS:
            return _constant(YAML_CONSTANTS[node.id])
        if isinstance(node, ast.Name | ast.Attribute):
            slot = self.slots[ast.unparse(node)]
            return lambda cols, memo: cols[slot]
        return _memoised(ast.dump(node), self.compound(node))

    def compound(self, node: ast.expr) -> Column:
        if isinstance(node, ast.BoolOp):
            pick = _first_min_le if isinstance(node.op, ast.And) else _first_max_ge
            parts = [self.node(v) for v in node.values]
            return _fold_pairs(parts, pick)
        if isinstance(node, ast.UnaryOp):
            return self.unary(node)
        if isinstance(node, ast.BinOp):
            return self.binary(node)
        if isinstance(node, ast.Compare):
            return self.compare(node)
        if isinstance(node, ast.IfExp):
            c, a, b = self.node(node.test), self.node(node.body), self.node(node.orelse)
            return lambda cols, memo: np.where(c(cols, memo) > 0.0, a(cols, memo), b(cols, memo))
        if isinstance(node, ast.Call):
            name = ast.unparse(node.func)
            args = [self.node(a) for a in node.args]
            if name in ("min", "max"):
                return _fold_pairs(args, _first_min if name == "min" else _first_max)
            fn = _vectorised(name)
            return lambda cols, memo: fn(*(a(cols, memo) for a in args))
        raise TypeError(f"not a validated expression node: {ast.dump(node)}")

    def unary(self, node: ast.UnaryOp) -> Column:
        a = self.node(node.operand)
        if isinstance(node.op, ast.Not):
            return lambda cols, memo: _crisp(a(cols, memo) <= 0.0)
        if isinstance(node.op, ast.USub):
            return lambda cols, memo: -a(cols, memo)
        return a

    def binary(self, node: ast.BinOp) -> Column:
        a, b = self.node(node.left), self.node(node.right)
        if isinstance(node.op, ast.Div):

            def divide(cols: np.ndarray, memo: Memo) -> np.ndarray:
                num, den = a(cols, memo), b(cols, memo)
                if (den == 0.0).any():  # ZeroDivisionError in the closure
                    raise _ClosureNeeded
                return np.divide(num, den)

            return divide
        op = _BINARY[type(node.op)]
        return lambda cols, memo: op(a(cols, memo), b(cols, memo))

    def compare(self, node: ast.Compare) -> Column:
        parts = [self.node(n) for n in [node.left, *node.comparators]]
        ops = [_UFUNC_OF[type(op)] for op in node.ops]

        def fn(cols: np.ndarray, memo: Memo) -> np.ndarray:
            values = [p(cols, memo) for p in parts]  # every operand, left to right
            holds = ops[0](values[0], values[1])
            for k in range(1, len(ops)):
                holds = holds & ops[k](values[k], values[k + 1])
            return _crisp(holds)

        return fn


def _first_min_le(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.where(a <= b, a, b)  # fuzzy_and: x if x <= y else y


def _first_max_ge(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.where(a >= b, a, b)  # fuzzy_or: x if x >= y else y


def _constant(value: float) -> Column:
    return lambda cols, memo: np.full(cols.shape[1], value)


def _memoised(key: str, fn: Column) -> Column:
    """``fn`` computed once per memo (``key``: the subtree's structure)."""

    def cached(cols: np.ndarray, memo: Memo) -> np.ndarray:
        got = memo.get(key)
        if got is None:
            got = memo[key] = fn(cols, memo)
        return got

    return cached


def _fold_pairs(parts: Sequence[Column], pick: Callable[..., np.ndarray]) -> Column:
    def fn(cols: np.ndarray, memo: Memo) -> np.ndarray:
        out = parts[0](cols, memo)
        for p in parts[1:]:
            out = pick(out, p(cols, memo))
        return out

    return fn


class BatchExpression:
    """One compiled expression over a batch of agents' percepts (columns of one layout)."""

    def __init__(self, expression: Expression, layout: PerceptLayout):
        self.expression = expression
        self.layout = layout
        source = expression.source
        self._fn: Column | None = None
        if expression.constant is None:
            self._fn = _Builder(layout.index).node(ast.parse(f"({source}\n)", mode="eval").body)

    def __call__(
        self,
        columns: np.ndarray,
        rows: Callable[[int], PerceptVector],
        memo: Memo | None = None,
    ) -> np.ndarray:
        """Every agent's value (float64, one per column of ``columns``, not to be written to);
        ``rows(k)`` gives agent k's percepts for the closure where numpy cannot mirror it;
        ``memo``: subtrees' values shared with other expressions on the same ``columns``."""
        n = columns.shape[1]
        constant = self.expression.constant
        if self._fn is None or constant is not None:
            return np.full(n, constant)
        try:
            with np.errstate(all="ignore"):
                out = self._fn(columns, {} if memo is None else memo)
            return np.asarray(out, dtype=float) if out.shape == (n,) else np.full(n, out)
        except _ClosureNeeded:
            return np.array([self.expression(rows(k)) for k in range(n)], dtype=float)
