"""The ros2 world's declaration, its topic contract and remapping: no rclpy needed."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from ethobt import load_task
from ethobt.base.errors import InvalidInput
from ethobt.dsl import registry
from ethobt.dsl.world import TABLE2_PRIMITIVES, Primitive
from ethobt.ros2 import contract
from ethobt.ros2.params import Ros2Params
from tests.conftest import TASKS


def test_ros2_world_reports_the_arena_percepts_and_a_silent_flag() -> None:
    kind = registry.world("ros2")
    assert kind.percept_names() == registry.world("kinematic").percept_names() | {
        "robot.silent",
        "robot.refused",
    }
    assert any(t.percept == "robot.silent" and not t.success for t in kind.terminals)
    assert kind.starts == {}  # a robot is not put at a start


def test_the_default_contract_maps_every_arena_percept_once() -> None:
    names = [s.percept for s in contract.CONTRACT]
    assert sorted(names) == sorted(registry.world("kinematic").percept_names())


@pytest.mark.parametrize("rate", [1.0, 7.0, 10.0, 30.0, 100.0, 1000.0])
def test_a_primitive_sent_as_a_twist_comes_back_exactly(rate: float) -> None:
    period = 1.0 / rate
    for prim in [*TABLE2_PRIMITIVES.values(), Primitive(0, 0)]:
        assert contract.primitive_of(*contract.twist_of(prim, period), period) == prim


def test_a_task_remaps_one_percept_to_another_topic_with_its_own_bound() -> None:
    names = registry.world("ros2").percept_names()
    got = contract.sources(
        "battery.level = /base/battery sensor_msgs/msg/BatteryState voltage 2.5; "
        "docked = /dock/state std_msgs/msg/Float64MultiArray data[3]|flag",
        names,
    )
    table = {s.percept: s for s in got}
    assert table["battery.level"] == contract.Source(
        "battery.level", "/base/battery", "sensor_msgs/msg/BatteryState", "voltage", "", 2.5
    )
    assert (table["docked"].field, table["docked"].adapter) == ("data[3]", "flag")
    assert table["robot.x"] == next(s for s in contract.CONTRACT if s.percept == "robot.x")
    bounded = {s.percept: s.bound for s in contract.with_bound(got, 0.05)}
    assert bounded["battery.level"] == 2.5 and bounded["robot.x"] == 0.05


@pytest.mark.parametrize(
    ("topics", "says"),
    [
        ("battery.level /battery", "is not 'PERCEPT = TOPIC"),
        ("speed = /odom nav_msgs/msg/Odometry twist.twist.linear.x", "undeclared percept 'speed'"),
        ("robot.x = /odom nav_msgs/msg/Odometry pose.pose.position.x|yaw", "unknown ros2 adapter"),
    ],
)
def test_a_bad_topics_entry_is_refused_by_name(topics: str, says: str) -> None:
    with pytest.raises(InvalidInput, match=says):
        contract.sources(topics, registry.world("ros2").percept_names())


def test_fields_and_adapters_read_a_message() -> None:
    class Q:
        x, y, z, w = 0.0, 0.0, 0.7071067811865476, 0.7071067811865476

    class Pose:
        orientation = Q()

    class Msg:
        data = [1.0, -12.5, 0.3]
        pose = Pose()

    seen = contract.Source("box.seen", "/d", contract.DETECTION, "data[0]", "flag")
    bearing = contract.Source("box.bearing", "/d", contract.DETECTION, "data[1]")
    heading = contract.Source(
        "robot.heading", "/o", contract.ODOMETRY, "pose.orientation", "yaw_deg"
    )
    assert contract.value_of(Msg(), seen) is True
    assert contract.value_of(Msg(), bearing) == -12.5
    assert contract.value_of(Msg(), heading) == pytest.approx(90.0)


def test_staleness_defaults_to_half_a_tick() -> None:
    assert Ros2Params(rate=100).bound() == pytest.approx(0.005)
    assert Ros2Params(rate=10, staleness=0.2).bound() == 0.2


@pytest.mark.parametrize("name", ["pbig_ros2.yaml", "pbig_charging_ros2.yaml"])
def test_the_ros2_tasks_differ_from_the_arena_tasks_only_in_their_world_block(name: str) -> None:
    over_ros2 = load_task(TASKS / name).task
    direct = load_task(TASKS / name.replace("_ros2", "")).task
    assert over_ros2.world.backend == "ros2" and direct.world.backend == "kinematic"
    assert over_ros2.model_dump(exclude={"world"}) == direct.model_dump(exclude={"world"})


def test_a_bad_ros2_parameter_is_one_positioned_line(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from ethobt.dsl.loading import TaskValidationError

    text = (TASKS / "pbig_ros2.yaml").read_text().replace("{rate: 10}", "{rate: 0}")
    path = tmp_path / "t.yaml"
    path.write_text(text)
    with pytest.raises(TaskValidationError, match=r"t\.yaml:\d+:\d+: .*rate"):
        load_task(path)


def test_without_the_extra_a_ros2_run_says_which_extra_to_install(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    for name in ("rclpy", "ethobt.ros2.world", "ethobt.ros2.node"):
        monkeypatch.setitem(sys.modules, name, None)  # as if rclpy were not installed
    with pytest.raises(InvalidInput, match=r"needs the \[ros2\] extra"):
        registry.world("ros2").build(TABLE2_PRIMITIVES, params=Ros2Params())


def test_without_the_extra_an_mcap_trace_says_which_extra_to_install(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from ethobt.base.errors import EthobtError
    from ethobt.traces.files import trace_output

    monkeypatch.setitem(sys.modules, "mcap_ros2.writer", None)
    with pytest.raises(EthobtError, match=r"needs the \[ros2\] extra"):
        with trace_output(tmp_path / "t.mcap"):
            pass
    assert list(tmp_path.iterdir()) == []  # no file, not even a temporary one
