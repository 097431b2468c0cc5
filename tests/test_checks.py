"""validate checks a task against its world before a run (ethobt/dsl/checks.py); arm worlds."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

import ethobt
from cli import app
from tests.conftest import TASKS


def test_a_two_joint_model_on_the_three_joint_arm_is_caught_before_the_run() -> None:
    for command in ("validate", "run"):
        result = CliRunner().invoke(
            app, [command, str(TASKS / "arm_reach.yaml"), "--world", "arm3"]
        )
        assert result.exit_code == 2
        first = result.stderr.splitlines()[0]
        assert first.startswith(f"{TASKS / 'arm_reach.yaml'}:29:20: 'reach_a' moves 2 joints")
        assert "world 'arm3' has 3; use world arm" in first


def test_an_rnnpb_pattern_on_a_world_without_joints_is_caught() -> None:
    errors = ethobt.validate(TASKS / "arm_reach.yaml", backend="kinematic")
    messages = [e.message for e in errors]
    assert any(
        "moves 2 joints; world 'kinematic' has none (worlds with 2 joints: arm)" in m
        for m in messages
    ), messages
    assert any("unknown percept 'goal_A.visible' for world 'kinematic'" in m for m in messages)


def test_a_bad_pb_is_an_error_of_validate_not_of_the_run(tmp_path: Path) -> None:
    text = (TASKS / "arm_reach.yaml").read_text().replace("pb: [0.838, 0.894]", "pb: [0.838]")
    path = tmp_path / "arm_reach.yaml"
    path.write_text(text.replace("../demos/", str(TASKS.parent / "demos") + "/"))
    (err,) = ethobt.validate(path)
    assert (err.line, err.col) == (31, 20) and "pb must be 2 values" in err.message


def test_the_three_joint_arm_reaches_with_its_own_task() -> None:
    result = CliRunner().invoke(
        app, ["run", str(TASKS / "arm3_reach.yaml"), "--start", "B", "--quiet"]
    )
    assert result.exit_code == 0, result.output
    assert result.output.startswith("success: goal of 'reach' reached")


def test_world_params_reach_the_world_with_their_declared_types(tmp_path: Path) -> None:
    text = (TASKS / "arm3_reach.yaml").read_text()
    text = text.replace("max_steps: 80}", "max_steps: 80, params: {lag: 2}}")
    path = tmp_path / "lagged.yaml"
    path.write_text(text.replace("../demos/", str(TASKS.parent / "demos") + "/"))
    result = CliRunner().invoke(app, ["run", str(path), "--quiet"])  # lag 2.0 would break
    assert result.exit_code == 0 and result.output.startswith("success"), result.output


def test_a_trace_of_an_arm_run_records_joint_targets(tmp_path: Path) -> None:
    trace = tmp_path / "t.jsonl"
    args = ["run", str(TASKS / "arm_reach.yaml"), "--quiet", "--trace", str(trace)]
    assert CliRunner().invoke(app, args).exit_code == 0
    lines = [json.loads(line) for line in trace.read_text().splitlines()[1:]]
    ticks = [line for line in lines if "tick" in line]  # the last line is the result
    assert len(ticks) == 37 and all(len(t["selected"]["action"]) == 2 for t in ticks)


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--start", "middle"], "--start: unknown start 'middle' for world 'kinematic'"),
        (["--world", "kinematik"], "did you mean 'kinematic'"),
        (["--max-steps", "0"], "--max-steps"),
        (["--snapshot-every", "0"], "--snapshot-every"),
        (["--seed", "-1"], "--seed"),
    ],
)
def test_run_refuses_options_out_of_range(args: list[str], fragment: str) -> None:
    result = CliRunner().invoke(app, ["run", str(TASKS / "pbig.yaml"), *args])
    assert result.exit_code == 2
    assert fragment in result.stderr and "Traceback" not in result.output
