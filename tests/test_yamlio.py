"""Positions, refusals and bounds of ethobt.dsl.yamlio.reader (issue 2, part 3)."""

from __future__ import annotations

import hashlib
import time
import tracemalloc
from pathlib import Path

import pytest

from ethobt.base.errors import TaskFileError
from ethobt.dsl.yamlio.document import YamlDocument
from ethobt.dsl.yamlio.reader import load_yaml

TASK = """\
# a comment
ethobt: 1
sbms:
  pbig:
    drives: [task_urge]
    dbms:
      - {name: search, pf: nothing_seen, ap: search}
      - {name: move_to_box, pf: box_far, ap: move_to_box}
      - name: turn
        pf:   box_close
        ap: turn
perception:
  box_far: box.seen and box.dist > 0.25
  quoted: "box.seen and box.dist > 0.25"
  single: 'abs(x)'
  block: |
    box.seen
"""


def write(tmp_path: Path, text: str | bytes, name: str = "task.yaml") -> Path:
    path = tmp_path / name
    path.write_bytes(text.encode() if isinstance(text, str) else text)
    return path


def load_error(tmp_path: Path, text: str | bytes) -> TaskFileError:
    with pytest.raises(TaskFileError) as info:
        load_yaml(write(tmp_path, text))
    return info.value


def char_at(text: str, line: int, col: int) -> str:
    return text.splitlines()[line - 1][col - 1]


@pytest.fixture
def doc(tmp_path: Path) -> YamlDocument:
    return load_yaml(write(tmp_path, TASK))


def test_document_keeps_text_and_digest(doc: YamlDocument) -> None:
    assert doc.text == TASK
    assert doc.digest == hashlib.sha256(TASK.encode()).hexdigest()


def test_plain_gives_builtin_types(doc: YamlDocument) -> None:
    plain = doc.plain()
    assert type(plain) is dict
    assert type(plain["sbms"]["pbig"]["dbms"]) is list
    assert plain["sbms"]["pbig"]["dbms"][2] == {"name": "turn", "pf": "box_close", "ap": "turn"}
    assert plain["perception"]["block"] == "box.seen\n"
    assert type(plain["perception"]["block"]) is str
    assert type(plain["ethobt"]) is int


def test_position_of_nested_value_and_key(doc: YamlDocument) -> None:
    assert doc.position(["sbms", "pbig", "dbms", 2, "pf"]) == (10, 15)
    assert doc.position(["sbms", "pbig", "dbms", 2, "pf"], key=True) == (10, 9)
    assert char_at(TASK, 10, 15) == "b"
    # inside a flow mapping in a block sequence
    assert doc.position(("sbms", "pbig", "dbms", 1, "name")) == (8, 16)
    assert doc.position(("sbms", "pbig", "dbms", 1, "name"), key=True) == (8, 10)
    assert doc.position(("sbms", "pbig", "drives", 0)) == (5, 14)
    assert doc.position(("sbms", "pbig", "dbms", -1)) == (9, 9)


def test_position_falls_back_to_deepest_existing_node(doc: YamlDocument) -> None:
    # missing field under pbig: pbig's mapping starts at its first key
    assert doc.position(["sbms", "pbig", "goal"]) == (5, 5)
    assert doc.position(["sbms", "pbig", "dbms", 7]) == (7, 7)
    assert doc.position(["sbms", "pbig", "dbms", 2, "pf", "deeper"]) == (10, 15)
    assert doc.position(["nope"]) == (2, 1)
    assert doc.position([]) == (2, 1)
    # a pydantic union-member name in the middle of a loc is skipped
    assert doc.position(["sbms", "pbig", "SbmSpec", "drives", 0]) == (5, 14)


def test_error_offset_in_plain_and_quoted_scalars(doc: YamlDocument) -> None:
    plain = doc.error(["perception", "box_far"], "bad name", offset=13)
    assert (plain.line, plain.col) == (13, 25)
    assert TASK.splitlines()[12][plain.col - 1 :].startswith("box.dist")
    quoted = doc.error(["perception", "quoted"], "bad name", offset=13)
    assert (quoted.line, quoted.col) == (14, 25)
    assert TASK.splitlines()[13][quoted.col - 1 :].startswith("box.dist")
    single = doc.error(["perception", "single"], "bad call", offset=3)
    assert TASK.splitlines()[14][single.col - 1 :].startswith("(x)")
    block = doc.error(["perception", "block"], "bad", offset=3)
    assert (block.line, block.col) == (16, 10)  # block scalars: offset ignored
    beyond = doc.error(["perception", "single"], "bad", offset=50)
    assert (beyond.line, beyond.col) == (15, 11)


