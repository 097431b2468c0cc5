"""Primitives as ROS 2 action goals against ``ethobt ros2 sim``'s ``/ethobt/hold`` server: a goal
completes, a preempted goal is cancelled (and its end confirmed) before the next primitive goes
out, and a server that rejects, aborts, refuses a cancel or never answers is one line naming
it, with its exit status (docs/ros2.md). The sim node runs as a separate process on loopback, as
in tests/test_ros2_sim.py; every process started here is stopped."""

from __future__ import annotations

import itertools
import re
from pathlib import Path

import pytest

from ethobt.base.errors import EXIT_REFUSED, EXIT_SILENT, InvalidInput
from ethobt.dsl.world import Primitive
from ethobt.ros2.actions import HOLD_ACTION, goal_specs, hold
from ethobt.traces.reader import read_trace
from tests.conftest import TASKS


def test_an_actions_entry_maps_a_primitive_to_a_goal_with_its_own_forward_and_turn() -> None:
    specs = goal_specs(
        f"{hold('MOVE_F', 3)}; TURN_L = /spin pkg/action/Spin a.b=2.5 c=true", ["MOVE_F", "TURN_L"]
    )
    assert specs["MOVE_F"].action == HOLD_ACTION
    values = dict(specs["MOVE_F"].values(Primitive(40, -5)))
    assert values == {"nested_field.float64_value": 40, "nested_field.float32_value": -5,
                      "nested_field.uint32_value": 3.0}  # fmt: skip
    assert specs["TURN_L"].values(Primitive(0, 5)) == (("a.b", 2.5), ("c", True))


@pytest.mark.parametrize(
    ("entry", "says"),
    [
        ("MOVE_F = /hold", "is not 'PRIMITIVE = ACTION PKG/action/TYPE"),
        ("JUMP = /hold pkg/action/Hold", "unknown primitive 'JUMP'"),
        ("MOVE_F = /hold pkg/action/Hold x=fast", "not 'fast'"),
    ],
)
def test_a_bad_actions_entry_is_refused_by_name(entry: str, says: str) -> None:
    with pytest.raises(InvalidInput, match=re.escape(says)):
        goal_specs(entry, ["MOVE_F"])


pytest.importorskip("rclpy")
pytest.importorskip("test_msgs")

from tests.test_ros2_sim import _stop, _task, ethobt, primitives, sim  # noqa: E402


def _over(
    tmp_path: Path, actions: str, *sim_args: str, timeout: str = "2"
) -> tuple[int, str, str, Path]:
    """pbig over ros2 from the left with ``actions``: (status, stdout+stderr, sim log, trace)."""
    trace = tmp_path / "t.jsonl"
    task = _task(tmp_path, "pbig_ros2.yaml", f', goal_timeout: {timeout}, actions: "{actions}"')
    with sim("left", *sim_args) as node:
        run = ethobt("run", str(task), "--quiet", "--trace", str(trace))
        _stop(node)
        assert node.stderr is not None
        log = node.stderr.read()
    return run.returncode, run.stdout + run.stderr, log, trace


def _runs(trace: Path) -> list[tuple[str, int]]:
    """The trace's primitives, as runs of one primitive: (name, ticks)."""
    actions = [str(t["selected"]["action"]) for t in read_trace(trace).ticks]  # type: ignore[index]
    return [(name, len(list(group))) for name, group in itertools.groupby(actions)]


def test_a_goal_held_until_preempted_is_cancelled_before_the_next_primitive_runs(
    tmp_path: Path,
) -> None:
    direct = ethobt("run", str(TASKS / "pbig.yaml"), "--start", "left", "--quiet")
    status, out, log, trace = _over(tmp_path, f"{hold('MOVE_F')}; {hold('TURN_L')}")
    assert status == 0, out + log
    assert primitives(out) == primitives(direct.stdout)  # lock step holds through the goals
    held = [ticks for name, ticks in _runs(trace) if name in ("MOVE_F", "TURN_L")]
    ended = [int(n) for n in re.findall(r"goal \d+: canceled after (\d+) ticks", log)]
    assert ended == held and len(held) > 3, log  # one goal per run, each cancelled at its end
    assert "came while" not in log, log  # no command overlapped a goal still running


def test_a_goal_for_some_ticks_completes_and_the_next_goal_follows(tmp_path: Path) -> None:
    status, out, log, trace = _over(tmp_path, hold("TURN_L", 5))
    assert status == 0, out + log
    assert re.search(
        r"goal 1: succeeded after 5 ticks\ngoal 2: ", log.replace("ethobt ros2 sim: ", "")
    ), log
    assert "came while" not in log, log


@pytest.mark.parametrize(
    ("mode", "status", "says"),
    [
        ("reject", EXIT_REFUSED, f"action server {HOLD_ACTION} rejected the goal for MOVE_F"),
        ("abort", EXIT_REFUSED, f"action server {HOLD_ACTION} aborted the goal for MOVE_F"),
        (
            "refuse",
            EXIT_REFUSED,
            f"action server {HOLD_ACTION} refused to cancel the goal for MOVE_F",
        ),
        (
            "mute",
            EXIT_SILENT,
            f"action server {HOLD_ACTION} did not answer the goal for MOVE_F within 1 s",
        ),
    ],
)
def test_a_faulty_action_server_ends_the_run_with_one_line_naming_it(
    tmp_path: Path, mode: str, status: int, says: str
) -> None:
    done, out, log, trace = _over(tmp_path, hold("MOVE_F"), "--goals", mode, timeout="1")
    assert done == status, out + log
    lines = [line for line in out.strip().splitlines() if not line.startswith("failure:")]
    assert len(lines) == 1 and says in lines[0], out
    result = read_trace(trace).result
    assert result is not None and result["reason"] == ("silent" if mode == "mute" else "refused")
    assert f"after {len(read_trace(trace).ticks)} primitives" in lines[0]
