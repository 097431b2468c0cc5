"""Learning in another world: `ethobt learn --world`, the one world builder the command and the
API share, and the `benchmarks/learn_worlds.py` smoke run."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

import ethobt
from benchmarks import learn_worlds
from cli import app
from ethobt.base.errors import EXIT_BAD_INPUT
from ethobt.dsl.loading import load_task
from tests.conftest import TASKS


def copy(folder: Path, name: str = "pbig_learn.yaml") -> Path:
    folder.mkdir(exist_ok=True)
    path = folder / name
    shutil.copy(TASKS / name, path)
    return path


def test_learn_with_an_unregistered_world_is_one_line_and_exit_2(tmp_path: Path) -> None:
    path = copy(tmp_path)
    result = CliRunner().invoke(app, ["learn", str(path), "--ap", "push", "--world", "nope"])
    assert result.exit_code == EXIT_BAD_INPUT
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "unknown world backend 'nope'" in lines[0], result.stderr
    assert "bullet" in lines[0] and "kinematic" in lines[0]  # the kind table's names
    assert path.read_text() == (TASKS / "pbig_learn.yaml").read_text()


def test_learning_world_replaces_the_task_backend_by_the_named_kind() -> None:
    kinematic = load_task(TASKS / "pbig_learn.yaml")
    bullet = load_task(TASKS / "pbig_learn.yaml", "bullet")
    own = ethobt.learning_world(kinematic, seed=4)
    physics = ethobt.learning_world(bullet, "bullet", seed=4)
    try:
        assert type(own).__name__ == "KinematicWorld"
        assert type(physics).__name__ == "BulletWorld"
    finally:
        own.close()
        physics.close()


def test_cli_and_api_learn_and_write_the_same_bytes(tmp_path: Path) -> None:
    by_cli, by_api = copy(tmp_path / "cli"), copy(tmp_path / "api")
    args = ["--ap", "move_to_box", "--seed", "2", "--episodes", "3", "--force"]
    result = CliRunner().invoke(app, ["learn", str(by_cli), *args])
    assert result.exit_code == 0, result.stdout
    run = ethobt.learn(by_api, ap="move_to_box", seed=2, episodes=3, force=True)
    assert run.written
    assert by_cli.read_bytes() == by_api.read_bytes() != (TASKS / "pbig_learn.yaml").read_bytes()
    ltm = "pbig_learn.ltm.json"
    assert (tmp_path / "cli" / ltm).read_bytes() == (tmp_path / "api" / ltm).read_bytes()


def test_learn_worlds_quick_prints_the_table_and_one_record_per_world(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "records.json"
    learn_worlds.main(["--quick", "--json", str(out)])
    printed = capsys.readouterr().out
    assert "| ap:move_to_box | kinematic | 0–0 |" in printed
    assert "run in bullet: every start" in printed and "wall time of each learn call" in printed
    records = json.loads(out.read_text())["records"]
    learned, *runs = records
    assert learned["ap"] == "move_to_box" and learned["learn_world"] == "kinematic"
    assert 1 <= learned["trials"] <= 3 and learned["seconds"] > 0  # a budget of 3 episodes
    assert [r["run_world"] for r in runs] == ["kinematic", "bullet"]
    assert all(r["runs"] == 1 and r["by_start"].keys() == {"left"} for r in runs)
