"""tasks/arm_reach.yaml: one SBM picks reach-A or reach-B and runs the rnnpb action patterns."""

from __future__ import annotations

from pathlib import Path
from typing import get_args

import pytest
from ruamel.yaml import YAML

import ethobt
from ethobt.spec import Task, WorldSpec
from sims.arm import VirtualArmWorld

TASK = Path(__file__).resolve().parent.parent / "tasks" / "arm_reach.yaml"


def _task() -> Task:
    """The task as written; validated with a kinematic backend where 'arm' is not wired yet."""
    if "arm" in get_args(WorldSpec.model_fields["backend"].annotation):
        return ethobt.load_task(TASK).task
    data = YAML(typ="safe").load(TASK.read_text())
    data["world"]["backend"] = "kinematic"
    return Task.model_validate(data)


@pytest.mark.parametrize("goal", ["A", "B"])
def test_arm_reach_picks_and_runs_the_imitated_movement(goal: str) -> None:
    task = _task()
    world = VirtualArmWorld(task.primitive_table(), seed=0, start=goal)
    result = ethobt.run(task, world, base_dir=TASK.parent, start=goal)
    assert result.success and result.reason == "goal"
    assert result.final[f"at_goal_{goal}"] and result.final[f"goal_{goal}.visible"]
    assert [seg.ap for seg in result.timeline] == [f"reach_{goal.lower()}"]
    # the movement waits ~10 steps, moves for 30 and is within 0.05 of the goal near step 37
    assert 30 <= result.steps <= 42
