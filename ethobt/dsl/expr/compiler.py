"""Safe compiler for perception-filter and drive expressions (docs/dsl.md, "Expressions").

An expression is a small subset of Python expression syntax. The source is parsed once
with :func:`ast.parse`, every node is checked against a whitelist, and the tree is compiled
into nested closures; user text is never passed to ``eval``/``exec``/``compile``.

Allowed: numeric and boolean literals (``true``/``false`` as well as ``True``/``False``),
dotted percept names (``target.dist``: the whole dotted string is the percept key),
``and or not``, comparisons (chains too), ``+ - * /``, unary ``+ -``, ``x if c else y`` and
the functions of :data:`ethobt.dsl.expr.library.FUNCTION_TABLE` (``abs min max clip ramp bell step
wrap sqrt hypot atan2 sin cos sign``; angles in degrees).

Semantics. Every value is a float; booleans count as 1.0/0.0. A perception filter's value is
a degree of match, active when positive (the STEP of eq. (3) of the ASM paper), so:

- ``a and b`` = min(a, b); ``a or b`` = max(a, b). Every operand is evaluated (no
  short-circuit), so every named percept must be reported, whatever the values.
- ``not a`` = 1.0 if a <= 0 else 0.0 (crisp); comparisons give 1.0 or 0.0.
- ``x if c else y`` takes ``x`` when c > 0 (the same notion of "holds" as ``not``).
- ``clip(x, lo, hi)`` = max(lo, min(x, hi)); ``step(x)`` = 1.0 if x > 0 else 0.0 (eq. (3)).
- ``ramp(x, lo, hi)``: 0 at or below lo, 1 at or above hi, linear between; with lo > hi it
  ramps down (1 at or below hi, 0 at or above lo); with lo == hi it is 1.0 if x >= lo.
- ``bell(x, centre, width)`` = exp(-((x - centre) / width)^2).
- ``wrap(a)``: an angle in degrees wrapped into (-180, 180], for differences of bearings.
- ``atan2(y, x)``: the direction of (x, y) in degrees; ``sin``/``cos`` take degrees;
  ``sqrt`` of a negative number is a run-time error.

Subtrees of literals are folded at compile time (:attr:`Expression.constant`). Errors:
:class:`ExpressionError` at compile time with the 0-based character offset of the offending
construct; :class:`ExpressionRuntimeError` (and :class:`MissingPerceptError`) at run time.
"""

from __future__ import annotations

import ast
import math
import operator
from collections.abc import Mapping
from dataclasses import dataclass, field

from ethobt.base.errors import EthobtError
from ethobt.dsl.expr.library import (
    ALLOWED_FUNCTIONS,
    BINARY_OPERATORS,
    COMPARISONS,
    CONSTRUCTS,
    FUNCTIONS,
    OPERATOR_SHOWN,
    OPERATOR_TEXT,
    YAML_CONSTANTS,
    Comparison,
    Fn,
    Simple,
    chain,
    comparison_closure,
    const_fn,
    fuzzy_and,
    fuzzy_or,
    pairwise,
    simple_form,
)
from ethobt.dsl.expr.source import Located, SourceText
from ethobt.dsl.world import Percepts

#: Longest accepted source text (characters) and deepest accepted syntax tree.
MAX_SOURCE_LENGTH = 2000
MAX_DEPTH = 50

_NO_PERCEPTS: Percepts = {}


class ExpressionError(EthobtError, ValueError):
    """A compile-time error: the expression is not in the safe subset or not valid syntax."""

    def __init__(self, message: str, offset: int) -> None:
        super().__init__(message)
        self.message = message
        self.offset = offset


class ExpressionRuntimeError(EthobtError, RuntimeError):
    """An expression could not be evaluated on the given percepts (e.g. division by zero)."""


class MissingPerceptError(ExpressionRuntimeError):
    """The expression reads a percept that the world did not report."""

    def __init__(self, source: str, percept: str) -> None:
        super().__init__(
            f"expression {source!r} needs percept {percept!r}, which the world did not report"
        )
        self.source = source
        self.percept = percept


