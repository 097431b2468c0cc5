"""Where a parsed node sits in an expression's source text, for the compiler's error offsets.

:func:`ast.parse` reports 1-based lines and UTF-8 byte columns of the text the compiler parses,
which is the source wrapped in ``(`` ... ``\\n)`` (so that a YAML block scalar may span lines);
:class:`SourceText` turns them into 0-based character offsets in the source itself, the
``offset`` of every :class:`~ethobt.dsl.expr.compiler.ExpressionError`.
"""

from __future__ import annotations

import ast
import re
from typing import Protocol

from ethobt.dsl.expr.library import OPERATOR_TEXT

#: where Python's parser breaks lines: after \r\n, a lone \r, or \n
_LINE_ENDS = re.compile(r"(?<=\r\n)|(?<=\r)(?!\n)|(?<=\n)")


class Located(Protocol):
    """A parsed node with its position (an expression, or a call's keyword argument)."""

    @property
    def lineno(self) -> int: ...

    @property
    def col_offset(self) -> int: ...

    @property
    def end_lineno(self) -> int | None: ...

    @property
    def end_col_offset(self) -> int | None: ...


class SourceText:
    """An expression's source split into lines, to place parser positions in it."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.lines: list[tuple[int, str]] = []  # (offset of the line's start, the line)
        pos = 0
        for line in _LINE_ENDS.split(source):
            self.lines.append((pos, line))
            pos += len(line)

    def absolute(self, lineno: int, col: int, utf8: bool = False) -> int:
        """0-based offset in the source of a parser position (line 1 has the added '(')."""
        if lineno > len(self.lines):  # the added closing line
            return len(self.source)
        start, line = self.lines[lineno - 1]
        if lineno == 1:
            line = "(" + line
        if utf8:  # ast columns count UTF-8 bytes
            col = len(line.encode()[:col].decode(errors="ignore"))
        return start + max(min(col, len(line)) - (lineno == 1), 0)

    def offset(self, node: Located) -> int:
        return self.absolute(node.lineno, node.col_offset, utf8=True)

    def end(self, node: Located) -> int:
        lineno, col = node.end_lineno, node.end_col_offset
        if lineno is None or col is None:  # only nodes made by hand lack an end
            return self.offset(node)
        return self.absolute(lineno, col, utf8=True)

    def op_offset(self, left: Located, right: Located, op: ast.AST, fallback: Located) -> int:
        """Offset of an operator token between two operands (ast does not record it)."""
        lo, hi = self.end(left), self.offset(right)
        found = self.source.find(OPERATOR_TEXT[type(op)], lo, hi)
        return found if found >= 0 else self.offset(fallback)