def test_error_string_format(doc: YamlDocument, tmp_path: Path) -> None:
    err = doc.error(["sbms", "pbig", "dbms", 2, "pf"], "unknown perception filter 'box_close'")
    assert str(err) == f"{tmp_path / 'task.yaml'}:10:15: unknown perception filter 'box_close'"
    assert (err.path, err.line, err.col) == (tmp_path / "task.yaml", 10, 15)
    assert err.message == "unknown perception filter 'box_close'"


def test_syntax_error_is_one_positioned_line(tmp_path: Path) -> None:
    err = load_error(tmp_path, "name: x\na: b: c\n")
    assert (err.line, err.col) == (2, 5)
    assert err.message.startswith("mapping values are not allowed here; hint: check the indent")
    err = load_error(tmp_path, "a: [1, 2\nb: 3\n")
    assert (err.line, err.col) == (2, 2)
    assert err.message.startswith("expected ',' or ']', but got ':'")
    assert "\n" not in str(err)


def test_duplicate_key_is_positioned_at_the_second_key(tmp_path: Path) -> None:
    err = load_error(tmp_path, "a: 1\nb:\n  c: 2\n  c: 3\n")
    assert (err.line, err.col) == (4, 3)
    assert err.message.startswith('found duplicate key "c"')


def test_oversize_file_is_refused_before_reading(tmp_path: Path) -> None:
    err = load_error(tmp_path, "a: " + "x" * 1_000_000 + "\n")
    assert (err.line, err.col) == (1, 1)
    assert err.message == "file is 1000004 bytes, larger than the 1000000-byte limit"
    small = write(tmp_path, "a: 12345\n", "small.yaml")
    with pytest.raises(TaskFileError, match="file is 9 bytes, larger than the 8-byte limit"):
        load_yaml(small, max_bytes=8)
    assert load_yaml(small, max_bytes=9).plain() == {"a": 12345}


def test_python_object_tag_is_refused_at_the_tag(tmp_path: Path) -> None:
    marker = tmp_path / "pwned"
    err = load_error(
        tmp_path, f'name: x\nrun: !!python/object/apply:os.system ["touch {marker}"]\n'
    )
    assert (err.line, err.col) == (2, 6)
    assert err.message.startswith("tag '!!python/object/apply:os.system' is not allowed")
    assert not marker.exists()


@pytest.mark.parametrize(
    ("text", "tag", "line", "col"),
    [
        ("a: !foo 1\n", "!foo", 1, 4),
        ("a:\n  b: !bar {x: 1}\n", "!bar", 2, 6),
        ("? !k k\n: 1\n", "!k", 1, 3),
        ("a: !!binary aGVsbG8=\n", "!!binary", 1, 4),
        ("a: !!set {x}\n", "!!set", 1, 4),
    ],
)
def test_non_core_tags_are_refused(
    tmp_path: Path, text: str, tag: str, line: int, col: int
) -> None:
    err = load_error(tmp_path, text)
    assert (err.line, err.col) == (line, col)
    assert err.message.startswith(f"tag '{tag}' is not allowed")


def test_core_tags_are_allowed(tmp_path: Path) -> None:
    doc = load_yaml(write(tmp_path, "a: !!str 1\nb: !!int '3'\nc: !!map {x: !!seq [1.5]}\n"))
    assert doc.plain() == {"a": "1", "b": 3, "c": {"x": [1.5]}}
    assert type(doc.plain()["a"]) is str


def billion_laughs() -> str:
    lines = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for prev, name in zip("abcdefgh", "bcdefghi", strict=True):
        lines.append(f"{name}: &{name} [" + ", ".join([f"*{prev}"] * 9) + "]")
    return "\n".join(lines) + "\n"