@dataclass(frozen=True)
class Expression:
    """A compiled expression: call it with the percepts to get its float value."""

    source: str
    names: frozenset[str]
    _fn: Fn = field(repr=False, compare=False)
    _constant: float | None = field(default=None, repr=False, compare=False)
    _simple: Simple | None = field(default=None, repr=False, compare=False)

    def __call__(self, percepts: Percepts) -> float:
        try:
            return float(self._fn(percepts))
        except KeyError as exc:
            raise MissingPerceptError(self.source, str(exc.args[0])) from None
        except ArithmeticError as exc:
            shown = ", ".join(f"{n}={percepts.get(n)!r}" for n in sorted(self.names))
            raise ExpressionRuntimeError(
                f"expression {self.source!r} failed ({exc}) with {shown or 'no percepts'}"
            ) from None
        except TypeError as exc:
            raise ExpressionRuntimeError(
                f"expression {self.source!r}: percepts must be numbers or booleans ({exc})"
            ) from None

    @property
    def constant(self) -> float | None:
        """The value if the expression reads no percepts, else None."""
        return self._constant

    def bind(self, slots: Mapping[str, int]) -> Fn:
        """The closure reading each percept by its slot in a list (``slots``: name -> index,
        a :class:`~ethobt.dsl.world.PerceptLayout`'s ``index``), compiled again from the source;
        ``KeyError`` for a percept that ``slots`` lacks. It returns the raw value, as ``_fn``."""
        if self._constant is not None or not isinstance(self.source, str):
            return self._fn
        return _Compiler(self.source, slots).compile()._fn

    @property
    def simple(self) -> Simple | None:
        """``(percept, op, number)`` if the expression is ``percept OP number`` (or a bare
        percept, op None), the shape :class:`~ethobt.dsl.expr.signals.ExpressionBatch`
        vectorises; else None."""
        return self._simple


def compile_expression(source: str | int | float | bool) -> Expression:
    """Validate and compile a YAML scalar (string, number or boolean) into an Expression."""
    if isinstance(source, bool):
        value = float(source)
        return Expression("true" if source else "false", frozenset(), const_fn(value), value)
    if isinstance(source, int | float):
        value = _finite(source, 0)
        return Expression(repr(source), frozenset(), const_fn(value), value)
    if not isinstance(source, str):
        raise ExpressionError(
            f"an expression must be a string, number or boolean, not {type(source).__name__}", 0
        )
    return _Compiler(source).compile()


def _describe(node: ast.AST) -> str:
    return CONSTRUCTS.get(type(node), type(node).__name__)


def _finite(value: float, offset: int) -> float:
    try:
        number = float(value)
    except OverflowError:
        raise ExpressionError("number is too large", offset) from None
    if not math.isfinite(number):
        raise ExpressionError(f"number {value!r} is not finite", offset)
    return number


# ---------------------------------------------------------------------------- compiler


