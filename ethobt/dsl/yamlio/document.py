"""A composed task file: its nodes turned into plain data, and any location turned into a
1-based line and column (the positions every error message of :mod:`ethobt.dsl.loading` carries).

:mod:`ethobt.dsl.yamlio.reader` reads and composes the file; :mod:`ethobt.dsl.yamlio.edit`
writes back into it.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TypeAlias, TypeGuard

import yaml

from ethobt.base.errors import TaskFileError

MAX_ALIAS_NODES = 100_000
MAX_DEPTH = 100
MAX_INT_DIGITS = 64  # longer integers are refused before Python converts them
CORE_TAG_PREFIX = "tag:yaml.org,2002:"
CORE_TAGS = frozenset(
    f"{CORE_TAG_PREFIX}{name}" for name in ("str", "int", "float", "bool", "null", "map", "seq")
)
LINE_BREAK = re.compile("\r\n|[\n\r\x85\u2028\u2029]")  # the breaks ruamel counts lines by
Node = yaml.Node  # a ScalarNode, SequenceNode or MappingNode
#: a YAML scalar as plain data, and a whole document as plain data (what pydantic reads)
Scalar: TypeAlias = str | int | float | bool | None
Plain: TypeAlias = Scalar | list["Plain"] | dict[Scalar, "Plain"]
#: a path into the document: mapping keys and sequence indices (a pydantic error's ``loc``)
Loc = Sequence[Scalar]
MERGE_TAG = f"{CORE_TAG_PREFIX}merge"
#: The tag of an unquoted date: composed by the fast path, refused as a value by ``plain()``.
IMPLICIT_TIMESTAMP_TAG = "ethobt:implicit-timestamp"


class UnusualYaml(Exception):
    """The fast path saw something only the ruamel path can report faithfully: a duplicate
    key, a non-core explicit tag, a scalar its tag cannot read, nesting beyond MAX_DEPTH."""


def is_container(node: object) -> TypeGuard[yaml.CollectionNode]:
    return isinstance(node, yaml.MappingNode | yaml.SequenceNode)


class YamlDocument:
    """A loaded task file: its exact text, composed nodes (with marks) and its sha256 digest."""

    def __init__(self, path: Path, text: str, root: Node, digest: str, bom: bool = False) -> None:
        self.path = path
        self.text = text  # without the byte-order mark, if the file had one (``bom``)
        self.root = root
        self.digest = digest
        self.bom = bom
        self._items: dict[int, dict[Scalar, tuple[Node, Node, bool]]] = {}
        self._merging: set[int] = set()  # mappings whose merge keys are being followed

    # --- plain data ------------------------------------------------------------------------
    def plain(self, *, max_alias_nodes: int = MAX_ALIAS_NODES) -> Plain:
        """Deep copy of the document as builtin dict/list/str/int/float/bool/None (for pydantic).

        Aliases are expanded; the nodes produced by re-expanding already-visited containers are
        counted and bounded by ``max_alias_nodes`` (billion-laughs protection); the error points
        at the outermost alias being expanded (an alias is positioned at its anchor). Nesting
        deeper than ``MAX_DEPTH`` (also through aliases), non-scalar keys and values that are not
        plain data (unquoted dates) are positioned errors. A self-referencing alias
        (``a: &a [*a]``) gives None in place of the cycle, as ruamel.yaml does.
        """
        seen: set[int] = set()
        on_path: set[int] = set()
        expanded = 0

        def convert(
            node: Node, loc: tuple[Scalar, ...], alias: tuple[Scalar, ...] | None
        ) -> Plain:
            nonlocal expanded
            if len(loc) > MAX_DEPTH:
                if alias is None and id(node) not in seen:
                    raise UnusualYaml  # nested in the text: ruamel reports it at the node
                raise self.error(loc[:1], f"nesting deeper than {MAX_DEPTH} levels")
            container = is_container(node)
            if container:
                if node.tag not in CORE_TAGS:
                    raise UnusualYaml
                if id(node) in on_path:
                    return None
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
            on_path.add(id(node))
            out: Plain
            if isinstance(node, yaml.MappingNode):
                out = {
                    key: convert(value, (*loc, key), alias)
                    for key, (_, value, _) in self._mapping(node, loc).items()
                }
            else:
                out = [convert(v, (*loc, i), alias) for i, v in enumerate(node.value)]
            on_path.discard(id(node))
            return out

        return convert(self.root, (), None)

    def _mapping(self, node: Node, loc: Loc = ()) -> dict[Scalar, tuple[Node, Node, bool]]:
        """key -> (key node, value node, merged?) with ``<<`` merges expanded (own keys first)."""
        cached = self._items.get(id(node))
        if cached is not None:
            return cached
        own: dict[Scalar, tuple[Node, Node, bool]] = {}
        merges: list[Node] = []
        for key_node, value_node in node.value:
            if key_node.tag == MERGE_TAG:
                merges.extend(value_node.value if is_sequence(value_node) else [value_node])
                continue
            key = self._key(key_node, loc)
            if key in own:
                raise UnusualYaml  # a duplicate key
            own[key] = (key_node, value_node, False)
        self._merging.add(id(node))
        try:
            for source in merges:
                if not isinstance(source, yaml.MappingNode):
                    raise self.error(loc, "a merge key '<<' needs a mapping or a list of mappings")
                if id(source) in self._merging:
                    raise self._at(
                        source, "a merge key '<<' merges a mapping into itself (a cycle)"
                    )
                for key, (key_node, value_node, _) in self._mapping(source, loc).items():
                    own.setdefault(key, (key_node, value_node, True))
        finally:
            self._merging.discard(id(node))
        self._items[id(node)] = own
        return own

    def _key(self, node: Node, loc: Loc) -> Scalar:
        if not isinstance(node, yaml.ScalarNode):
            kind = "CommentedKeySeq" if is_sequence(node) else "CommentedKeyMap"
            raise self._at(node, f"mapping keys must be plain scalars, not {kind}")
        return self._scalar(node, loc, key=True)

    def _scalar(self, node: Node, loc: Loc, *, key: bool = False) -> Scalar:
        tag, value = node.tag, str(node.value)
        try:
            if tag == f"{CORE_TAG_PREFIX}str":
                return value
            if tag == f"{CORE_TAG_PREFIX}null":
                return None
            if tag == f"{CORE_TAG_PREFIX}bool":
                return {"true": True, "false": False}[value.lower()]
            if tag == f"{CORE_TAG_PREFIX}int":
                if len(value) > MAX_INT_DIGITS:
                    raise self._at(
                        node, f"integer of {len(value)} digits (the limit is {MAX_INT_DIGITS})"
                    )
                return parse_int(value)
            if tag == f"{CORE_TAG_PREFIX}float":
                return parse_float(value)
        except (KeyError, ValueError):
            raise UnusualYaml from None
        if tag != IMPLICIT_TIMESTAMP_TAG or not isinstance(node, yaml.ScalarNode):
            raise UnusualYaml  # an explicit non-core tag
        stamp = yaml.SafeLoader("").construct_yaml_timestamp(node)
        message = f"unquoted date or time {stamp.isoformat()}: quote it to use it as text"
        raise self.error(loc, message, key=key)

    def _at(self, node: Node, message: str) -> TaskFileError:
        return TaskFileError(
            self.path, node.start_mark.line + 1, node.start_mark.column + 1, message
        )

    # --- positions -------------------------------------------------------------------------
    def node_at(self, loc: Loc) -> Node | None:
        """The node at ``loc`` (mapping keys and sequence indices), or None if it is missing."""
        node = self.root
        for part in loc:
            hit = self._child(node, part)
            if hit is None:
                return None
            node = hit[0]
        return node

    def key_node(self, loc: Loc) -> Node | None:
        """The key node of the mapping entry at ``loc`` (non-empty), or None."""
        parent = self.node_at(loc[:-1])
        if not isinstance(parent, yaml.MappingNode):
            return None
        hit = self._mapping(parent).get(loc[-1])
        return None if hit is None or hit[2] else hit[0]

    def position(self, loc: Loc, *, key: bool = False) -> tuple[int, int]:
        """1-based (line, col) of the value at ``loc`` (a pydantic error loc), or of its key.

        Parts of ``loc`` that name nothing in the document (pydantic's union-member names, a
        missing field) are skipped; if the last part names nothing, the result is the start of
        the deepest node reached (a mapping's first key, a sequence's first item).
        """
        node = self.root
        pos = _start(node) or (0, 0)
        tail_missing = False
        for i, part in enumerate(loc):
            hit = self._child(node, part)
            if hit is None:
                tail_missing = True
                continue
            node, value_pos, key_pos = hit
            pos = key_pos if key and i == len(loc) - 1 else value_pos
            tail_missing = False
        if tail_missing:
            pos = _start(node) or pos
        return pos[0] + 1, pos[1] + 1

    def _child(
        self, node: Node, part: Scalar
    ) -> tuple[Node, tuple[int, int], tuple[int, int]] | None:
        """(child, 0-based value position, 0-based key position) of ``node[part]``, or None."""
        if isinstance(node, yaml.MappingNode):
            hit = self._mapping(node).get(part)
            if hit is None:
                return None
            key_node, value_node, merged = hit
            if merged:  # merged (<<) keys are positioned at the mapping that merges them
                fallback = _start(node) or (0, 0)
                return value_node, fallback, fallback
            return value_node, _mark(value_node), _mark(key_node)
        if is_sequence(node) and isinstance(part, int) and not isinstance(part, bool):
            if not -len(node.value) <= part < len(node.value):
                return None
            item = node.value[part]
            return item, _mark(item), _mark(item)
        return None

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
        lines = LINE_BREAK.split(self.text)
        if not 0 < line <= len(lines):
            return 0
        rest = lines[line - 1][col - 1 :]
        if not rest or rest[0] in "|>":
            return 0
        shift = offset + (1 if rest[0] in "'\"" else 0)
        return shift if shift < len(rest) else 0


def is_sequence(node: object) -> TypeGuard[yaml.SequenceNode]:
    return isinstance(node, yaml.SequenceNode)


def _mark(node: Node) -> tuple[int, int]:
    return node.start_mark.line, node.start_mark.column


def _start(node: Node) -> tuple[int, int] | None:
    """0-based start of a mapping or sequence (its first key or item; '{'/'[' in flow style)."""
    return _mark(node) if is_container(node) else None


def parse_int(text: str) -> int:
    body = text.replace("_", "")
    sign = -1 if body.startswith("-") else 1
    body = body.lstrip("+-")
    if body[:2].lower() in ("0x", "0o", "0b"):
        return sign * int(body, 0)
    return sign * int(body, 10)


def parse_float(text: str) -> float:
    low = text.replace("_", "").lower()
    if low.lstrip("+-") == ".inf":
        return -math.inf if low.startswith("-") else math.inf
    if low == ".nan":
        return math.nan
    return float(low)
