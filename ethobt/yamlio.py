"""Task-file YAML loading with 1-based line/column positions for every error.

ruamel.yaml round-trip mode keeps the comments, key order and layout of the file in
``YamlDocument.data``, so learned nodes can later be written back into the same document.
Loading is defensive: explicit tags other than the YAML core ones are refused while composing
(before anything is constructed), alias expansion and nesting depth are bounded, and the file
size is checked before it is read.
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import date
from pathlib import Path
from typing import Any

from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap, CommentedSeq, TaggedScalar
from ruamel.yaml.composer import Composer, MaxDepthExceededError
from ruamel.yaml.error import MarkedYAMLError, YAMLError
from ruamel.yaml.reader import ReaderError
from ruamel.yaml.scalarbool import ScalarBoolean

MAX_BYTES = 1_000_000
MAX_ALIAS_NODES = 100_000
MAX_DEPTH = 100
CORE_TAGS = frozenset(
    f"tag:yaml.org,2002:{name}" for name in ("str", "int", "float", "bool", "null", "map", "seq")
)
_LINE_BREAK = re.compile("\r\n|[\n\r\x85\u2028\u2029]")  # the breaks ruamel counts lines by

Loc = Sequence[str | int]


class TaskFileError(Exception):
    """One positioned, user-facing error: ``str(e) == f"{path}:{line}:{col}: {message}"``."""

    def __init__(self, path: Path, line: int, col: int, message: str) -> None:
        super().__init__(f"{path}:{line}:{col}: {message}")
        self.path = path
        self.line = line
        self.col = col
        self.message = message


class _CoreTagComposer(Composer):
    """Composer that refuses explicit tags outside the YAML core schema, at the tag itself."""

    def compose_node(self, parent: Any, index: Any) -> Any:
        event = self.parser.peek_event()
        tag = getattr(event, "ctag", None)
        if tag is not None and str(tag) != "!" and str(tag) not in CORE_TAGS:
            shown = f"{tag.handle}{tag.suffix}" if tag.handle else str(tag)
            raise MarkedYAMLError(
                problem=f"tag '{shown}' is not allowed (only !!str !!int !!float !!bool "
                "!!null !!map !!seq)",
                problem_mark=event.start_mark,
            )
        return super().compose_node(parent, index)


def _one_line(text: str) -> str:
    return " ".join(text.split())


@dataclass
class YamlDocument:
    """A loaded task file: its exact text, ruamel round-trip tree and the digest of its bytes."""

    path: Path
    text: str
    data: Any
    digest: str

    def plain(self, *, max_alias_nodes: int = MAX_ALIAS_NODES) -> Any:
        """Deep copy of ``data`` as builtin dict/list/str/int/float/bool/None (for pydantic).

        Aliases are expanded; the nodes produced by re-expanding already-visited containers are
        counted and bounded by ``max_alias_nodes`` (billion-laughs protection); the error points
        at the outermost alias being expanded (ruamel positions an alias at its anchor). Nesting
        deeper than ``MAX_DEPTH`` (also through aliases), non-scalar keys and values that are not
        plain data (unquoted dates) are positioned errors. ruamel loads a self-referencing alias
        (``a: &a [*a]``) with None in place of the cycle, so the result is always a tree.
        """
        seen: set[int] = set()
        expanded = 0

        def convert(
            node: Any, loc: tuple[str | int, ...], alias: tuple[str | int, ...] | None
        ) -> Any:
            nonlocal expanded
            if len(loc) > MAX_DEPTH:
                raise self.error(loc[:1], f"nesting deeper than {MAX_DEPTH} levels")
            container = isinstance(node, CommentedMap | CommentedSeq)
            if container:
                if alias is None and id(node) in seen:
                    alias = loc
                seen.add(id(node))
            if alias is not None:
                expanded += 1
                if expanded > max_alias_nodes:
                    raise self.error(
                        alias,
                        f"alias expansion exceeds {max_alias_nodes} nodes (possible alias bomb)",
                    )
            if not container:
                return self._scalar(node, loc)
            if isinstance(node, CommentedMap):
                return {
                    self._scalar(k, (*loc, k), key=True): convert(v, (*loc, k), alias)
                    for k, v in node.items()
                }
            return [convert(v, (*loc, i), alias) for i, v in enumerate(node)]

        return convert(self.data, (), None)

    def _scalar(self, node: Any, loc: tuple[str | int, ...], *, key: bool = False) -> Any:
        if node is None:
            return None
        if isinstance(node, bool | ScalarBoolean):
            return bool(node)
        if isinstance(node, int):
            return int(node)
        if isinstance(node, float):
            return float(node)
        if isinstance(node, str):
            return str(node)
        if isinstance(node, TaggedScalar) and str(node.tag) == "tag:yaml.org,2002:str":
            return str(node.value)
        if key:
            message = f"mapping keys must be plain scalars, not {type(node).__name__}"
        elif isinstance(node, date):
            message = f"unquoted date or time {node.isoformat()}: quote it to use it as text"
        else:
            message = f"unsupported value of type {type(node).__name__}"
        raise self.error(loc, message, key=key)

    def position(self, loc: Loc, *, key: bool = False) -> tuple[int, int]:
        """1-based (line, col) of the value at ``loc`` (a pydantic error loc), or of its key.

        Parts of ``loc`` that name nothing in the document (pydantic's union-member names, a
        missing field) are skipped; if the last part names nothing, the result is the start of
        the deepest node reached (a mapping's first key, a sequence's first item).
        """
        node = self.data
        pos = _start(node) or (0, 0)
        tail_missing = False
        for i, part in enumerate(loc):
            hit = _child(node, part)
            if hit is None:
                tail_missing = True
                continue
            node, value_pos, key_pos = hit
            pos = key_pos if key and i == len(loc) - 1 else value_pos
            tail_missing = False
        if tail_missing:
            pos = _start(node) or pos
        return pos[0] + 1, pos[1] + 1

    def error(self, loc: Loc, message: str, *, key: bool = False, offset: int = 0) -> TaskFileError:
        """Positioned error at ``loc``; ``offset`` is a character offset inside the scalar.

        The offset moves the column within a single-line plain or quoted scalar (past the opening
        quote; escapes are not accounted for). In block or multi-line scalars it is ignored and
        the error points at the scalar's start.
        """
        line, col = self.position(loc, key=key)
        if offset:
            col += self._offset_shift(line, col, offset)
        return TaskFileError(self.path, line, col, message)

    def _offset_shift(self, line: int, col: int, offset: int) -> int:
        lines = _LINE_BREAK.split(self.text)
        if not 0 < line <= len(lines):
            return 0
        rest = lines[line - 1][col - 1 :]
        if not rest or rest[0] in "|>":
            return 0
        shift = offset + (1 if rest[0] in "'\"" else 0)
        return shift if shift < len(rest) else 0


def _start(node: Any) -> tuple[int, int] | None:
    """0-based start of a mapping or sequence (its first key or item; '{'/'[' in flow style)."""
    if isinstance(node, CommentedMap | CommentedSeq) and node.lc.line is not None:
        return node.lc.line, node.lc.col
    return None


def _child(node: Any, part: str | int) -> tuple[Any, tuple[int, int], tuple[int, int]] | None:
    """(child, 0-based value position, 0-based key position) of ``node[part]``, or None."""
    if isinstance(node, CommentedMap):
        if part not in node:
            return None
        fallback = _start(node) or (0, 0)
        try:
            value_pos, key_pos = node.lc.value(part), node.lc.key(part)
        except (KeyError, IndexError, TypeError):  # merged (<<) keys carry no positions
            value_pos = key_pos = fallback
        return node[part], tuple(value_pos), tuple(key_pos)
    if isinstance(node, CommentedSeq) and isinstance(part, int) and not isinstance(part, bool):
        if not -len(node) <= part < len(node):
            return None
        item_pos = tuple(node.lc.item(part % len(node)))
        return node[part], item_pos, item_pos
    return None


def _read_bounded(path: Path, max_bytes: int) -> bytes:
    """The file's bytes; its size is checked before reading (and the read itself is bounded)."""
    try:
        size = path.stat().st_size
        if size > max_bytes:
            raise TaskFileError(
                path, 1, 1, f"file is {size} bytes, larger than the {max_bytes}-byte limit"
            )
        with path.open("rb") as handle:
            raw = handle.read(max_bytes + 1)
    except FileNotFoundError:
        raise TaskFileError(path, 1, 1, "file not found") from None
    except OSError as exc:
        raise TaskFileError(path, 1, 1, f"cannot read file: {exc.strerror or exc}") from None
    if len(raw) > max_bytes:
        raise TaskFileError(
            path, 1, 1, f"file is over {max_bytes} bytes, larger than the {max_bytes}-byte limit"
        )
    return raw


