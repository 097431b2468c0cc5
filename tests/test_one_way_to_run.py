"""One way to run: the Python API and the command line build the same world from the task's
``world:`` block (one :class:`RunSettings`) and give the same episode, for every shipped task
and every start; the same for validate, render and learn."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

import ethobt
from cli import app
from ethobt.dsl import registry
from tests.conftest import TASKS

# The ros2 twins of pbig and pbig_charging need a robot: tests/test_ros2_sim.py runs them
# against `ethobt ros2 sim` and compares them with these direct runs.
SHIPPED = sorted(
    p.name for p in TASKS.glob("*.yaml") if ethobt.load_task(p).task.world.backend != "ros2"
)


def cli(*args: str) -> tuple[int, str]:
    result = CliRunner().invoke(app, list(args))
    return result.exit_code, result.output


def starts_of(name: str) -> list[str | None]:
    """The task's own start (None), then every start its world declares."""
    backend = ethobt.load_task(TASKS / name).task.world.backend
    return [None, *registry.world(backend).starts]


CASES = [(name, start) for name in SHIPPED for start in starts_of(name)]


@pytest.mark.parametrize(("name", "start"), CASES)
def test_the_api_runs_a_shipped_task_as_the_cli_does(name: str, start: str | None) -> None:
    path = TASKS / name
    result = ethobt.run(path, start=start)
    verdict = "success" if result.success else "failure"
    args = ["run", str(path), "--quiet", *(["--start", start] if start else [])]
    code, out = cli(*args)
    assert out == f"{verdict}: {result.message} after {result.steps} primitives\n"
    assert code == (0 if result.success else 1)


def test_the_api_takes_the_task_start_and_seed_not_the_world_defaults() -> None:
    # the newcomer's case: charging.yaml starts at low_battery; a bare KinematicWorld does not
    from ethobt.sims.kinematic import KinematicWorld

    loaded = ethobt.load_task(TASKS / "charging.yaml")
    own = ethobt.run(loaded)
    assert ethobt.run(TASKS / "charging.yaml").steps == own.steps
    assert ethobt.run(loaded.task, KinematicWorld()).steps != own.steps
    again = ethobt.run(TASKS / "pbig.yaml", start="left", seed=3, world="kinematic")
    code, out = cli("run", str(TASKS / "pbig.yaml"), "--start", "left", "--seed", "3", "--quiet")
    assert code == 0 and out.endswith(f"after {again.steps} primitives\n")


@pytest.mark.parametrize("format", ["text", "json", "dot", "mermaid"])
def test_show_tree_prints_what_render_returns(format: str) -> None:
    loaded = ethobt.load_task(TASKS / "pbig.yaml")
    code, out = cli("show-tree", str(TASKS / "pbig.yaml"), "--format", format)
    expected = ethobt.render(loaded, format, width=80) + ("\n" if format == "json" else "")
    assert code == 0 and out == expected


def test_validate_reports_what_the_api_returns(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text((TASKS / "pbig.yaml").read_text().replace("box.dist > 0.3", "box.far", 1))
    (error,) = ethobt.validate(bad)
    result = CliRunner().invoke(app, ["validate", str(bad)])
    assert result.exit_code == 2 and result.stderr == f"{error}\n"


def test_learn_builds_its_world_from_the_task_as_the_cli_does(tmp_path: Path) -> None:
    api, shell = tmp_path / "api.yaml", tmp_path / "cli.yaml"
    for copy in (api, shell):
        shutil.copy(TASKS / "pbig_learn.yaml", copy)
    run = ethobt.learn(api, ap="move_to_box", episodes=3, seed=2)
    code, _ = cli("learn", str(shell), "--ap", "move_to_box", "--episodes", "3", "--seed", "2")
    assert run.written and code == 0
    assert api.read_text() == shell.read_text()
    ltm = [json.loads(p.with_suffix(".ltm.json").read_text()) for p in (api, shell)]
    assert ltm[0] == ltm[1]