class _Compiler(SourceText):
    """One compilation: walks the checked AST and builds closures, collecting names."""

    def __init__(self, source: str, slots: Mapping[str, int] | None = None) -> None:
        super().__init__(source)
        self.slots = slots  # percepts read by slot (Expression.bind), else by name
        self.names: set[str] = set()

    def compile(self) -> Expression:
        if len(self.source) > MAX_SOURCE_LENGTH:
            raise ExpressionError(
                f"expression is too long ({len(self.source)} characters, at most "
                f"{MAX_SOURCE_LENGTH})",
                MAX_SOURCE_LENGTH,
            )
        if not self.source.strip():
            raise ExpressionError("expression is empty", 0)
        if "\0" in self.source:
            raise ExpressionError("expression contains a null character", self.source.index("\0"))
        try:  # the parentheses let a YAML block scalar span lines and ignore indentation
            tree = ast.parse(f"({self.source}\n)", mode="eval")
        except SyntaxError as exc:
            offset = self.absolute(exc.lineno or 1, max((exc.offset or 1) - 1, 0))
            raise ExpressionError(f"invalid expression syntax: {exc.msg}", offset) from None
        except (RecursionError, MemoryError):
            raise ExpressionError(
                f"expression is nested too deeply (more than {MAX_DEPTH} levels)", 0
            ) from None
        fn, constant = self.node(tree.body, 1)
        simple = None if constant is not None else simple_form(tree.body, self.dotted)
        if simple is not None and simple[1] is not None:  # one closure instead of three
            fn = comparison_closure(self.key(simple[0]), simple[1], simple[2])
        return Expression(self.source, frozenset(self.names), fn, constant, simple)

    def fail(self, message: str, node: Located) -> ExpressionError:
        return ExpressionError(message, self.offset(node))

    def fold(self, fn: Fn, node: ast.expr) -> tuple[Fn, float | None]:
        """Evaluate a subtree that reads no percepts once, at compile time."""
        try:
            value = _finite(fn(_NO_PERCEPTS), self.offset(node))
        except ArithmeticError as exc:
            raise self.fail(f"constant subexpression fails: {exc}", node) from None
        return const_fn(value), value

    def node(self, node: ast.expr, depth: int) -> tuple[Fn, float | None]:
        """Compile one node: (closure, constant value or None)."""
        if depth > MAX_DEPTH:
            raise self.fail(f"expression is nested too deeply (more than {MAX_DEPTH} levels)", node)
        if isinstance(node, ast.Constant):
            return self.constant(node)
        if isinstance(node, ast.Name | ast.Attribute):
            return self.percept(node)
        if isinstance(node, ast.BoolOp):
            return self.boolop(node, depth)
        if isinstance(node, ast.UnaryOp):
            return self.unaryop(node, depth)
        if isinstance(node, ast.BinOp):
            return self.binop(node, depth)
        if isinstance(node, ast.Compare):
            return self.compare(node, depth)
        if isinstance(node, ast.IfExp):
            return self.ifexp(node, depth)
        if isinstance(node, ast.Call):
            return self.call(node, depth)
        raise self.fail(f"{_describe(node)} is not allowed in an expression", node)

    def constant(self, node: ast.Constant) -> tuple[Fn, float | None]:
        value = node.value
        if isinstance(value, bool | int | float):
            number = _finite(value, self.offset(node))
            return const_fn(number), number
        kinds = {str: "string literal", bytes: "bytes literal", complex: "complex number"}
        what = kinds.get(type(value), f"constant {value!r}")
        raise self.fail(f"{what} is not allowed in an expression", node)

    def dotted(self, node: ast.expr) -> str | None:
        """The dotted name of a Name or Attribute chain on a Name, else None."""
        parts: list[str] = []
        while isinstance(node, ast.Attribute):
            parts.append(node.attr)
            node = node.value
        if not isinstance(node, ast.Name):
            return None
        parts.append(node.id)
        return ".".join(reversed(parts))

    def percept(self, node: ast.Name | ast.Attribute) -> tuple[Fn, float | None]:
        if isinstance(node, ast.Name) and node.id in YAML_CONSTANTS:
            value = YAML_CONSTANTS[node.id]
            return const_fn(value), value
        name = self.dotted(node)
        if name is None:
            inner: ast.expr = node
            while isinstance(inner, ast.Attribute):
                inner = inner.value
            raise self.fail(
                f"attribute access on {_describe(inner)} is not allowed (percept names are "
                "dotted names like target.dist)",
                node,
            )
        if any(part.startswith("__") for part in name.split(".")):
            raise self.fail(f"'{name}' is not a percept name (no part may start with '__')", node)
        self.names.add(name)
        return operator.itemgetter(self.key(name)), None

    def key(self, name: str) -> str | int:
        """What a closure reads a percept by: its name, or its slot."""
        return name if self.slots is None else self.slots[name]

    def boolop(self, node: ast.BoolOp, depth: int) -> tuple[Fn, float | None]:
        parts = [self.node(v, depth + 1) for v in node.values]
        pick = fuzzy_and if isinstance(node.op, ast.And) else fuzzy_or
        fn = parts[0][0]
        for other, _ in parts[1:]:
            fn = pick(fn, other)
        if all(const is not None for _, const in parts):
            return self.fold(fn, node)
        return fn, None

    def unaryop(self, node: ast.UnaryOp, depth: int) -> tuple[Fn, float | None]:
        a, const = self.node(node.operand, depth + 1)
        fn: Fn
        if isinstance(node.op, ast.Not):
            fn = lambda p: 1.0 if a(p) <= 0 else 0.0  # noqa: E731
        elif isinstance(node.op, ast.USub):
            fn = lambda p: -a(p)  # noqa: E731
        elif isinstance(node.op, ast.UAdd):
            fn = a
        else:
            raise self.fail("operator '~' is not allowed in an expression", node)
        return self.fold(fn, node) if const is not None else (fn, None)

    def binop(self, node: ast.BinOp, depth: int) -> tuple[Fn, float | None]:
        op = BINARY_OPERATORS.get(type(node.op))
        if op is None:
            shown = OPERATOR_TEXT[type(node.op)]
            offset = self.op_offset(node.left, node.right, node.op, node)
            raise ExpressionError(f"operator '{shown}' is not allowed in an expression", offset)
        (a, ca), (b, cb) = self.node(node.left, depth + 1), self.node(node.right, depth + 1)
        fn: Fn
        if cb is not None:
            fn = lambda p: op(a(p), cb)  # noqa: E731
        else:
            fn = lambda p: op(a(p), b(p))  # noqa: E731
        return self.fold(fn, node) if ca is not None and cb is not None else (fn, None)

    def compare(self, node: ast.Compare, depth: int) -> tuple[Fn, float | None]:
        ops: list[Comparison] = []
        left: ast.expr = node.left
        for op, right in zip(node.ops, node.comparators, strict=True):
            found = COMPARISONS.get(type(op))
            if found is None:
                shown = OPERATOR_SHOWN.get(type(op), OPERATOR_TEXT[type(op)])
                offset = self.op_offset(left, right, op, node)
                raise ExpressionError(f"operator '{shown}' is not allowed in an expression", offset)
            ops.append(found)
            left = right
        parts = [self.node(n, depth + 1) for n in [node.left, *node.comparators]]
        fn: Fn
        if len(ops) == 1:
            (a, _), (b, cb), op1 = parts[0], parts[1], ops[0]
            if cb is not None:
                fn = lambda p: 1.0 if op1(a(p), cb) else 0.0  # noqa: E731
            else:
                fn = lambda p: 1.0 if op1(a(p), b(p)) else 0.0  # noqa: E731
        else:
            fns = [f for f, _ in parts]
            fn = chain(fns, ops)
        if all(const is not None for _, const in parts):
            return self.fold(fn, node)
        return fn, None

    def ifexp(self, node: ast.IfExp, depth: int) -> tuple[Fn, float | None]:
        c, cc = self.node(node.test, depth + 1)
        if cc is not None:  # a constant condition selects its branch at compile time
            live, dead = (node.body, node.orelse) if cc > 0 else (node.orelse, node.body)
            chosen = self.node(live, depth + 1)
            reads = set(self.names)
            self.node(dead, depth + 1)  # still validated, but its percepts are never read
            self.names = reads
            return chosen
        (a, _), (b, _) = self.node(node.body, depth + 1), self.node(node.orelse, depth + 1)
        return (lambda p: a(p) if c(p) > 0 else b(p)), None

    def call(self, node: ast.Call, depth: int) -> tuple[Fn, float | None]:
        name = self.dotted(node.func)
        if name is None or name not in FUNCTIONS:
            if name is None:
                message = (
                    f"calling {_describe(node.func)} is not allowed (allowed: {ALLOWED_FUNCTIONS})"
                )
            else:
                message = f"function {name!r} is not allowed (allowed: {ALLOWED_FUNCTIONS})"
            raise self.fail(message, node.func)
        impl, lo, hi = FUNCTIONS[name]
        if node.keywords:
            raise self.fail(f"keyword arguments are not allowed in {name}()", node.keywords[0])
        for arg in node.args:
            if isinstance(arg, ast.Starred):
                raise self.fail(f"starred arguments are not allowed in {name}()", arg)
        n = len(node.args)
        if n < lo or (hi is not None and n > hi):
            want = f"at least {lo}" if hi is None else str(lo)
            raise self.fail(f"{name}() takes {want} argument{'s' * (want != '1')}, got {n}", node)
        parts = [self.node(arg, depth + 1) for arg in node.args]
        fns = [f for f, _ in parts]
        fn: Fn
        if n == 1:
            (a,) = fns
            fn = lambda p: impl(a(p))  # noqa: E731
        elif n == 2 and hi == 2:
            a, b = fns
            fn = lambda p: impl(a(p), b(p))  # noqa: E731
        elif hi is None:  # min/max of any arity: a chain of binary calls
            fn = fns[0]
            for other in fns[1:]:
                fn = pairwise(impl, fn, other)
        else:
            a, b, c = fns
            fn = lambda p: impl(a(p), b(p), c(p))  # noqa: E731
        if all(const is not None for _, const in parts):
            return self.fold(fn, node)
        return fn, None
