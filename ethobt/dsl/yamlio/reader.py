"""Task-file YAML: fast, defensive loading with a 1-based line/column for every error.

Loading composes the text with libyaml (PyYAML's C parser) into nodes that carry their marks,
resolving plain scalars by the YAML 1.2 core schema exactly as ruamel.yaml does; positions,
plain data, tag refusal and the alias/depth bounds all work on those nodes. Only when the fast
path meets something it will not accept (a syntax error, a duplicate key, a non-core tag, deep
nesting) is the text parsed again by ruamel.yaml's round-trip loader, purely to report the same
positioned message.

Writing learned nodes back into the same file is :mod:`ethobt.dsl.yamlio.edit`.
"""

from __future__ import annotations

import hashlib
import re
import warnings
from functools import lru_cache
from pathlib import Path
from typing import NoReturn, Protocol

import yaml
from ruamel.yaml import YAML
from ruamel.yaml.composer import Composer, MaxDepthExceededError
from ruamel.yaml.error import MarkedYAMLError, YAMLError
from ruamel.yaml.nodes import Node as RuamelNode
from ruamel.yaml.reader import ReaderError
from ruamel.yaml.resolver import VersionedResolver
from yaml.cyaml import CParser  # type: ignore[attr-defined]

from ethobt.base.bounded import read_bytes
from ethobt.base.errors import PathError, TaskFileError
from ethobt.dsl.yamlio.document import (
    CORE_TAG_PREFIX,
    CORE_TAGS,
    IMPLICIT_TIMESTAMP_TAG,
    LINE_BREAK,
    MAX_DEPTH,
    Node,
    UnusualYaml,
    YamlDocument,
    is_sequence,
)

MAX_BYTES = 1_000_000


class _Mark(Protocol):
    """Where a YAML error is (PyYAML's and ruamel's marks alike): 0-based line and column."""

    line: int
    column: int


class _CoreTagComposer(Composer):
    """Composer that refuses explicit tags outside the YAML core schema, at the tag itself."""

    def compose_node(self, parent: RuamelNode | None, index: object) -> RuamelNode:
        event = self.parser.peek_event()
        tag = getattr(event, "ctag", None)
        if tag is not None and str(tag) != "!" and str(tag) not in CORE_TAGS:
            shown = f"{tag.handle}{tag.suffix}" if tag.handle else str(tag)
            raise MarkedYAMLError(
                problem=f"tag '{shown}' is not allowed (only !!str !!int !!float !!bool "
                "!!null !!map !!seq)",
                problem_mark=event.start_mark,
            )
        node: RuamelNode = super().compose_node(parent, index)
        return node


#: ruamel.yaml's YAML 1.2 implicit resolvers: first character -> [(tag, regex)] (compiled
#: here: ruamel keeps them lazy, which costs an attribute lookup per match).
_PLAIN_RULES: dict[str | None, list[tuple[str, re.Pattern[str]]]] = {
    first: [(str(tag), re.compile(rx.pattern, rx.flags)) for tag, rx in rules]
    for first, rules in VersionedResolver(version=(1, 2)).versioned_resolver.items()
}
#: Implicit tags outside the core set, renamed so explicit ones can still be refused.
_IMPLICIT = {
    f"{CORE_TAG_PREFIX}timestamp": IMPLICIT_TIMESTAMP_TAG,
    f"{CORE_TAG_PREFIX}value": f"{CORE_TAG_PREFIX}str",
}


@lru_cache(maxsize=4096)
def _resolve_plain(value: str) -> str:
    """The tag ruamel.yaml (YAML 1.2 core) gives a plain scalar."""
    rules = [*_PLAIN_RULES.get(value[:1], []), *_PLAIN_RULES.get(None, [])]
    for tag, regex in rules:
        if regex.match(value):
            return _IMPLICIT.get(tag, tag)
    return f"{CORE_TAG_PREFIX}str"


