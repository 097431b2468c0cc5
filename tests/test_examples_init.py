"""``ethobt examples`` lists and copies the shipped tasks (package data, one copy: the link
``ethobt/examples`` -> ``tasks/``); ``ethobt init`` writes a task that validates and runs."""

from __future__ import annotations

import fnmatch
import tomllib
from pathlib import Path
from urllib.parse import urlparse
from urllib.request import url2pathname

import pytest
from typer.testing import CliRunner, Result

from cli import app
from ethobt.cli import SCHEMA_PATH
from ethobt.cli.examples import SHIPPED, example_path
from tests.conftest import ROOT, TASKS


def invoke(*args: str) -> Result:
    return CliRunner().invoke(app, list(args))


def schema_file(task: Path) -> Path:
    first = task.read_text().splitlines()[0]
    assert first.startswith("# yaml-language-server: $schema=file://")
    return Path(url2pathname(urlparse(first.split("$schema=", 1)[1]).path))


def test_the_examples_are_the_tasks_that_stand_alone_and_the_package_ships_them() -> None:
    alone = {p.stem for p in TASKS.glob("*.yaml") if "../" not in p.read_text().split("\n", 1)[1]}
    assert set(SHIPPED) == alone
    assert all(example_path(n).resolve() == (TASKS / f"{n}.yaml").resolve() for n in SHIPPED)
    patterns = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"][
        "package-data"
    ]["ethobt"]
    names = [f"examples/{p.name}" for p in TASKS.glob("*.yaml")]
    packaged = {Path(n).stem for n in names if any(fnmatch.fnmatch(n, g) for g in patterns)}
    assert packaged == set(SHIPPED)


def test_examples_lists_every_example_with_its_description() -> None:
    result = invoke("examples")
    assert result.exit_code == 0
    assert [line.split()[0] for line in result.output.splitlines()] == list(SHIPPED)
    assert "Fig. 16(b)" in result.output


def test_examples_copy_writes_the_task_with_the_installed_schema_and_it_runs(
    tmp_path: Path,
) -> None:
    assert invoke("examples", "copy", "pbig", str(tmp_path)).exit_code == 0
    copied = tmp_path / "pbig.yaml"
    body = (TASKS / "pbig.yaml").read_text().split("\n", 1)[1]
    assert copied.read_text().split("\n", 1)[1] == body  # all but the schema line
    assert schema_file(copied) == SCHEMA_PATH.resolve()
    run = invoke("run", str(copied), "--quiet")
    assert run.exit_code == 0 and run.output.startswith("success")


def test_examples_copy_refuses_to_overwrite_without_force_and_never_follows_a_link(
    tmp_path: Path,
) -> None:
    target = tmp_path / "charging.yaml"
    target.write_text("mine\n")
    refused = invoke("examples", "copy", "charging", str(tmp_path))
    assert refused.exit_code == 2 and "--force" in refused.stderr and target.read_text() == "mine\n"
    assert invoke("examples", "copy", "charging", str(tmp_path), "--force").exit_code == 0
    assert "name: charging" in target.read_text()
    victim = tmp_path / "victim.txt"
    victim.write_text("keep\n")
    link = tmp_path / "pbig.yaml"
    link.symlink_to(victim)
    linked = invoke("examples", "copy", "pbig", str(tmp_path), "--force")
    assert linked.exit_code == 2 and "symbolic link" in linked.stderr
    assert victim.read_text() == "keep\n" and link.is_symlink()


def test_examples_copy_of_an_unknown_name_names_the_nearest(tmp_path: Path) -> None:
    result = invoke("examples", "copy", "pbgi", str(tmp_path))
    assert result.exit_code == 2 and "did you mean 'pbig'?" in result.stderr


@pytest.mark.parametrize("world", ["kinematic", "bullet"])
def test_init_writes_a_task_that_validates_and_runs_to_success(
    world: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    assert invoke("init", "mytask", "--world", world).exit_code == 0
    task = tmp_path / "mytask.yaml"
    assert "name: mytask" in task.read_text() and f"backend: {world}" in task.read_text()
    assert schema_file(task) == SCHEMA_PATH.resolve()
    assert invoke("validate", "mytask.yaml").exit_code == 0
    run = invoke("run", "mytask.yaml", "--quiet")
    assert run.exit_code == 0 and run.output.startswith("success")
    again = invoke("init", "mytask")
    assert again.exit_code == 2 and "exists" in again.stderr


def test_init_refuses_a_world_the_skeleton_cannot_drive_and_a_bad_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    arm = invoke("init", "reach", "--world", "arm")
    assert arm.exit_code == 2 and "robot.x" in arm.stderr
    bad = invoke("init", "2fast")
    assert bad.exit_code == 2 and "not a task name" in bad.stderr
    assert list(tmp_path.iterdir()) == []
