"""Write learned nodes back into a task file, keeping everything else byte for byte.

:func:`apply_edits` splices new text into the original at the nodes' marks, so every byte
outside the edited nodes stays as the user wrote it (ruamel.yaml's dump would re-space aligned
``key:   value`` pairs and flow mappings); the new fragments themselves are rendered by
ruamel.yaml, with the file's line endings. :func:`write_back` goes through
:mod:`ethobt.base.fileio` (atomic, symlinks followed, mode and BOM kept, ``.bak`` kept), refuses a
file changed on disk since it was loaded and re-validates the new text before replacing it.
"""

from __future__ import annotations

import hashlib
import io
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import yaml
from ruamel.yaml import YAML

from ethobt.base.errors import TaskFileError
from ethobt.base.fileio import Transaction, keep_backup, writable_target
from ethobt.dsl.yamlio.document import Node, YamlDocument, is_container, is_sequence


@dataclass(frozen=True)
class Edit:
    """Set the mapping entry at ``loc`` to ``value`` (added after the mapping's last entry if new).

    With ``before`` set, ``loc`` names a non-empty block sequence and ``value`` (a list) is
    inserted in front of its first item instead. Lists are written one flow item per line,
    mappings in block style unless ``flow``; scalars and empty containers inline.
    """

    loc: tuple[str | int, ...]
    value: object
    flow: bool = False
    before: bool = False


def render(value: object, indent: int = 0, *, flow: bool = False) -> str:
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


def _is_block(value: object, flow: bool) -> bool:
    return isinstance(value, dict | list) and bool(value) and not flow


def _leaf_end(node: Node) -> int:
    """Index just past the last character of a node's content (not the comments after it)."""
    while is_container(node) and not node.flow_style and node.value:
        last = node.value[-1]
        node = last[1] if isinstance(node, yaml.MappingNode) else last
    return int(node.end_mark.index)


def _line_end(text: str, index: int) -> int:
    """Where the line holding ``index`` ends: before its ``\n`` or ``\r\n`` (or the text's end)."""
    at = text.find("\n", index)
    if at < 0:
        return len(text)
    return at - 1 if at > index and text[at - 1] == "\r" else at


def _splice(doc: YamlDocument, edit: Edit) -> tuple[int, int, str]:
    """(start, end, replacement) of one edit in ``doc.text``."""
    text, where = doc.text, ".".join(map(str, edit.loc))
    if edit.before:
        seq = doc.node_at(edit.loc)
        if seq is None or not is_sequence(seq) or seq.flow_style or not seq.value:
            raise ValueError(f"'{where}' is not a non-empty block list")
        if not isinstance(edit.value, list):
            raise ValueError(f"'{where}': only a list is inserted before a list's first item")
        col, start = seq.start_mark.column, int(seq.start_mark.index)
        return start, start, render(edit.value, col) + "\n" + " " * col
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
        at = _line_end(text, _leaf_end(parent))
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
    line_end = _line_end(text, end)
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
    eol = "\r\n" if "\r\n" in doc.text else "\n"  # new lines end as the file's lines do
    out, pos = [], 0
    for start, end, replacement in spans:
        out.append(doc.text[pos:start])
        out.append(replacement.replace("\n", eol) if eol != "\n" else replacement)
        pos = end
    out.append(doc.text[pos:])
    return "".join(out)


def file_bytes(doc: YamlDocument, text: str) -> bytes:
    """``text`` encoded as the loaded file was: UTF-8, its byte-order mark kept."""
    return ("\ufeff" if doc.bom else "").encode("utf-8") + text.encode("utf-8")


def write_back(doc: YamlDocument, new_text: str, transaction: Transaction | None = None) -> Path:
    """Replace ``doc.path`` by ``new_text``; returns the backup of the previous version.

    Refuses (TaskFileError) when the file on disk is no longer the text that was loaded, and
    when ``new_text`` does not load as a valid task. The new text is staged in a temporary file
    beside the original (through the symlink, BOM kept), validated there, and moved into place
    by ``transaction`` (one of its own if None), so a crash leaves the old or the new file,
    never a truncated one. The backup is :func:`ethobt.base.fileio.keep_backup`'s.
    """
    from ethobt.dsl.loading import TaskValidationError, load_task

    path = doc.path
    _refuse_if_changed(doc)
    own = transaction is None
    tx = Transaction() if transaction is None else transaction
    try:
        tmp = tx.stage(path, file_bytes(doc, new_text))
        try:
            load_task(tmp)
        except TaskValidationError as err:
            detail = str(err).replace(str(tmp), str(path))
            message = f"the updated file would not validate: {detail}"
            raise TaskFileError(path, 1, 1, message) from None
        backup = keep_backup(writable_target(path), file_bytes(doc, doc.text))
        _refuse_if_changed(doc)
    except BaseException:
        tx.abort()
        raise
    if own:
        tx.commit()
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