class _FastLoader(CParser, yaml.resolver.BaseResolver):
    """libyaml composer whose implicit tags follow ruamel.yaml's YAML 1.2 core resolver."""

    def __init__(self, stream: str) -> None:
        CParser.__init__(self, stream)
        yaml.resolver.BaseResolver.__init__(self)

    def resolve(self, kind: type, value: str, implicit: tuple[bool, bool]) -> str:
        if kind is yaml.ScalarNode:
            return _resolve_plain(value) if implicit[0] else f"{CORE_TAG_PREFIX}str"
        return f"{CORE_TAG_PREFIX}seq" if kind is yaml.SequenceNode else f"{CORE_TAG_PREFIX}map"


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _read_bounded(path: Path, max_bytes: int) -> bytes:
    """The file's bytes: a regular file only, its size checked before reading."""
    try:
        return read_bytes(path, max_bytes, "task file")
    except PathError as err:
        raise TaskFileError(path, 1, 1, err.message) from None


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


#: How to fix the parser's commonest complaints, which it reports where it noticed them.
_HINTS = {
    "mapping values are not allowed": "check the indentation of this line and the one above "
    "(a key must line up with its siblings), and quote a value that contains ': '",
    "could not find expected ':'": "a key needs ': ' after it; check the indentation",
    "found character '\\t'": "indent with spaces, not tabs",
    "did not find expected node content": "inside {...} or [...] a value cannot start with "
    "':', '&', '*', '!', '?' or '%' unquoted: quote the expression (\"...\")",
    "expected ',' or '}'": "inside {...} a '#' starts a comment up to the end of the line: put "
    "the comment after the closing '}', or quote the expression",
}


def _hint(problem: str) -> str:
    found = next((hint for key, hint in _HINTS.items() if key in problem), None)
    return f"; hint: {found}" if found else ""


def _ruamel_parse(path: Path, text: str) -> object:
    """The ruamel round-trip tree of ``text``; every YAML problem becomes a TaskFileError."""
    yaml_rt = YAML(typ="rt", pure=True)
    yaml_rt.Composer = _CoreTagComposer
    yaml_rt.max_depth = MAX_DEPTH
    try:
        with warnings.catch_warnings():  # e.g. a reused anchor: valid YAML, no extra output
            warnings.simplefilter("ignore")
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
        message += _hint(exc.problem or "")
        line, col = (mark.line + 1, mark.column + 1) if mark is not None else (1, 1)
        raise TaskFileError(path, line, col, message) from None
    except ReaderError as exc:
        before = LINE_BREAK.split(text[: exc.position])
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


def _reported_by_ruamel(path: Path, text: str, mark: _Mark | None, message: str) -> NoReturn:
    """Raise the positioned error ruamel gives for ``text`` (or ``message`` if it has none)."""
    _ruamel_parse(path, text)
    line, col = (mark.line + 1, mark.column + 1) if mark is not None else (1, 1)
    raise TaskFileError(path, line, col, (_one_line(message) or "invalid YAML") + _hint(message))


def load_yaml(path: Path, *, max_bytes: int = MAX_BYTES) -> YamlDocument:
    """Load a task file; the top level must be a mapping. Raises TaskFileError only."""
    path = Path(path)
    raw = _read_bounded(path, max_bytes)
    text = _decode(path, raw)
    bom = text.startswith("\ufeff")
    return _document(path, text[1:] if bom else text, hashlib.sha256(raw).hexdigest(), bom)


def _document(path: Path, text: str, digest: str, bom: bool = False) -> YamlDocument:
    root = _compose(path, text)
    if root is None or (isinstance(root, yaml.ScalarNode) and root.tag == f"{CORE_TAG_PREFIX}null"):
        raise TaskFileError(path, 1, 1, "file is empty: expected a mapping of task keys")
    if not isinstance(root, yaml.MappingNode):
        found = "a list" if is_sequence(root) else "a single value"
        raise TaskFileError(path, 1, 1, f"the top level must be a mapping of keys, found {found}")
    document = YamlDocument(path, text, root, digest, bom)
    try:  # refuse alias bombs, recursion and non-plain values at load time
        document.plain()
    except UnusualYaml:
        _reported_by_ruamel(path, text, None, "unsupported YAML")
    return document
