"""What an expression may use: its functions, operator tables and the closures it compiles to.

The compiler in :mod:`ethobt.dsl.expr.compiler` checks a parsed expression against these tables and
builds its value out of these closures; nothing here sees user text. ``step`` is the STEP
function of eq. (3) of the ASM paper; ``and``/``or`` are the fuzzy min/max of docs/dsl.md.
"""

from __future__ import annotations

import ast
import math
import operator
from collections.abc import Callable
from typing import Any

from ethobt.dsl.world import Percepts, wrap_degrees

#: A compiled (sub)expression: percepts -> value (a percept's own value for a bare percept,
#: which may be a bool: it counts as 1/0).
Fn = Callable[[Percepts], float]
#: A binary operator or function of the language, and a comparison.
Binary = Callable[[float, float], float]
Comparison = Callable[[float, float], bool]
#: ``(percept, operator, number)`` of an expression ``percept OP number``; operator None for a
#: bare percept. See :attr:`ethobt.dsl.expr.compiler.Expression.simple`.
Simple = tuple[str, str | None, float]


def _clip(x: float, lo: float, hi: float) -> float:
    return max(lo, min(x, hi))


def _ramp(x: float, lo: float, hi: float) -> float:
    if lo == hi:
        return 1.0 if x >= lo else 0.0
    t = (x - lo) / (hi - lo)
    return 0.0 if t <= 0.0 else 1.0 if t >= 1.0 else t


def _bell(x: float, centre: float, width: float) -> float:
    t = (x - centre) / width
    return math.exp(-t * t)


def _step(x: float) -> float:
    """Eq. (3) of the ASM paper: STEP(x) = 1 if x > 0 else 0."""
    return 1.0 if x > 0 else 0.0


def _sqrt(x: float) -> float:
    if x < 0:
        raise ArithmeticError(f"square root of the negative number {x}")
    return math.sqrt(x)


def _atan2(y: float, x: float) -> float:
    """Direction of (x, y) in degrees, counter-clockwise from +x, in (-180, 180]."""
    return wrap_degrees(math.degrees(math.atan2(y, x)))


def _sin(deg: float) -> float:
    return math.sin(math.radians(deg))


def _cos(deg: float) -> float:
    return math.cos(math.radians(deg))


def _sign(x: float) -> float:
    return 1.0 if x > 0 else -1.0 if x < 0 else 0.0


#: name -> (implementation, minimum arity, maximum arity or None for "any", what it gives).
#: Angles are degrees, as bearings and headings are.
FUNCTION_TABLE: dict[str, tuple[Callable[..., float], int, int | None, str]] = {
    "abs": (abs, 1, 1, "abs(x): |x|"),
    "atan2": (_atan2, 2, 2, "atan2(y, x): direction of (x, y) in degrees, in (-180, 180]"),
    "bell": (_bell, 3, 3, "bell(x, centre, width): exp(-((x - centre) / width)^2)"),
    "clip": (_clip, 3, 3, "clip(x, lo, hi): max(lo, min(x, hi))"),
    "cos": (_cos, 1, 1, "cos(a): cosine of an angle in degrees"),
    "hypot": (math.hypot, 2, 2, "hypot(x, y): sqrt(x^2 + y^2)"),
    "max": (max, 2, None, "max(a, b, ...): the largest"),
    "min": (min, 2, None, "min(a, b, ...): the smallest"),
    "ramp": (_ramp, 3, 3, "ramp(x, lo, hi): 0 at or below lo, 1 at or above hi, linear between"),
    "sign": (_sign, 1, 1, "sign(x): 1, 0 or -1"),
    "sin": (_sin, 1, 1, "sin(a): sine of an angle in degrees"),
    "sqrt": (_sqrt, 1, 1, "sqrt(x): square root (x >= 0)"),
    "step": (_step, 1, 1, "step(x): 1 if x > 0 else 0 (eq. (3) of the ASM paper)"),
    "wrap": (wrap_degrees, 1, 1, "wrap(a): an angle in degrees wrapped into (-180, 180]"),
}
FUNCTIONS: dict[str, tuple[Callable[..., float], int, int | None]] = {
    name: (impl, lo, hi) for name, (impl, lo, hi, _) in FUNCTION_TABLE.items()
}
ALLOWED_FUNCTIONS = ", ".join(sorted(FUNCTIONS))

