"""Task-file YAML: fast, defensive loading with a 1-based line/column for every error.

Loading composes the text with libyaml (PyYAML's C parser) into nodes that carry their marks,
resolving plain scalars by the YAML 1.2 core schema exactly as ruamel.yaml does; positions,
plain data, tag refusal and the alias/depth bounds all work on those nodes. Only when the fast
path meets something it will not accept (a syntax error, a duplicate key, a non-core tag, deep
nesting) is the text parsed again by ruamel.yaml's round-trip loader, purely to report the same
positioned message.

Writing learned nodes back into the same file is :mod:`ethobt.yamledit`.
"""

from __future__ import annotations

import hashlib
import math
import re
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path
from typing import Any, NoReturn

import yaml
from ruamel.yaml import YAML
from ruamel.yaml.composer import Composer, MaxDepthExceededError
from ruamel.yaml.error import MarkedYAMLError, YAMLError
from ruamel.yaml.reader import ReaderError
from ruamel.yaml.resolver import VersionedResolver
from yaml.cyaml import CParser  # type: ignore[attr-defined]

MAX_BYTES = 1_000_000
MAX_ALIAS_NODES = 100_000
MAX_DEPTH = 100
_CORE = "tag:yaml.org,2002:"
CORE_TAGS = frozenset(
    f"{_CORE}{name}" for name in ("str", "int", "float", "bool", "null", "map", "seq")
)
_LINE_BREAK = re.compile("\r\n|[\n\r\x85\u2028\u2029]")  # the breaks ruamel counts lines by
Loc = Sequence[str | int]
Node = Any  # a PyYAML node (ScalarNode, SequenceNode or MappingNode)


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


#: ruamel.yaml's YAML 1.2 implicit resolvers: first character -> [(tag, regex)] (compiled
#: here: ruamel keeps them lazy, which costs an attribute lookup per match).
_PLAIN_RULES: dict[str | None, list[tuple[str, re.Pattern[str]]]] = {
    first: [(str(tag), re.compile(rx.pattern, rx.flags)) for tag, rx in rules]
    for first, rules in VersionedResolver(version=(1, 2)).versioned_resolver.items()
}
_MERGE = f"{_CORE}merge"
#: Implicit tags outside the core set, renamed so explicit ones can still be refused.
_TIMESTAMP = "ethobt:implicit-timestamp"
_IMPLICIT = {f"{_CORE}timestamp": _TIMESTAMP, f"{_CORE}value": f"{_CORE}str"}


@lru_cache(maxsize=4096)
def _resolve_plain(value: str) -> str:
    """The tag ruamel.yaml (YAML 1.2 core) gives a plain scalar."""
    rules = [*_PLAIN_RULES.get(value[:1], []), *_PLAIN_RULES.get(None, [])]
    for tag, regex in rules:
        if regex.match(value):
            return _IMPLICIT.get(tag, tag)
    return f"{_CORE}str"


class _FastLoader(CParser, yaml.resolver.BaseResolver):
    """libyaml composer whose implicit tags follow ruamel.yaml's YAML 1.2 core resolver."""

    def __init__(self, stream: str) -> None:
        CParser.__init__(self, stream)
        yaml.resolver.BaseResolver.__init__(self)

    def resolve(self, kind: type, value: Any, implicit: tuple[bool, bool]) -> str:
        if kind is yaml.ScalarNode:
            return _resolve_plain(value) if implicit[0] else f"{_CORE}str"
        return f"{_CORE}seq" if kind is yaml.SequenceNode else f"{_CORE}map"


class _Unusual(Exception):
    """The fast path saw something only the ruamel path can report faithfully: a duplicate
    key, a non-core explicit tag, a scalar its tag cannot read, nesting beyond MAX_DEPTH."""


def _one_line(text: str) -> str:
    return " ".join(text.split())


def is_container(node: Any) -> bool:
    return isinstance(node, yaml.MappingNode | yaml.SequenceNode)


