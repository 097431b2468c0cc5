"""A world kind declares its primitives: the reference lists them, and ``validate`` refuses a
moving primitive that an SBM would send to a world whose primitives only hold still."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli import app
from ethobt.dsl import registry
from ethobt.dsl.docgen import reference
from ethobt.dsl.world import TABLE2_PRIMITIVES, Primitive
from tests.conftest import TASKS

ARM_REACH = TASKS / "arm_reach.yaml"


def test_the_arenas_declare_table_2_and_the_arms_a_hold_that_does_not_move() -> None:
    for name in ("kinematic", "bullet"):
        kind = registry.world(name)
        assert kind.primitives == TABLE2_PRIMITIVES and kind.moves
    for name in ("arm", "arm3"):
        kind = registry.world(name)
        assert kind.primitives == {"HOLD": Primitive(0, 0)} and not kind.moves


def test_the_reference_lists_each_worlds_primitives() -> None:
    text = reference()
    arm = text[text.index("### `arm`") : text.index("### `arm3`")]
    assert "| `HOLD` | 0 | 0 |" in arm and "`MOVE_F`" not in arm
    assert "A primitive only holds still here" in arm
    kinematic = text[text.index("### `kinematic`") : text.index("## Observers")]
    assert "| `MOVE_F` | 40 | 0 |" in kinematic and "| `BACK_R` | -20 | -5 |" in kinematic


def _arm_task(tmp_path: Path, reach_b: str) -> Path:
    text = ARM_REACH.read_text()
    text = text.replace(
        "  HOLD: {forward: 0, turn: 0}",
        "  HOLD: {forward: 0, turn: 0}\n  TURN: {forward: 0, turn: 5}",
    )
    text = text.replace(
        "  reach_b: {rnnpb: {model: ../demos/arm2_model.npz, pb: [0.838, 0.894]}}",
        f"  reach_b: {reach_b}",
    )
    path = tmp_path / "arm_reach.yaml"
    path.write_text(text.replace("../demos/", f"{ARM_REACH.parent.parent / 'demos'}/"))
    return path


@pytest.mark.parametrize("world", ["arm", "arm3"])
def test_a_moving_primitive_on_an_arm_is_one_positioned_line_with_exit_status_2(
    tmp_path: Path, world: str
) -> None:
    task = _arm_task(tmp_path, "{repeat: [HOLD, TURN]}")
    result = CliRunner().invoke(app, ["validate", str(task), "--world", world])
    assert result.exit_code == 2
    line = next(x for x in result.output.splitlines() if "primitive 'TURN'" in x)
    assert line.startswith(f"{task}:32:28: ")
    assert f"moves (forward 0 mm, turn 5 deg); world '{world}' has no base" in line


def test_holding_primitives_and_unused_moving_ones_pass_on_an_arm(tmp_path: Path) -> None:
    task = _arm_task(tmp_path, "{repeat: [HOLD]}")
    result = CliRunner().invoke(app, ["validate", str(task)])
    assert result.exit_code == 0, result.output
