"""Task-file YAML: fast positioned loading, and write-back of learned nodes into the same file.

Loading composes the text with libyaml (PyYAML's C parser) into nodes that carry their marks,
resolving plain scalars by the YAML 1.2 core schema exactly as ruamel.yaml does; positions,
plain data, tag refusal and the alias/depth bounds all work on those nodes. Only when the fast
path meets something it will not accept (a syntax error, a duplicate key, a non-core tag, deep
nesting) is the text parsed again by ruamel.yaml's round-trip loader, purely to report the same
positioned message. The ruamel round-trip tree itself (``YamlDocument.data``) is built lazily.

Write-back (:func:`apply_edits`, :func:`write_back`) splices new text into the original at the
nodes' marks, so every byte outside the edited nodes stays as the user wrote it (ruamel's dump
would re-space aligned ``key:   value`` pairs and flow mappings); the new fragments themselves
are rendered by ruamel.yaml. Writing is atomic, keeps a ``.bak``, refuses a file changed on
disk since it was loaded and re-validates the new text before replacing the file.
"""

from __future__ import annotations

import hashlib
import io
import math
import os
import re
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property, lru_cache
from pathlib import Path
from typing import Any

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


#: ruamel.yaml's YAML 1.2 implicit resolvers: first character -> [(tag, regex)].
_PLAIN_RULES: dict[str | None, list[tuple[Any, re.Pattern[str]]]] = VersionedResolver(
    version=(1, 2)
).versioned_resolver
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
            return _IMPLICIT.get(str(tag), str(tag))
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
    """The fast path saw something only the ruamel path can report faithfully."""


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _is_container(node: Any) -> bool:
    return isinstance(node, yaml.MappingNode | yaml.SequenceNode)


class YamlDocument:
    """A loaded task file: its exact text, composed nodes (with marks) and its sha256 digest."""

    def __init__(self, path: Path, text: str, root: Node, digest: str) -> None:
        self.path = path
        self.text = text
        self.root = root
        self.digest = digest
        self._items: dict[int, dict[Any, tuple[Node, Node, bool]]] = {}

    @cached_property
    def data(self) -> Any:
        """The ruamel.yaml round-trip tree of the text (built on first use)."""
        return _ruamel_parse(self.path, self.text)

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
                raise self.error(loc[:1], f"nesting deeper than {MAX_DEPTH} levels")
            container = _is_container(node)
            if container:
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
                merges.extend(value_node.value if _is_sequence(value_node) else [value_node])
                continue
            key = self._key(key_node, loc)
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
            kind = "CommentedKeySeq" if _is_sequence(node) else "CommentedKeyMap"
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
            pass
        if tag == _TIMESTAMP:
            stamp = yaml.SafeLoader("").construct_yaml_timestamp(node)
            message = f"unquoted date or time {stamp.isoformat()}: quote it to use it as text"
        else:
            message = f"unsupported value '{value}' with tag {tag}"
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
        if _is_sequence(node) and isinstance(part, int) and not isinstance(part, bool):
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


def _is_sequence(node: Any) -> bool:
    return isinstance(node, yaml.SequenceNode)


def _mark(node: Node) -> tuple[int, int]:
    return node.start_mark.line, node.start_mark.column


def _start(node: Node) -> tuple[int, int] | None:
    """0-based start of a mapping or sequence (its first key or item; '{'/'[' in flow style)."""
    return _mark(node) if _is_container(node) else None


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


def _check_composed(root: Node) -> None:
    """Raise _Unusual on a duplicate key, a non-core explicit tag or nesting beyond MAX_DEPTH."""
    seen: set[int] = set()
    stack: list[tuple[Node, int]] = [(root, 0)]
    while stack:
        node, depth = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        if depth > MAX_DEPTH or (
            node.tag not in CORE_TAGS and node.tag not in (_MERGE, _TIMESTAMP)
        ):
            raise _Unusual
        if isinstance(node, yaml.MappingNode):
            keys: set[Any] = set()
            for key_node, _ in node.value:
                if isinstance(key_node, yaml.ScalarNode) and key_node.tag != _MERGE:
                    ident = (key_node.tag, key_node.value)
                    if ident in keys:
                        raise _Unusual
                    keys.add(ident)
            for key_node, value_node in reversed(node.value):  # document order: anchors first
                stack.append((value_node, depth + 1))
                stack.append((key_node, depth + 1))
        elif _is_sequence(node):
            stack.extend((item, depth + 1) for item in reversed(node.value))


