"""YAML traps that an expression falls into, and the one error that says how to quote it.

An unquoted expression inside a flow mapping is cut at its first comma: YAML reads
``{value: ramp(0.6 - a.level, 0, 0.3)}`` as three keys, and pydantic then reports three
errors that never mention quoting. Braces around an expression (``done: {x >= 1}``) make a
mapping of it. Where the errors of a line come from such a trap, they become one error that
shows the quoted form (docs/common-mistakes.md).
"""

from __future__ import annotations

import json
import re

from ethobt.base.errors import TaskFileError

#: ``key: {...}`` as a whole block-mapping value, with an optional comment after it
_BRACED = re.compile(r"^(\s*-?\s*)([\w.]+):\s*(\{)([^{}:]*)\}\s*(#.*)?$")


def _flow_spans(line: str) -> list[tuple[int, int]]:
    """(start, end) of each outermost ``{...}`` of a line, outside quotes and comments."""
    spans, depth, start, quote = [], 0, 0, ""
    for i, ch in enumerate(line):
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch == "#" and (i == 0 or line[i - 1] == " "):
            break
        elif ch == "{":
            start = i if depth == 0 else start
            depth += 1
        elif ch == "}" and depth:
            depth -= 1
            if depth == 0:
                spans.append((start, i))
    return spans


def _cut_at_comma(line: str) -> tuple[int, str] | None:
    """An unquoted value of a flow mapping with a comma inside its parentheses: its column
    (0-based) and the quoting hint."""
    for start, end in _flow_spans(line):
        inner = line[start + 1 : end]
        for match in re.finditer(r"([\w.]+):\s+(?![\"'])", inner):
            expr = _parenthesised(inner[match.end() :])
            if expr is not None:
                quoted = f"{match.group(1)}: {json.dumps(expr)}"
                return start + 1 + match.end(), (
                    "YAML ended this expression at its first comma (inside {...} a comma ends "
                    f"an unquoted value): quote the expression: {quoted}"
                )
    return None


def _parenthesised(rest: str) -> str | None:
    """The value at the start of ``rest`` (up to a comma outside parentheses), if a comma
    lies inside its parentheses: what YAML cut in two."""
    depth, comma = 0, False
    for i, ch in enumerate(rest):
        depth += {"(": 1, ")": -1}.get(ch, 0)
        if ch == "," and depth > 0:
            comma = True
        elif ch == "," and depth <= 0:
            return rest[:i].strip() if comma else None
    return rest.strip() if comma else None


def _braced(line: str) -> tuple[int, str] | None:
    """``key: {expression}``: braces make a mapping of an expression."""
    match = _BRACED.match(line)
    if match is None or not match.group(4).strip():
        return None
    expr = " ".join(match.group(4).split())
    return match.start(3), (
        "YAML reads {...} as a mapping, not an expression: leave the braces out, and quote "
        f"the expression: {match.group(2)}: {json.dumps(expr)}"
    )


def explain_traps(text: str, errors: list[TaskFileError]) -> list[TaskFileError]:
    """``errors`` with those of each line that fell into a YAML trap replaced by one error
    naming the trap and the quoted form; the others as they are, in order."""
    lines = text.splitlines()
    out: list[TaskFileError] = []
    explained: set[int] = set()
    for err in errors:
        line = lines[err.line - 1] if 0 < err.line <= len(lines) else ""
        trap = _cut_at_comma(line) or _braced(line)
        if trap is None:
            out.append(err)
        elif err.line not in explained:
            explained.add(err.line)
            out.append(TaskFileError(err.path, err.line, trap[0] + 1, trap[1]))
    return out