def _decode(path: Path, raw: bytes) -> str:
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        before = raw[: exc.start]
        line = before.count(b"\n") + 1
        col = len(before[before.rfind(b"\n") + 1 :].decode("utf-8", "replace")) + 1
        raise TaskFileError(
            path, line, col, f"file is not valid UTF-8 (byte 0x{raw[exc.start]:02x}: {exc.reason})"
        ) from None


def _parse(path: Path, text: str) -> Any:
    """The ruamel round-trip tree of ``text``; every YAML problem becomes a TaskFileError."""
    yaml = YAML(typ="rt", pure=True)
    yaml.Composer = _CoreTagComposer
    yaml.max_depth = MAX_DEPTH
    try:
        return yaml.load(text)
    except MaxDepthExceededError as exc:
        mark = exc.problem_mark
        raise TaskFileError(
            path, mark.line + 1, mark.column + 1, f"nesting deeper than {MAX_DEPTH} levels"
        ) from None
    except MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        message = _one_line(exc.problem or exc.context or "invalid YAML")
        if exc.context and exc.problem and exc.context_mark is not None:
            cm = exc.context_mark
            message += f" ({_one_line(exc.context)} at line {cm.line + 1}, column {cm.column + 1})"
        line, col = (mark.line + 1, mark.column + 1) if mark is not None else (1, 1)
        raise TaskFileError(path, line, col, message) from None
    except ReaderError as exc:
        before = _LINE_BREAK.split(text[: exc.position])
        char = f"#x{exc.character:04x}" if isinstance(exc.character, int) else repr(exc.character)
        raise TaskFileError(
            path, len(before), len(before[-1]) + 1, f"{exc.reason} (character {char})"
        ) from None
    except YAMLError as exc:
        raise TaskFileError(path, 1, 1, _one_line(str(exc))) from None
    except RecursionError:
        raise TaskFileError(path, 1, 1, "the document is nested too deeply") from None


def load_yaml(path: Path, *, max_bytes: int = MAX_BYTES) -> YamlDocument:
    """Load a task file; the top level must be a mapping. Raises TaskFileError only."""
    path = Path(path)
    raw = _read_bounded(path, max_bytes)
    text = _decode(path, raw)
    data = _parse(path, text)
    if data is None:
        raise TaskFileError(path, 1, 1, "file is empty: expected a mapping of task keys")
    if not isinstance(data, CommentedMap):
        found = "a list" if isinstance(data, CommentedSeq) else "a single value"
        raise TaskFileError(path, 1, 1, f"the top level must be a mapping of keys, found {found}")
    document = YamlDocument(path, text, data, hashlib.sha256(raw).hexdigest())
    document.plain()  # refuse alias bombs, recursion and non-plain values at load time
    return document