def _compose(path: Path, text: str) -> Node | None:
    """Nodes of ``text`` via libyaml; problems are reported through the ruamel path."""
    loader = _FastLoader(text)
    try:
        root = loader.get_single_node()
        if root is not None:
            _check_composed(root)
        return root
    except (yaml.YAMLError, _Unusual, RecursionError) as exc:
        _ruamel_parse(path, text)  # raises the positioned error ruamel gives for this text
        mark = getattr(exc, "problem_mark", None)
        line, col = (mark.line + 1, mark.column + 1) if mark is not None else (1, 1)
        raise TaskFileError(path, line, col, _one_line(str(exc)) or "invalid YAML") from None
    finally:
        loader.dispose()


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
        found = "a list" if _is_sequence(root) else "a single value"
        raise TaskFileError(path, 1, 1, f"the top level must be a mapping of keys, found {found}")
    document = YamlDocument(path, text, root, digest)
    document.plain()  # refuse alias bombs, recursion and non-plain values at load time
    return document


# --- write-back ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Edit:
    """Set the mapping entry at ``loc`` to ``value`` (added after the mapping's last entry if new).

    With ``before`` set, ``loc`` names a non-empty block sequence and ``value`` (a list) is
    inserted in front of its first item instead. Lists are written one flow item per line,
    mappings in block style unless ``flow``; scalars and empty containers inline.
    """

    loc: tuple[str | int, ...]
    value: Any
    flow: bool = False
    before: bool = False


def render(value: Any, indent: int = 0, *, flow: bool = False) -> str:
    """``value`` as YAML by ruamel.yaml; lines after the first are indented by ``indent``."""
    if isinstance(value, list) and value and not flow:
        return ("\n" + " " * indent).join(f"- {render(v, indent + 2, flow=True)}" for v in value)
    out = YAML(typ="rt")
    out.indent(mapping=2, sequence=4, offset=2)
    out.width = 4096
    out.default_flow_style = flow or not isinstance(value, dict) or not value
    stream = io.StringIO()
    out.dump(value, stream)
    text = stream.getvalue().removesuffix("\n").removesuffix("\n...")
    return ("\n" + " " * indent).join(text.split("\n"))


def _is_block(value: Any, flow: bool) -> bool:
    return isinstance(value, dict | list) and bool(value) and not flow


def _leaf_end(node: Node) -> int:
    """Index just past the last character of a node's content (not the comments after it)."""
    while _is_container(node) and not node.flow_style and node.value:
        last = node.value[-1]
        node = last[1] if isinstance(node, yaml.MappingNode) else last
    return int(node.end_mark.index)


