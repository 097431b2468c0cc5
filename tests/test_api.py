"""The Python API mirrors the CLI: validate, render, learn; Evaluation read by name."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

import ethobt
from ethobt.engine.kinds.policy import PolicyPattern
from ethobt.sims.kinematic import KinematicWorld
from tests.conftest import TASKS


def test_validate_returns_the_positioned_errors_of_the_cli(tmp_path: Path) -> None:
    assert ethobt.validate(TASKS / "pbig.yaml") == []
    bad = tmp_path / "bad.yaml"
    bad.write_text((TASKS / "pbig.yaml").read_text().replace("box.dist > 0.3", "box.far", 1))
    (err,) = ethobt.validate(bad)
    assert (err.path, err.line, err.col) == (bad, 29, 30)
    assert "unknown percept 'box.far'" in err.message


def test_render_gives_what_show_tree_prints() -> None:
    loaded = ethobt.load_task(TASKS / "pbig.yaml")
    assert ethobt.render(loaded).startswith("pbig\n└── SBM pbig")
    assert ethobt.render(loaded, "mermaid").startswith("flowchart")
    percepts = KinematicWorld().reset(start="right")
    assert '"selected"' in ethobt.render(loaded.task, "json", percepts)
    with pytest.raises(ValueError, match="unknown format"):
        ethobt.render(loaded, "svg")


def test_evaluation_reads_by_name_and_by_index() -> None:
    task = ethobt.load_task(TASKS / "pbig.yaml").task
    ev = ethobt.evaluate(task, KinematicWorld().reset(start="right"))
    assert ev.selected.sbm == "pbig" and ev.selected.dbm == "move_to_box"
    assert ev.dbm == 1 and ev.sbm == 0  # index access stays
    pbig = ev.sbms["pbig"]
    assert pbig.value == ev.sbm_values[0] and pbig.selected
    move = pbig.dbms["move_to_box"]
    assert (move.value, move.passed, move.selected) == (
        ev.dbm_values[0][1],
        ev.dbm_passed[0][1],
        True,
    )
    assert not pbig.dbms["push"].selected
    assert ev.pfs["box_far"] == 1.0 and ev.pfs["lined_up"] == 0.0


def test_learn_learns_and_writes_back(tmp_path: Path) -> None:
    path = tmp_path / "pbig_learn.yaml"
    shutil.copy(TASKS / "pbig_learn.yaml", path)
    run = ethobt.learn(path, KinematicWorld(), ap="move_to_box", episodes=3, seed=2)
    assert 1 <= len(run.episodes) <= 3 and run.verified and run.written
    ap = ethobt.load_task(path).task.action_patterns["move_to_box"]
    assert isinstance(ap, PolicyPattern) and ap.policy.table
    with pytest.raises(ValueError, match="exactly one"):
        ethobt.learn(path, KinematicWorld())
