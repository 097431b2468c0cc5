"""tasks/arm_reach.yaml: one SBM picks reach-A or reach-B and runs the rnnpb action patterns."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

import ethobt
from cli import app
from ethobt.sims.arm import VirtualArmWorld
from tests.conftest import TASKS

TASK = TASKS / "arm_reach.yaml"


@pytest.mark.parametrize("goal", ["A", "B"])
def test_arm_reach_picks_and_runs_the_imitated_movement(goal: str) -> None:
    task = ethobt.load_task(TASK).task
    world = VirtualArmWorld(task.primitive_table(), seed=0, start=goal)
    result = ethobt.run(task, world, base_dir=TASKS, start=goal)
    assert result.success and result.reason == "goal"
    assert result.final[f"at_goal_{goal}"] and result.final[f"goal_{goal}.visible"]
    assert [seg.ap for seg in result.timeline] == [f"reach_{goal.lower()}"]
    # the movement waits ~10 steps, moves for 30 and is within 0.05 of the goal near step 37
    assert 30 <= result.steps <= 42


def test_arm_reach_runs_from_the_command_line() -> None:
    result = CliRunner().invoke(app, ["run", str(TASK), "--start", "B", "--quiet"])
    assert result.exit_code == 0 and result.output.startswith("success")
