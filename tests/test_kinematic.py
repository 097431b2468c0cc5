"""The kinematic arena: Table 2 motion, box contact, camera, memory, battery, overruns."""

from __future__ import annotations

import math

import pytest

from ethobt.dsl.world import UNKNOWN_DISTANCE, World, wrap_degrees
from ethobt.sims import arena
from ethobt.sims.backends import KINEMATIC
from ethobt.sims.kinematic import KinematicWorld, relative


def test_it_is_a_world_reporting_every_percept_name() -> None:
    world = KinematicWorld()
    assert isinstance(world, World)
    assert {k for k in world.reset() if not k.startswith("true.")} == KINEMATIC.percept_names()


def test_wrap_and_relative_bearing() -> None:
    assert wrap_degrees(190.0) == -170.0
    assert wrap_degrees(-180.0) == 180.0
    bearing, dist = relative((0.0, 0.0, 90.0), (-1.0, 1.0))
    assert bearing == pytest.approx(45.0)
    assert dist == pytest.approx(math.sqrt(2))


def test_primitives_move_the_robot_by_table2() -> None:
    world = KinematicWorld(start="left")
    x0, y0, h0 = world.pose
    world.act("MOVE_F")  # 40 mm straight ahead (heading 90 = +y)
    assert world.pose == pytest.approx((x0, y0 + 0.04, h0))
    world.act("TURN_L")
    assert world.pose[2] == pytest.approx(h0 + 5.0)
    world.act("BACK_R")  # 20 mm back, 5 degrees right
    assert world.pose[2] == pytest.approx(h0)


def test_unknown_primitive_and_start_are_clear_errors() -> None:
    world = KinematicWorld()
    with pytest.raises(ValueError, match="unknown primitive 'JUMP'"):
        world.act("JUMP")
    with pytest.raises(ValueError, match="unknown start configuration 'middle'"):
        world.reset(start="middle")


def test_box_is_pushed_by_contact_and_off_line_when_hit_off_centre() -> None:
    world = KinematicWorld()
    world.reset()
    world.pose, world.box = (0.0, 0.0, 90.0), (0.0, 0.2)
    world.act("MOVE_F")
    assert world.box[0] == pytest.approx(0.0)
    assert world.box[1] == pytest.approx(0.04 + arena.ROBOT_RADIUS + arena.BOX_HALF)
    world.pose, world.box = (0.0, 0.0, 90.0), (0.05, 0.2)
    world.act("MOVE_F")
    assert world.box[0] > 0.05  # pushed sideways as well


def test_camera_sees_only_within_its_field_of_view_and_remembers() -> None:
    world = KinematicWorld(start="left")
    p = world.reset()
    assert p["box.seen"] and p["goal.seen"] and not p["dock.seen"]
    assert p["dock.dist"] == UNKNOWN_DISTANCE  # never seen yet
    seen_bearing = p["box.bearing"]
    for _ in range(12):  # 60 degrees to the right: the box leaves the field of view
        p = world.act("TURN_R")
    assert not p["box.seen"]
    assert p["box.bearing"] == pytest.approx(seen_bearing + 60.0)  # remembered, dead-reckoned


def test_battery_drains_with_motion_and_charges_on_the_dock() -> None:
    world = KinematicWorld(battery_drain=0.01, charge_rate=0.05)
    world.reset()
    level = world.act("MOVE_F")["battery.level"]
    assert level == pytest.approx(1.0 - 0.01 * 1.5)
    world.pose = (*arena.DOCK_CENTRE, 0.0)
    world.battery = 0.5
    p = world.act("TURN_L")
    assert p["docked"]
    assert p["battery.level"] == pytest.approx(0.5 - 0.01 + 0.05)


def test_leaving_the_arena_is_reported() -> None:
    world = KinematicWorld()
    world.reset()
    world.pose = (0.99, 0.0, 0.0)
    assert world.act("MOVE_F")["out_of_arena"]


def test_same_seed_same_noisy_run() -> None:
    def run(seed: int) -> list[float]:
        world = KinematicWorld(motion_noise=0.1, sensor_noise=0.05)
        world.reset(seed=seed)
        return [float(world.act("MOVE_FFL")["box.bearing"]) for _ in range(20)]

    assert run(3) == run(3)
    assert run(3) != run(4)


def test_a_box_pushed_out_of_view_is_remembered_where_the_push_moved_it() -> None:
    """The robot feels its push (the bullet world's filter pushes its belief the same way)."""
    world = KinematicWorld()
    world.reset()
    world.pose, world.box = (0.0, 0.0, 90.0), (0.0, -0.2)  # behind the robot
    world._memory["box"] = world.box  # as last seen
    p = world.act("BACK")
    assert not p["box.seen"] and world.box[1] < -0.2  # pushed back, still out of view
    bearing, dist = relative(world.pose, world.box)
    assert (p["box.bearing"], p["box.dist"]) == pytest.approx((bearing, dist))
