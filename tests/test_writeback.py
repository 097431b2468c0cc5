"""Write-back of learned nodes: exact text elsewhere, idempotence, atomicity, refusals."""
# ruff: noqa: E501 (the expected YAML holds the long learned lines verbatim)

from __future__ import annotations

import os
from pathlib import Path

import pytest

from ethobt.base.errors import PathError, TaskFileError
from ethobt.dsl.loading import LoadedTask, load_task
from ethobt.dsl.yamlio.edit import apply_edits, write_back
from ethobt.learning.insert import LearnedNode
from ethobt.learning.ltm import GOAL
from ethobt.learning.writeback import dbm_edits, policy_edit

TASK = """\
# top comment
ethobt: 1        # version
name:   wb

perception:
  # the PFs
  far:    box.dist > 0.3      # aligned comment
  near:   box.dist <= 0.3
  done:   box_in_goal

state_encoders:
  enc:
    - {name: d, value: box.dist, bins: [0.3]}
    - {name: b, value: box.bearing, bins: [0]}

action_patterns:
  go:   {repeat: [MOVE_F]}    # flow style kept
  turn:
    rules:                    # block style kept
      - {if: "box.bearing > 0",   do: TURN_L}
      - {do: TURN_R}

sbms:
  s:
    goal: done
    learn: {pfs: [far, near], aps: [go, turn]}
    dbms: []      # filled by learning

# trailing comment
"""

LEARNED = """\
# top comment
ethobt: 1        # version
name:   wb

perception:
  # the PFs
  far:    box.dist > 0.3      # aligned comment
  near:   box.dist <= 0.3
  done:   box_in_goal
  far_and_near: (box.dist > 0.3) and (box.dist <= 0.3)

state_encoders:
  enc:
    - {name: d, value: box.dist, bins: [0.3]}
    - {name: b, value: box.bearing, bins: [0]}

action_patterns:
  go:                         # flow style kept
    policy:
      state: enc
      unseen: nearest
      table:
        0,1: MOVE_F
        1,0: TURN_L
        1,1: MOVE_F
  turn:
    rules:                    # block style kept
      - {if: "box.bearing > 0",   do: TURN_L}
      - {do: TURN_R}

sbms:
  s:
    goal: done
    learn: {pfs: [far, near], aps: [go, turn]}
    dbms:         # filled by learning
      - {name: turn_when_far_and_near, pf: far_and_near, ap: turn, next: go, learned: {reliability: 0.812, episodes: 12, method: sprl}}
      - {name: turn, pf: far, ap: turn, next: go, learned: {reliability: 0.85, episodes: 12, method: sprl}}
      - {name: go, pf: near, ap: go, next: null, learned: {reliability: 0.9, episodes: 12, method: sprl}}

# trailing comment
"""

NODES = [
    LearnedNode("near", "go", GOAL, 0.9),
    LearnedNode("far", "turn", "near", 0.85),
    LearnedNode("far+near", "turn", "near", 0.8123),
]


def load(tmp_path: Path, text: str = TASK) -> LoadedTask:
    path = tmp_path / "wb.yaml"
    path.write_text(text, encoding="utf-8")
    return load_task(path)


def learned_text(loaded: LoadedTask, nodes: list[LearnedNode] = NODES) -> str:
    edits = dbm_edits(loaded.task, "s", nodes, episodes=12, method="sprl")
    table = {"0,1": "MOVE_F", "1,0": "TURN_L", "1,1": "MOVE_F"}
    edits.append(policy_edit("go", "enc", table))
    return apply_edits(loaded.document, edits)


def test_learned_nodes_are_spliced_in_and_everything_else_is_kept(tmp_path: Path) -> None:
    assert learned_text(load(tmp_path)) == LEARNED


def test_write_back_keeps_a_backup_and_a_second_run_never_duplicates(tmp_path: Path) -> None:
    loaded = load(tmp_path)
    backup = write_back(loaded.document, learned_text(loaded))
    assert backup.read_text() == TASK
    assert loaded.path.read_text() == LEARNED
    again = load_task(loaded.path)
    assert [d.name for d in again.task.sbms["s"].dbms] == ["turn_when_far_and_near", "turn", "go"]
    assert learned_text(again) == LEARNED  # same nodes: nothing changes
    updated = [LearnedNode("near", "go", GOAL, 0.95), *NODES[1:]]
    text = learned_text(again, updated)
    changed = [
        (a, b) for a, b in zip(LEARNED.splitlines(), text.splitlines(), strict=True) if a != b
    ]
    assert len(changed) == 1 and "reliability: 0.95" in changed[0][1]
    assert text.count("pf: near") == 1


def test_crash_while_replacing_leaves_the_original(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    loaded = load(tmp_path)
    real_replace = os.replace

    def crash(src: str, dst: str | Path) -> None:
        if Path(dst) == loaded.path:
            raise OSError("power cut")
        real_replace(src, dst)

    monkeypatch.setattr("ethobt.base.fileio.os.replace", crash)
    with pytest.raises(PathError, match="power cut"):
        write_back(loaded.document, learned_text(loaded))
    assert loaded.path.read_text() == TASK
    assert sorted(p.name for p in tmp_path.iterdir()) == ["wb.yaml", "wb.yaml.bak"]


def test_crash_while_writing_leaves_the_original(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    loaded = load(tmp_path)

    def crash(fd: int) -> None:
        raise OSError("disk full")

    monkeypatch.setattr("ethobt.base.fileio.os.fsync", crash)
    with pytest.raises(PathError, match="disk full"):
        write_back(loaded.document, learned_text(loaded))
    assert loaded.path.read_text() == TASK
    assert [p.name for p in tmp_path.iterdir()] == ["wb.yaml"]


def test_a_file_edited_on_disk_after_loading_is_not_overwritten(tmp_path: Path) -> None:
    loaded = load(tmp_path)
    edited = TASK.replace("# top comment", "# edited meanwhile")
    loaded.path.write_text(edited)
    with pytest.raises(TaskFileError, match="changed on disk since it was loaded"):
        write_back(loaded.document, learned_text(loaded))
    assert loaded.path.read_text() == edited


def test_a_result_that_does_not_validate_is_not_written(tmp_path: Path) -> None:
    loaded = load(tmp_path)
    broken = LEARNED.replace("ap: go, next: null", "ap: fly, next: null")
    with pytest.raises(TaskFileError, match="would not validate: .*unknown action pattern 'fly'"):
        write_back(loaded.document, broken)
    assert loaded.path.read_text() == TASK
    assert [p.name for p in tmp_path.iterdir()] == ["wb.yaml"]
