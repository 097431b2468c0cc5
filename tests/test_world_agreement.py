"""The kinematic and the pybullet world agree on the same primitive sequence.

Tolerances (docs/physics-world.md): without contact, robot position within 3 cm and
heading within 3 deg over 0.9 m of driving (measured: 1.3 cm, 0.9 deg); the untouched
box stays put (1 mm). The perceived bearing and distance of a box fully in view agree
with ground truth within 5 deg and 15 %.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import pytest

from ethobt.sims.bullet import BulletWorld
from ethobt.sims.kinematic import KinematicWorld, relative

#: Drives away from the box of the ``left`` start with all ten primitives.
NO_CONTACT = (
    ["TURN_R"] * 6 + ["MOVE_F"] * 6 + ["MOVE_FFR"] * 4 + ["MOVE_FR"] * 3 + ["BACK"] * 3
    + ["BACK_L"] * 2 + ["BACK_R"] * 2 + ["TURN_L"] * 12 + ["MOVE_FL"] * 4 + ["MOVE_FFL"] * 4
)  # fmt: skip

#: Heads for the box of the ``left`` start, keeping it in view.
APPROACH = ["MOVE_FFL"] * 4 + ["MOVE_F"] * 7


@pytest.fixture(scope="module")
def bullet() -> Iterator[BulletWorld]:
    w = BulletWorld()
    yield w
    w.close()


def test_robot_and_box_poses_agree_without_contact(bullet: BulletWorld) -> None:
    kinematic = KinematicWorld()
    bullet.reset(start="left")
    kinematic.reset(start="left")
    for prim in NO_CONTACT:
        p, q = bullet.act(prim), kinematic.act(prim)
        where = math.dist(
            (p["true.robot.x"], p["true.robot.y"]), (q["true.robot.x"], q["true.robot.y"])
        )
        assert where < 0.03, prim
        turn = (p["true.robot.heading"] - q["true.robot.heading"] + 180.0) % 360.0 - 180.0
        assert abs(turn) < 3.0, prim
        box = math.dist((p["true.box.x"], p["true.box.y"]), (q["true.box.x"], q["true.box.y"]))
        assert box < 1e-3
    assert p["out_of_arena"] is q["out_of_arena"] is False
    assert p["battery.level"] == pytest.approx(q["battery.level"])


def test_perceived_box_agrees_with_ground_truth_while_in_view(bullet: BulletWorld) -> None:
    kinematic = KinematicWorld()
    bullet.reset(start="left")
    kinematic.reset(start="left")
    compared = 0
    for prim in APPROACH:
        p, q = bullet.act(prim), kinematic.act(prim)
        pose = (p["true.robot.x"], p["true.robot.y"], p["true.robot.heading"])
        true_bearing, true_dist = relative(pose, (p["true.box.x"], p["true.box.y"]))
        assert q["box.seen"] and abs(true_bearing) < 25.0  # fully in view all along
        assert p["box.seen"]
        assert p["box.bearing"] == pytest.approx(true_bearing, abs=5.0)
        assert p["box.dist"] == pytest.approx(true_dist, rel=0.15)
        assert p["box.bearing"] == pytest.approx(q["box.bearing"], abs=5.0)
        assert p["goal.bearing"] == pytest.approx(q["goal.bearing"], abs=5.0)
        assert p["goal.dist"] == pytest.approx(q["goal.dist"], rel=0.15)
        compared += 1
    assert compared == len(APPROACH)