def _splice(doc: YamlDocument, edit: Edit) -> tuple[int, int, str]:
    """(start, end, replacement) of one edit in ``doc.text``."""
    text, where = doc.text, ".".join(map(str, edit.loc))
    if edit.before:
        seq = doc.node_at(edit.loc)
        if seq is None or not _is_sequence(seq) or seq.flow_style or not seq.value:
            raise ValueError(f"'{where}' is not a non-empty block list")
        col, start = seq.start_mark.column, int(seq.start_mark.index)
        return start, start, render(list(edit.value), col) + "\n" + " " * col
    if isinstance(edit.loc[-1], int):  # replace one item of a list
        item = doc.node_at(edit.loc)
        if item is None:
            raise ValueError(f"'{where}' does not exist")
        start, col = int(item.start_mark.index), item.start_mark.column
        return start, _leaf_end(item), render(edit.value, col, flow=edit.flow)
    parent = doc.node_at(edit.loc[:-1])
    if not isinstance(parent, yaml.MappingNode) or parent.flow_style:
        raise ValueError(f"'{where}' is not in a block mapping")
    block = _is_block(edit.value, edit.flow)
    key_node = doc.key_node(edit.loc)
    if key_node is None:  # a new entry on the line after the mapping's last one
        col = parent.start_mark.column
        at = text.find("\n", _leaf_end(parent))
        at = len(text) if at < 0 else at
        value = render(edit.value, col + 2, flow=edit.flow)
        sep = "\n" + " " * (col + 2) if block else " "
        return at, at, f"\n{' ' * col}{edit.loc[-1]}:{sep}{value}"
    node = doc.node_at(edit.loc)
    assert node is not None
    start, end = int(node.start_mark.index), _leaf_end(node)
    inline = node.start_mark.line == key_node.start_mark.line
    colon = text.index(":", int(key_node.end_mark.index)) + 1
    if block and not inline:  # keep the user's indentation of the block below the key
        return start, end, render(edit.value, node.start_mark.column, flow=edit.flow)
    indent = key_node.start_mark.column + 2
    if not block:
        return colon, end, " " + render(edit.value, indent, flow=True)
    # the block goes below the key; a comment after the old inline value stays on the key's line
    line_end = text.find("\n", end)
    line_end = len(text) if line_end < 0 else line_end
    comment = text[end:line_end].strip()
    if comment:  # keep it at its column
        line_start = text.rfind("\n", 0, colon) + 1
        column = text.index(comment, end) - line_start
        comment = " " * max(1, column - (colon - line_start)) + comment
    return colon, line_end, f"{comment}\n{' ' * indent}{render(edit.value, indent)}"


def apply_edits(doc: YamlDocument, edits: Sequence[Edit]) -> str:
    """The document's text with the edits spliced in; everything else is left byte for byte."""
    spans = sorted((_splice(doc, e) for e in edits), key=lambda s: s[0])
    for (_, end, _), (start, _, _) in zip(spans, spans[1:], strict=False):
        if start < end:
            raise ValueError("overlapping edits")
    out, pos = [], 0
    for start, end, replacement in spans:
        out.append(doc.text[pos:start])
        out.append(replacement)
        pos = end
    out.append(doc.text[pos:])
    return "".join(out)


def write_back(doc: YamlDocument, new_text: str) -> Path:
    """Atomically replace ``doc.path`` by ``new_text``; returns the ``.bak`` of the old version.

    Refuses (TaskFileError) when the file on disk is no longer the text that was loaded, and
    when ``new_text`` does not load as a valid task. The new text is written to a temporary
    file beside the original, flushed, validated, and moved over it with ``os.replace``, so a
    crash at any point leaves either the old or the new file, never a truncated one.
    """
    from ethobt.loading import TaskValidationError, load_task

    path = doc.path
    backup = path.with_name(path.name + ".bak")
    _refuse_if_changed(doc)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    tmp = Path(tmp_name)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as handle:
            handle.write(new_text)
            handle.flush()
            os.fsync(handle.fileno())
        try:
            load_task(tmp)
        except TaskValidationError as err:
            detail = str(err).replace(str(tmp), str(path))
            message = f"the updated file would not validate: {detail}"
            raise TaskFileError(path, 1, 1, message) from None
        os.chmod(tmp, path.stat().st_mode & 0o777)
        write_atomic(backup, doc.text)
        _refuse_if_changed(doc)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return backup


def _refuse_if_changed(doc: YamlDocument) -> None:
    try:
        current = hashlib.sha256(doc.path.read_bytes()).hexdigest()
    except OSError as exc:
        raise TaskFileError(doc.path, 1, 1, f"cannot read file: {exc.strerror or exc}") from None
    if current != doc.digest:
        raise TaskFileError(
            doc.path, 1, 1, "the file changed on disk since it was loaded; not overwritten"
        )


def write_atomic(target: Path, text: str) -> None:
    """Write ``text`` to ``target`` through a temporary file and ``os.replace``."""
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as handle:
            handle.write(text)
        os.replace(tmp_name, target)
    finally:
        Path(tmp_name).unlink(missing_ok=True)
