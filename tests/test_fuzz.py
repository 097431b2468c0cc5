"""Fuzzing: >= 10,000 generated inputs, each either accepted or refused with a positioned error.

Two targets, seeded (so a failure reproduces): expressions built from random tokens (compile,
then evaluate), and task files made by mutating a valid one (delete, duplicate, insert or swap
bytes and tokens). Any other outcome (an exception that is not a positioned ethobt error, a
position outside the input, a non-float value) fails. ``python tests/test_fuzz.py [N]``
prints the tally.
"""

from __future__ import annotations

import math
import random
import sys
import tempfile
from collections import Counter
from pathlib import Path

from ethobt.dsl.expr.compiler import ExpressionError, ExpressionRuntimeError, compile_expression
from ethobt.dsl.loading import TaskValidationError, load_task
from tests.test_bad_input import GOOD

TOKENS = [
    "a",
    "b.c",
    "box.dist",
    "1",
    "0",
    "-",
    "+",
    "*",
    "/",
    "(",
    ")",
    ",",
    "<",
    ">=",
    "==",
    "!=",
    "and",
    "or",
    "not",
    "if",
    "else",
    "abs(",
    "min(",
    "max(",
    "clip(",
    "ramp(",
    "bell(",
    "step(",
    "wrap(",
    "true",
    "False",
    "1e999",
    "0.5",
    "__import__",
    "lambda",
    "[",
    "]",
    "{",
    "}",
    "'s'",
    "x.y.z",
    "**",
    "%",
    "@",
    ":",
    "=",
    "\\",
    "\x00",
    "é",
    "9" * 40,
    "nan",
    "inf",
]
PERCEPTS = {"a": 1.0, "b.c": -0.5, "box.dist": 0.3, "x.y.z": 2.0, "nan": 0.0, "inf": 1.0}
#: test_bad_input's valid task with anchors, a merge key, drives and world parameters added.
SEED_TASK = (
    GOOD.replace(
        "    dbms:\n", "    drives: [urge]\n    effect_gain: 0.1\n    dbms: &chain\n"
    ).replace("{repeat: [MOVE_F]}", "{repeat: [MOVE_F], reduces: {hunger: 0.5}}")
    + "  other:\n    <<: {drives: [hunger]}\n    dbms: *chain\n"
    + "world: {name: pbig, backend: kinematic, seed: 0, params: {motion_noise: 0.1}}\n"
    + "internal_states:\n  urge: {value: 0.3}\n"
    + "  hunger: {initial: 0.1, growth: 0.01, min: 0, max: 1}\n"
)
FRAGMENTS = [
    "&a",
    "*a",
    "<<: *a",
    "{",
    "}",
    "[",
    "]",
    ": ",
    "- ",
    "\n  ",
    "\t",
    "'",
    '"',
    "#",
    "!!str ",
    "!!python/object ",
    ".nan",
    ".inf",
    "-1e999",
    "9" * 80,
    "\ufeff",
    "\r\n",
    "\x00",
    "~",
    "2001-01-01",
    "0x1F",
    "next: approach",
    "releaser: far",
    "? ",
    "---\n",
    "...\n",
    "|\n",
]


def _grammar(rng: random.Random, depth: int = 0) -> str:
    """A well-formed expression of the DSL (operands are percepts, numbers and calls)."""
    if depth > 3 or rng.random() < 0.3:
        return rng.choice(["a", "b.c", "box.dist", "1", "0.5", "-2", "true", "x.y.z"])
    sub = [_grammar(rng, depth + 1) for _ in range(3)]
    return rng.choice(
        [
            f"({sub[0]} {rng.choice(['+', '-', '*', '/', 'and', 'or', '<', '>=', '=='])} {sub[1]})",
            f"not {sub[0]}",
            f"{rng.choice(['abs', 'step', 'wrap'])}({sub[0]})",
            f"{rng.choice(['min', 'max'])}({sub[0]}, {sub[1]})",
            f"{rng.choice(['clip', 'ramp', 'bell'])}({sub[0]}, {sub[1]}, {sub[2]})",
            f"({sub[0]} if {sub[1]} else {sub[2]})",
        ]
    )


def _expression(rng: random.Random) -> str:
    """Half well-formed expressions with one token changed, half token soup."""
    if rng.random() < 0.5:
        words = _grammar(rng).split(" ")
        if rng.random() < 0.5:
            words[rng.randrange(len(words))] = rng.choice(TOKENS)
        return " ".join(words)
    return " ".join(rng.choice(TOKENS) for _ in range(rng.randint(1, 12)))


def fuzz_expressions(count: int, seed: int = 0) -> Counter[str]:
    rng, tally = random.Random(seed), Counter[str]()
    for _ in range(count):
        source = _expression(rng)
        try:
            expr = compile_expression(source)
        except ExpressionError as err:
            assert 0 <= err.offset <= len(source), (source, err.offset)
            tally["refused at compile time"] += 1
            continue
        try:
            value = expr(PERCEPTS)
        except ExpressionRuntimeError:
            tally["refused at run time"] += 1
            continue
        assert isinstance(value, float) and not math.isnan(value), (source, value)
        tally["accepted"] += 1
    return tally


def _mutate(rng: random.Random, text: str) -> str:
    for _ in range(rng.randint(1, 4)):
        at = rng.randrange(len(text) + 1)
        kind = rng.randrange(4)
        if kind == 0:
            text = text[:at] + text[at + rng.randint(1, 12) :]
        elif kind == 1:
            text = text[:at] + rng.choice(FRAGMENTS) + text[at:]
        elif kind == 2:
            end = min(len(text), at + rng.randint(1, 30))
            text = text[:at] + text[at:end] * 2 + text[end:]
        else:
            other = rng.randrange(len(text) + 1)
            lo, hi = sorted((at, other))
            text = text[:lo] + text[hi:] + text[lo:hi]
    return text


def fuzz_task_files(count: int, seed: int = 0) -> Counter[str]:
    rng, tally = random.Random(seed), Counter[str]()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzz.yaml"
        for _ in range(count):
            text = _mutate(rng, SEED_TASK)
            raw = text.encode("utf-8", "surrogatepass")
            path.write_bytes(raw)
            lines = raw.count(b"\n") + raw.count(b"\r") + 2
            try:
                load_task(path)
            except TaskValidationError as err:
                assert err.errors, text
                for e in err.errors:
                    assert 1 <= e.line <= lines and e.col >= 1, (text, str(e))
                    assert str(e).startswith(f"{path}:{e.line}:{e.col}: "), str(e)
                tally["refused with a position"] += 1
            else:
                tally["accepted"] += 1
    return tally


def test_ten_thousand_generated_inputs_are_accepted_or_refused_with_a_position() -> None:
    expressions = fuzz_expressions(9_000)  # about 0.1 ms each
    tasks = fuzz_task_files(1_000)  # about 3 ms each
    assert sum(expressions.values()) + sum(tasks.values()) >= 10_000
    assert expressions["accepted"] and expressions["refused at compile time"]
    assert tasks["accepted"] and tasks["refused with a position"]


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 10_000
    print("expressions:", dict(fuzz_expressions(n * 9 // 10)))
    print("task files: ", dict(fuzz_task_files(n // 10)))