class YamlDocument:
    """A loaded task file: its exact text, composed nodes (with marks) and its sha256 digest."""

    def __init__(self, path: Path, text: str, root: Node, digest: str) -> None:
        self.path = path
        self.text = text
        self.root = root
        self.digest = digest
        self._items: dict[int, dict[Any, tuple[Node, Node, bool]]] = {}

    # --- plain data ------------------------------------------------------------------------
    def plain(self, *, max_alias_nodes: int = MAX_ALIAS_NODES) -> Any:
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

        def convert(node: Node, loc: tuple[str | int, ...], alias: tuple[str | int, ...] | None):
            nonlocal expanded
            if len(loc) > MAX_DEPTH:
                if alias is None and id(node) not in seen:
                    raise _Unusual  # nested in the text: ruamel reports it at the node
                raise self.error(loc[:1], f"nesting deeper than {MAX_DEPTH} levels")
            container = is_container(node)
            if container:
                if node.tag not in CORE_TAGS:
                    raise _Unusual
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
            out: Any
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

    def _mapping(self, node: Node, loc: Loc = ()) -> dict[Any, tuple[Node, Node, bool]]:
        """key -> (key node, value node, merged?) with ``<<`` merges expanded (own keys first)."""
        cached = self._items.get(id(node))
        if cached is not None:
            return cached
        own: dict[Any, tuple[Node, Node, bool]] = {}
        merges: list[Node] = []
        for key_node, value_node in node.value:
            if key_node.tag == _MERGE:
                merges.extend(value_node.value if is_sequence(value_node) else [value_node])
                continue
            key = self._key(key_node, loc)
            if key in own:
                raise _Unusual  # a duplicate key
            own[key] = (key_node, value_node, False)
        for source in merges:
            if not isinstance(source, yaml.MappingNode):
                raise self.error(loc, "a merge key '<<' needs a mapping or a list of mappings")
            for key, (key_node, value_node, _) in self._mapping(source, loc).items():
                own.setdefault(key, (key_node, value_node, True))
        self._items[id(node)] = own
        return own

    def _key(self, node: Node, loc: Loc) -> Any:
        if not isinstance(node, yaml.ScalarNode):
            kind = "CommentedKeySeq" if is_sequence(node) else "CommentedKeyMap"
            raise self._at(node, f"mapping keys must be plain scalars, not {kind}")
        return self._scalar(node, loc, key=True)

    def _scalar(self, node: Node, loc: Loc, *, key: bool = False) -> Any:
        tag, value = node.tag, node.value
        try:
            if tag == f"{_CORE}str":
                return value
            if tag == f"{_CORE}null":
                return None
            if tag == f"{_CORE}bool":
                return {"true": True, "false": False}[value.lower()]
            if tag == f"{_CORE}int":
                return _int(value)
            if tag == f"{_CORE}float":
                return _float(value)
        except (KeyError, ValueError):
            raise _Unusual from None
        if tag != _TIMESTAMP:
            raise _Unusual  # an explicit non-core tag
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

    def _child(self, node: Node, part: str | int) -> tuple[Node, tuple[int, int], tuple[int, int]]:
        """(child, 0-based value position, 0-based key position) of ``node[part]``, or None."""
        if isinstance(node, yaml.MappingNode):
            hit = self._mapping(node).get(part)
            if hit is None:
                return None  # type: ignore[return-value]
            key_node, value_node, merged = hit
            if merged:  # merged (<<) keys are positioned at the mapping that merges them
                fallback = _start(node) or (0, 0)
                return value_node, fallback, fallback
            return value_node, _mark(value_node), _mark(key_node)
        if is_sequence(node) and isinstance(part, int) and not isinstance(part, bool):
            if not -len(node.value) <= part < len(node.value):
                return None  # type: ignore[return-value]
            item = node.value[part]
            return item, _mark(item), _mark(item)
        return None  # type: ignore[return-value]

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


def is_sequence(node: Any) -> bool:
    return isinstance(node, yaml.SequenceNode)


def _mark(node: Node) -> tuple[int, int]:
    return node.start_mark.line, node.start_mark.column


def _start(node: Node) -> tuple[int, int] | None:
    """0-based start of a mapping or sequence (its first key or item; '{'/'[' in flow style)."""
    return _mark(node) if is_container(node) else None


def _int(text: str) -> int:
    body = text.replace("_", "")
    sign = -1 if body.startswith("-") else 1
    body = body.lstrip("+-")
    if body[:2].lower() in ("0x", "0o", "0b"):
        return sign * int(body, 0)
    return sign * int(body, 10)


def _float(text: str) -> float:
    low = text.replace("_", "").lower()
    if low.lstrip("+-") == ".inf":
        return -math.inf if low.startswith("-") else math.inf
    if low == ".nan":
        return math.nan
    return float(low)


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


def _ruamel_parse(path: Path, text: str) -> Any:
    """The ruamel round-trip tree of ``text``; every YAML problem becomes a TaskFileError."""
    yaml_rt = YAML(typ="rt", pure=True)
    yaml_rt.Composer = _CoreTagComposer
    yaml_rt.max_depth = MAX_DEPTH
    try:
        return yaml_rt.load(text)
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


def _compose(path: Path, text: str) -> Node | None:
    """Nodes of ``text`` via libyaml; problems are reported through the ruamel path."""
    loader = _FastLoader(text)
    try:
        return loader.get_single_node()
    except (yaml.YAMLError, RecursionError) as exc:
        _reported_by_ruamel(path, text, getattr(exc, "problem_mark", None), str(exc))
    finally:
        loader.dispose()
    raise AssertionError("unreachable")


def _reported_by_ruamel(path: Path, text: str, mark: Any, message: str) -> NoReturn:
    """Raise the positioned error ruamel gives for ``text`` (or ``message`` if it has none)."""
    _ruamel_parse(path, text)
    line, col = (mark.line + 1, mark.column + 1) if mark is not None else (1, 1)
    raise TaskFileError(path, line, col, _one_line(message) or "invalid YAML")


def load_yaml(path: Path, *, max_bytes: int = MAX_BYTES) -> YamlDocument:
    """Load a task file; the top level must be a mapping. Raises TaskFileError only."""
    path = Path(path)
    raw = _read_bounded(path, max_bytes)
    text = _decode(path, raw)
    return _document(path, text, hashlib.sha256(raw).hexdigest())


def _document(path: Path, text: str, digest: str) -> YamlDocument:
    root = _compose(path, text)
    if root is None or (isinstance(root, yaml.ScalarNode) and root.tag == f"{_CORE}null"):
        raise TaskFileError(path, 1, 1, "file is empty: expected a mapping of task keys")
    if not isinstance(root, yaml.MappingNode):
        found = "a list" if is_sequence(root) else "a single value"
        raise TaskFileError(path, 1, 1, f"the top level must be a mapping of keys, found {found}")
    document = YamlDocument(path, text, root, digest)
    try:  # refuse alias bombs, recursion and non-plain values at load time
        document.plain()
    except _Unusual:
        _reported_by_ruamel(path, text, None, "unsupported YAML")
    return document
