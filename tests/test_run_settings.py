"""A run's settings are resolved once (ethobt/engine/settings.py) and shared by the command
line, the Python API and the monitor."""

from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner

import ethobt
from cli import app
from ethobt.engine.settings import RunSettings, TraceOptions
from ethobt.sims import make_world
from tests.conftest import TASKS


def test_the_tasks_choices_hold_unless_the_caller_gives_others() -> None:
    task = ethobt.load_task(TASKS / "pbig_learn.yaml").task
    own = RunSettings.resolve(task)
    assert (own.backend, own.world_seed, own.seed, own.start) == ("kinematic", 0, None, None)
    assert own.params == {"motion_noise": 0.05, "sensor_noise": 0.02}
    given = RunSettings.resolve(
        task, backend="bullet", seed=3, start="left", params={"gui": False, "snapshots": None}
    )
    assert (given.backend, given.world_seed, given.seed, given.start) == ("bullet", 3, 3, "left")
    assert given.params == {"motion_noise": 0.05, "sensor_noise": 0.02, "gui": False}


def test_the_command_line_and_the_api_run_the_same_settings(tmp_path: Path) -> None:
    loaded = ethobt.load_task(TASKS / "pbig_learn.yaml")
    trace = tmp_path / "t.jsonl"
    settings = RunSettings.resolve(loaded.task, seed=4, start="right", trace=TraceOptions(trace))
    world = make_world(
        settings.backend,
        primitives=loaded.task.primitive_table(),
        seed=settings.world_seed,
        start=settings.world_start,
        **settings.params,
    )
    result = ethobt.run(loaded.task, world, loaded.path.parent, settings=settings)
    args = ["run", str(loaded.path), "--seed", "4", "--start", "right", "--quiet"]
    done = CliRunner().invoke(app, [*args, "--trace", str(trace)])
    assert done.stdout.strip() == (
        f"{'success' if result.success else 'failure'}: {result.message} "
        f"after {result.steps} primitives"
    )
    assert len(trace.read_text().splitlines()) == result.steps + 2  # header, ticks, result