BINARY_OPERATORS: dict[type[ast.operator], Binary] = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
}
COMPARISONS: dict[type[ast.cmpop], Comparison] = {
    ast.Lt: operator.lt,
    ast.LtE: operator.le,
    ast.Gt: operator.gt,
    ast.GtE: operator.ge,
    ast.Eq: operator.eq,
    ast.NotEq: operator.ne,
}
OPERATOR_TEXT: dict[type[ast.AST], str] = {
    ast.Pow: "**",
    ast.Mod: "%",
    ast.FloorDiv: "//",
    ast.MatMult: "@",
    ast.LShift: "<<",
    ast.RShift: ">>",
    ast.BitOr: "|",
    ast.BitXor: "^",
    ast.BitAnd: "&",
    ast.Is: "is",
    ast.IsNot: "is",
    ast.In: "in",
    ast.NotIn: "not",
}
OPERATOR_SHOWN = {ast.IsNot: "is not", ast.NotIn: "not in"}
CONSTRUCTS: dict[type[ast.AST], str] = {
    ast.Subscript: "subscript",
    ast.Lambda: "lambda",
    ast.ListComp: "list comprehension",
    ast.SetComp: "set comprehension",
    ast.DictComp: "dict comprehension",
    ast.GeneratorExp: "generator expression",
    ast.List: "list",
    ast.Tuple: "tuple",
    ast.Set: "set",
    ast.Dict: "dict",
    ast.JoinedStr: "f-string",
    ast.NamedExpr: "assignment expression ':='",
    ast.Await: "await",
    ast.Yield: "yield",
    ast.YieldFrom: "yield from",
    ast.Call: "a call",
}
YAML_CONSTANTS = {"true": 1.0, "false": 0.0}


def const_fn(value: float) -> Fn:
    return lambda p: value


#: Comparison -> (its text, the text with the operands swapped).
SIMPLE_COMPARISONS: dict[type[ast.cmpop], tuple[str, str]] = {
    ast.Lt: ("<", ">"),
    ast.LtE: ("<=", ">="),
    ast.Gt: (">", "<"),
    ast.GtE: (">=", "<="),
    ast.Eq: ("==", "=="),
    ast.NotEq: ("!=", "!="),
}


def simple_form(node: ast.expr, dotted: Callable[[ast.expr], str | None]) -> Simple | None:
    """``(percept, op, number)`` of an already checked ``percept OP number`` or bare percept."""

    def number(n: ast.expr) -> float | None:
        if isinstance(n, ast.UnaryOp) and isinstance(n.op, ast.USub | ast.UAdd):
            inner = number(n.operand)
            return None if inner is None else (-inner if isinstance(n.op, ast.USub) else inner)
        if isinstance(n, ast.Constant) and isinstance(n.value, bool | int | float):
            return float(n.value)
        if isinstance(n, ast.Name) and n.id in YAML_CONSTANTS:
            return YAML_CONSTANTS[n.id]
        return None

    def percept(n: ast.expr) -> str | None:
        if isinstance(n, ast.Name) and n.id in YAML_CONSTANTS:
            return None
        return dotted(n) if isinstance(n, ast.Name | ast.Attribute) else None

    name = percept(node)
    if name is not None:
        return name, None, 0.0
    if not isinstance(node, ast.Compare) or len(node.ops) != 1:
        return None
    op, swapped = SIMPLE_COMPARISONS[type(node.ops[0])]
    left, right = node.left, node.comparators[0]
    if (name := percept(left)) is not None and (value := number(right)) is not None:
        return name, op, value
    if (name := percept(right)) is not None and (value := number(left)) is not None:
        return name, swapped, value
    return None


def comparison_closure(name: str | int, op: str | None, value: float) -> Fn:
    """The closure of ``name OP value`` with the percept read and compared inline (``name``
    is a slot number for closures that read a percept vector, see ``Expression.bind``)."""
    key: Any = name
    if op == "<":
        return lambda p: 1.0 if p[key] < value else 0.0
    if op == "<=":
        return lambda p: 1.0 if p[key] <= value else 0.0
    if op == ">":
        return lambda p: 1.0 if p[key] > value else 0.0
    if op == ">=":
        return lambda p: 1.0 if p[key] >= value else 0.0
    if op == "==":
        return lambda p: 1.0 if p[key] == value else 0.0
    return lambda p: 1.0 if p[key] != value else 0.0


def fuzzy_and(a: Fn, b: Fn) -> Fn:
    def fn(p: Percepts) -> float:
        x, y = a(p), b(p)
        return x if x <= y else y

    return fn


def fuzzy_or(a: Fn, b: Fn) -> Fn:
    def fn(p: Percepts) -> float:
        x, y = a(p), b(p)
        return x if x >= y else y

    return fn


def pairwise(impl: Binary, a: Fn, b: Fn) -> Fn:
    return lambda p: impl(a(p), b(p))


def chain(fns: list[Fn], ops: list[Comparison]) -> Fn:
    """A chained comparison ``a < b < c``: every operand is evaluated once, left to right."""
    pairs = list(zip(ops, fns[1:], strict=True))
    first = fns[0]

    def fn(p: Percepts) -> float:
        left = first(p)
        result = 1.0
        for op, f in pairs:
            right = f(p)
            if not op(left, right):
                result = 0.0
            left = right
        return result

    return fn
