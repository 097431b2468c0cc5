"""The safe expression compiler of docs/dsl.md ("Expressions"): semantics, folding, rejection."""

from __future__ import annotations

import math

import pytest

from ethobt.dsl.expr.compiler import (
    MAX_DEPTH,
    MAX_SOURCE_LENGTH,
    ExpressionError,
    ExpressionRuntimeError,
    MissingPerceptError,
    compile_expression,
)

P = {
    "box.seen": True,
    "box.dist": 0.2,
    "box.bearing": 30.0,
    "goal.seen": False,
    "goal.bearing": 5.0,
    "battery.level": 0.75,
    "box_in_goal": False,
    "x": 2.0,
    "y": -3.0,
}


def ev(source: str) -> float:
    return compile_expression(source)(P)


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        ("x + y", -1.0),
        ("x - y", 5.0),
        ("x * y", -6.0),
        ("y / x", -1.5),
        ("-x", -2.0),
        ("+y", -3.0),
        ("1 - battery.level", 0.25),
        ("x + y * 2", -4.0),
        ("(x + y) * 2", -2.0),
        ("box.seen + box.seen", 2.0),
        ("abs(y)", 3.0),
        ("min(x, y)", -3.0),
        ("min(x, y, -7, 4)", -7.0),
        ("max(x, y)", 2.0),
        ("max(x, y, 1.5)", 2.0),
        ("clip(x, 0, 1)", 1.0),
        ("clip(y, 0, 1)", 0.0),
        ("clip(battery.level, 0, 1)", 0.75),
        ("step(x)", 1.0),
        ("step(y)", 0.0),
        ("step(0)", 0.0),
    ],
)
def test_arithmetic_and_functions(source: str, expected: float) -> None:
    assert ev(source) == pytest.approx(expected)


@pytest.mark.parametrize(
    ("x", "lo", "hi", "expected"),
    [
        (-1.0, 0.0, 2.0, 0.0),
        (0.5, 0.0, 2.0, 0.25),
        (1.5, 0.0, 2.0, 0.75),
        (3.0, 0.0, 2.0, 1.0),
        (3.0, 2.0, 0.0, 0.0),  # lo > hi ramps down
        (0.5, 2.0, 0.0, 0.75),
        (-1.0, 2.0, 0.0, 1.0),
        (0.9, 1.0, 1.0, 0.0),  # lo == hi is a step at lo
        (1.0, 1.0, 1.0, 1.0),
    ],
)
def test_ramp(x: float, lo: float, hi: float, expected: float) -> None:
    assert compile_expression(f"ramp(v, {lo}, {hi})")({"v": x}) == pytest.approx(expected)


def test_bell() -> None:
    bell = compile_expression("bell(v, 1, 0.5)")
    assert bell({"v": 1.0}) == 1.0
    assert bell({"v": 1.5}) == pytest.approx(math.exp(-1.0))
    assert bell({"v": 0.0}) == pytest.approx(math.exp(-4.0))


def test_fuzzy_and_or_not() -> None:
    deg = compile_expression("a and b")
    assert deg({"a": 0.3, "b": 0.8}) == 0.3
    assert deg({"a": 0.9, "b": 0.4}) == 0.4
    assert compile_expression("a or b")({"a": 0.3, "b": 0.8}) == 0.8
    assert compile_expression("a and b and c")({"a": 0.5, "b": 0.7, "c": 0.2}) == 0.2
    assert compile_expression("a or b or c")({"a": 0.5, "b": 0.7, "c": 0.2}) == 0.7
    neg = compile_expression("not a")
    assert neg({"a": 0.3}) == 0.0  # crisp: any positive degree holds
    assert neg({"a": 0.0}) == 1.0
    assert neg({"a": -0.5}) == 1.0
    assert ev("not box.seen and not goal.seen") == 0.0
    assert ev("not goal.seen and not box_in_goal") == 1.0


def test_bools_count_as_one_and_zero() -> None:
    assert ev("box.seen") == 1.0
    assert isinstance(ev("box.seen"), float)
    assert ev("goal.seen") == 0.0
    assert ev("box.seen * 3") == 3.0
    assert ev("true + True") == 2.0
    assert ev("false or False") == 0.0


def test_comparisons_and_chains() -> None:
    assert ev("x < 3") == 1.0
    assert ev("x <= 2") == 1.0
    assert ev("x > 2") == 0.0
    assert ev("x >= 2.5") == 0.0
    assert ev("x == 2") == 1.0
    assert ev("x != 2") == 0.0
    assert ev("y < x") == 1.0
    between = compile_expression("0 < v < 1")
    assert [between({"v": v}) for v in (-0.5, 0.0, 0.5, 1.0, 2.0)] == [0, 0, 1, 0, 0]
    assert ev("y < 0 <= x < 3 != x") == 1.0
    assert ev("y < 0 <= x < 2") == 0.0