def test_alias_bomb_is_refused_quickly(tmp_path: Path) -> None:
    path = write(tmp_path, billion_laughs())
    start = time.perf_counter()
    with pytest.raises(TaskFileError) as info:
        load_yaml(path)
    assert time.perf_counter() - start < 1.0
    assert info.value.message == "alias expansion exceeds 100000 nodes (possible alias bomb)"
    assert info.value.line in range(2, 10)
    tracemalloc.start()
    with pytest.raises(TaskFileError):
        load_yaml(path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 50_000_000


def test_normal_anchors_and_merge_keys_load(tmp_path: Path) -> None:
    text = (
        "base: &base {forward: 0, turn: 5}\n"
        "derived:\n  <<: *base\n  turn: -5\n"
        "list: &l [MOVE_F, TURN_L]\n"
        "again: *l\n"
    )
    doc = load_yaml(write(tmp_path, text))
    assert doc.plain() == {
        "base": {"forward": 0, "turn": 5},
        "derived": {"turn": -5, "forward": 0},
        "list": ["MOVE_F", "TURN_L"],
        "again": ["MOVE_F", "TURN_L"],
    }
    assert doc.position(["derived", "turn"]) == (4, 9)
    assert doc.position(["again", 1]) == (5, 19)  # an alias is positioned at its anchor
    assert char_at(text, 5, 19) == "T"


def test_alias_bound_is_a_parameter(tmp_path: Path) -> None:
    doc = load_yaml(write(tmp_path, "l: &l [1, 2, 3]\nm: [*l, *l]\n"))
    assert doc.plain(max_alias_nodes=8) == {"l": [1, 2, 3], "m": [[1, 2, 3], [1, 2, 3]]}
    with pytest.raises(TaskFileError, match="alias expansion exceeds 7 nodes"):
        doc.plain(max_alias_nodes=7)


def test_nesting_depth_is_bounded_also_through_aliases(tmp_path: Path) -> None:
    err = load_error(tmp_path, "a: " + "[" * 150 + "]" * 150 + "\n")
    assert err.message == "nesting deeper than 100 levels"
    lines = ["k0: &k0 " + "[" * 60 + "]" * 60]
    lines += [f"k{i}: &k{i} [*k{i - 1}]" for i in range(1, 60)]
    err = load_error(tmp_path, "\n".join(lines) + "\n")
    assert err.message == "nesting deeper than 100 levels"
    assert err.line > 30


def test_top_level_must_be_a_mapping(tmp_path: Path) -> None:
    err = load_error(tmp_path, "- a\n- b\n")
    assert (err.line, err.col) == (1, 1)
    assert err.message == "the top level must be a mapping of keys, found a list"
    err = load_error(tmp_path, "hello\n")
    assert err.message == "the top level must be a mapping of keys, found a single value"


@pytest.mark.parametrize("text", ["", "# only a comment\n", "\n\n"])
def test_empty_file(tmp_path: Path, text: str) -> None:
    err = load_error(tmp_path, text)
    assert (err.line, err.col) == (1, 1)
    assert err.message == "file is empty: expected a mapping of task keys"


def test_non_utf8_is_positioned(tmp_path: Path) -> None:
    err = load_error(tmp_path, b"name: ok\nx: caf\xe9\n")
    assert (err.line, err.col) == (2, 7)
    assert err.message.startswith("file is not valid UTF-8 (byte 0xe9")


def test_control_character_is_positioned(tmp_path: Path) -> None:
    err = load_error(tmp_path, "a: 1\nb: x\x01\n")
    assert (err.line, err.col) == (2, 5)
    assert err.message == "special characters are not allowed (character #x0001)"


def test_unquoted_date_is_refused(tmp_path: Path) -> None:
    err = load_error(tmp_path, "name: x\nwhen: 2001-01-01\n")
    assert (err.line, err.col) == (2, 7)
    assert err.message == "unquoted date or time 2001-01-01: quote it to use it as text"


def test_missing_and_unreadable_files(tmp_path: Path) -> None:
    missing = tmp_path / "nope.yaml"
    with pytest.raises(TaskFileError) as info:
        load_yaml(missing)
    assert str(info.value) == f"{missing}:1:1: file not found"
    with pytest.raises(TaskFileError) as info:
        load_yaml(tmp_path)
    assert (info.value.line, info.value.col) == (1, 1)
    assert info.value.message == "is a directory, not a task file"


def test_complex_keys_are_refused(tmp_path: Path) -> None:
    err = load_error(tmp_path, "name: x\n? [a, b]\n: 1\n")
    assert err.line == 2
    assert err.message == "mapping keys must be plain scalars, not CommentedKeySeq"