def test_paper_perception_filters() -> None:
    close = compile_expression(
        "box.seen and box.dist <= 0.25 and abs(box.bearing - goal.bearing) > 10"
    )
    assert close(P) == 1.0
    assert close({**P, "box.bearing": 10.0}) == 0.0
    assert close({**P, "box.dist": 0.3}) == 0.0
    assert close({**P, "box.seen": False}) == 0.0


def test_conditional_expression() -> None:
    cond = compile_expression("x * 2 if c else -1")
    assert cond({"x": 3.0, "c": True}) == 6.0
    assert cond({"x": 3.0, "c": 0.0}) == -1.0
    assert cond({"x": 3.0, "c": -0.2}) == -1.0  # "holds" means > 0, as for `not`
    folded = compile_expression("a if 1 else b")
    assert folded.names == frozenset({"a"})
    assert folded({"a": 4.0}) == 4.0
    assert compile_expression("a if 0 else 2.5").constant == 2.5
    with pytest.raises(ExpressionError, match="subscript"):
        compile_expression("a if 1 else b[0]")  # the dead branch is still validated


def test_constant_folding() -> None:
    assert compile_expression("1 - 0.25 * 2").constant == 0.5
    assert compile_expression("max(0.1, min(0.7, 0.4)) + abs(-1)").constant == pytest.approx(1.4)
    assert compile_expression("ramp(0.5, 0, 2) and true").constant == 0.25
    assert compile_expression("0 < 0.5 < 1").constant == 1.0
    assert compile_expression(0.3).constant == 0.3
    assert compile_expression(2).constant == 2.0
    assert compile_expression(True).constant == 1.0
    assert compile_expression(False)({}) == 0.0
    assert compile_expression("1 - battery.level").constant is None
    assert compile_expression("0.3")({}) == 0.3


def test_names_collection() -> None:
    expr = compile_expression("box.seen and box.dist <= 0.25 or robot.pose.x > step(docked)")
    assert expr.names == frozenset({"box.seen", "box.dist", "robot.pose.x", "docked"})
    assert compile_expression("true and not false").names == frozenset()
    assert compile_expression("a\n  and (b\n  or c)  # comment").names == frozenset("abc")


def test_missing_percept_message() -> None:
    expr = compile_expression("box.dist > 0.25")
    with pytest.raises(MissingPerceptError) as info:
        expr({"box.seen": True})
    assert str(info.value) == (
        "expression 'box.dist > 0.25' needs percept 'box.dist', which the world did not report"
    )
    assert info.value.percept == "box.dist"
    # Every operand is evaluated, so a missing percept is reported even behind a false guard.
    with pytest.raises(MissingPerceptError, match="'box.dist'"):
        compile_expression("box.seen and box.dist > 0.25")({"box.seen": False})


def test_division_by_zero() -> None:
    expr = compile_expression("a / b")
    assert expr({"a": 1.0, "b": 4.0}) == 0.25
    with pytest.raises(ExpressionRuntimeError, match=r"expression 'a / b' failed .*b=0\.0"):
        expr({"a": 1.0, "b": 0.0})
    with pytest.raises(ExpressionRuntimeError, match="division by zero"):
        compile_expression("bell(a, 0, b)")({"a": 1.0, "b": 0.0})
    with pytest.raises(ExpressionError, match="constant subexpression fails") as info:
        compile_expression("x + 1 / (2 - 2)")
    assert info.value.offset == 4


@pytest.mark.parametrize(
    ("source", "fragment", "offset"),
    [
        ("__import__('os')", "function '__import__' is not allowed (allowed: abs, atan2, bell", 0),
        ("x + eval('1')", "function 'eval' is not allowed (allowed: abs, atan2, bell, clip", 4),
        ("os.system('ls')", "function 'os.system' is not allowed", 0),
        ("x + box[0]", "subscript is not allowed", 4),
        ("(lambda: 1)", "lambda is not allowed", 1),
        ("max([v for v in x], 1)", "list comprehension is not allowed", 4),
        ("x == 'on'", "string literal is not allowed", 5),
        ("abs(x).real", "attribute access on a call is not allowed", 0),
        ("clip(x, lo=0, hi=1)", "keyword arguments are not allowed in clip()", 8),
        ("clip(x, 0)", "clip() takes 3 arguments, got 2", 0),
        ("y + min(x)", "min() takes at least 2 arguments, got 1", 4),
        ("abs(x, y)", "abs() takes 1 argument, got 2", 0),
        ("box.dist ** 2", "operator '**' is not allowed", 9),
        ("x % 2", "operator '%' is not allowed", 2),
        ("x // 2", "operator '//' is not allowed", 2),
        ("x & y", "operator '&' is not allowed", 2),
        ("~x", "operator '~' is not allowed", 0),
        ("x is not None", "operator 'is not' is not allowed", 2),
        ("x in y", "operator 'in' is not allowed", 2),
        ("(y := 3)", "assignment expression ':=' is not allowed", 1),
        ("f'{x}'", "f-string is not allowed", 0),
        ("x + None", "constant None is not allowed", 4),
        ("1j", "complex number is not allowed", 0),
        ("max(*x)", "starred arguments are not allowed in max()", 4),
        ("(abs)(x)(y)", "calling a call is not allowed", 0),
        ("x, y", "tuple is not allowed", 0),
        ("(yield)", "yield is not allowed", 1),
        ("[1][0].x", "attribute access on subscript", 0),
        ("x +", "invalid expression syntax: invalid syntax", 3),
        ("(x", "invalid expression syntax: '(' was never closed", 0),
        ("é + $", "invalid expression syntax", 4),  # offsets count characters, not bytes
        ("é + x ** 2", "operator '**'", 6),
        ("a and\n  b ** 2", "operator '**'", 10),  # multi-line: absolute offset
        ("a\r\n + b[1]", "subscript", 6),
        ("", "expression is empty", 0),
        ("a\0", "null character", 1),
        ("1e999", "is not finite", 0),
    ],
)
def test_rejected_constructs(source: str, fragment: str, offset: int) -> None:
    with pytest.raises(ExpressionError) as info:
        compile_expression(source)
    assert fragment in info.value.message
    assert info.value.offset == offset
    assert isinstance(info.value, ValueError)


def test_bounds_on_length_and_depth() -> None:
    with pytest.raises(ExpressionError, match="too long") as info:
        compile_expression("x + " * 600 + "x")
    assert info.value.offset == MAX_SOURCE_LENGTH
    with pytest.raises(ExpressionError, match="nested too deeply") as info:
        compile_expression("-" * (MAX_DEPTH + 5) + "x")
    assert info.value.offset == MAX_DEPTH
    assert compile_expression("-" * (MAX_DEPTH - 1) + "x")({"x": 1.0}) == -1.0
    with pytest.raises(ExpressionError, match="nested"):
        compile_expression("(" * 300 + "1" + ")" * 300)


def test_non_scalar_and_non_finite_inputs() -> None:
    with pytest.raises(ExpressionError, match="not NoneType"):
        compile_expression(None)  # type: ignore[arg-type]
    with pytest.raises(ExpressionError, match="not finite"):
        compile_expression(float("nan"))


def test_non_numeric_percept_is_a_runtime_error() -> None:
    with pytest.raises(ExpressionRuntimeError, match="numbers or booleans"):
        compile_expression("x + 1")({"x": "far"})  # type: ignore[dict-item]


def test_expressions_compare_by_source() -> None:
    assert compile_expression("x + 1") == compile_expression("x + 1")
    assert hash(compile_expression("x + 1")) == hash(compile_expression("x + 1"))
    assert "x + 1" in repr(compile_expression("x + 1"))


def test_wrap_brings_bearing_differences_into_half_open_range() -> None:
    expr = compile_expression("wrap(box.bearing - goal.bearing)")
    assert expr({"box.bearing": 170.0, "goal.bearing": -170.0}) == pytest.approx(-20.0)
    assert expr({"box.bearing": -170.0, "goal.bearing": 170.0}) == pytest.approx(20.0)
    assert expr({"box.bearing": 90.0, "goal.bearing": -90.0}) == pytest.approx(180.0)
    assert expr({"box.bearing": 5.0, "goal.bearing": 1.0}) == pytest.approx(4.0)


def test_geometry_functions_take_and_give_degrees() -> None:
    # bearing to the arena centre from (1, 1) facing +x: -135 degrees
    bearing = compile_expression("wrap(atan2(0 - robot.y, 0 - robot.x) - robot.heading)")
    assert bearing({"robot.x": 1.0, "robot.y": 1.0, "robot.heading": 0.0}) == -135.0
    assert compile_expression("hypot(3, 4)").constant == 5.0
    assert compile_expression("sqrt(x)")({"x": 9.0}) == 3.0
    assert abs(compile_expression("sin(30) + cos(60)").constant - 1.0) < 1e-12
    assert compile_expression("sign(x)")({"x": -2.0}) == -1.0


def test_square_root_of_a_negative_percept_is_a_runtime_error() -> None:
    with pytest.raises(ExpressionRuntimeError, match="square root"):
        compile_expression("sqrt(x)")({"x": -1.0})


def test_dunder_attribute_chains_are_not_percept_names() -> None:
    with pytest.raises(ExpressionError, match="not a percept name"):
        compile_expression("robot.__class__.__bases__")
