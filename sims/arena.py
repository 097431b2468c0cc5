"""Arena layout shared by the kinematic and the pybullet worlds.

The 2 m x 2 m playground of Sec. 5.2 of the ASM paper, centred on the origin
(x right, y up, metres; headings in degrees counter-clockwise from +x). Both
backends read this module so that the same named start gives the same scene.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from ethobt.dsl.registry import Percept
from ethobt.dsl.world import Primitive, Terminal

HALF_SIZE = 1.0  # the arena spans [-1, 1] x [-1, 1]
ROBOT_RADIUS = 0.12  # about 0.25 m across
BOX_HALF = 0.075  # a 0.15 m square box
GOAL_CENTRE = (0.0, 0.75)
GOAL_RADIUS = 0.2  # box_in_goal: box centre within this distance of the goal centre
DOCK_CENTRE = (-0.75, -0.75)
DOCK_RADIUS = 0.15  # docked: robot centre within this distance of the dock centre
CAMERA_HALF_FOV = 30.0  # degrees either side of the optical axis
CAMERA_RANGE = 2.5  # metres


def battery_after(
    level: float, primitive: Primitive, docked: bool, drain: float, charge_rate: float
) -> float:
    """Battery level after one primitive: drain ``drain * (0.5 + |forward|/40 mm + |turn|/10°)``,
    then ``charge_rate`` more while docked (both worlds use this model)."""
    moved = abs(primitive.forward) / 40.0 + abs(primitive.turn) / 10.0
    level = max(0.0, level - drain * (0.5 + moved))
    return min(1.0, level + charge_rate) if docked else level


@dataclass(frozen=True)
class StartConfiguration:
    """Initial poses of robot and box (Fig. 12 of the ASM paper)."""

    robot: tuple[float, float, float]  # x, y, heading (deg)
    box: tuple[float, float]
    battery: float = 1.0
    meaning: str = ""  # what it is, for the world kind's declaration and the reference


#: Fig. 12: (a) the box ahead-left of the robot, (b) ahead-right; the goal beyond.
STARTS: Mapping[str, StartConfiguration] = {
    "left": StartConfiguration(
        (0.1, -0.75, 90.0),
        (-0.2, -0.05),
        meaning="Fig. 12 (a): the box ahead-left of the robot, the goal beyond",
    ),
    "right": StartConfiguration(
        (-0.1, -0.75, 90.0), (0.2, -0.05), meaning="Fig. 12 (b): the box ahead-right of the robot"
    ),
    "low_battery": StartConfiguration(
        (0.1, -0.75, 90.0), (-0.2, -0.05), battery=0.3, meaning="as 'left', battery at 0.3"
    ),
    # As after recharging.
    "docked": StartConfiguration(
        (*DOCK_CENTRE, 0.0),
        (-0.2, -0.05),
        meaning="on the charging dock facing +x, neither box nor goal in view",
    ),
}
DEFAULT_START = "left"

#: What the arena worlds report (the same names and units in both, docs/dsl.md).
ARENA_PERCEPTS = (
    Percept("box.seen", "flag", "the box is in the camera's view"),
    Percept("box.bearing", "deg", "direction of the box, positive to the left; 0 until first seen"),
    Percept(
        "box.dist", "m", "distance to the box (from memory when out of view); 10 until first seen"
    ),
    Percept("goal.seen", "flag", "the goal zone is in view"),
    Percept(
        "goal.bearing",
        "deg",
        "direction of the goal zone, positive to the left; 0 until first seen",
    ),
    Percept(
        "goal.dist",
        "m",
        "distance to the goal zone (from memory when out of view); 10 until first seen",
    ),
    Percept("box_in_goal", "flag", "the box's centre is inside the goal zone"),
    Percept("dock.seen", "flag", "the charging dock is in view"),
    Percept(
        "dock.bearing", "deg", "direction of the dock, positive to the left; 0 until first seen"
    ),
    Percept(
        "dock.dist", "m", "distance to the dock (from memory when out of view); 10 until first seen"
    ),
    Percept("docked", "flag", "the robot stands on the dock (and charges)"),
    Percept(
        "battery.level",
        "0-1",
        "battery charge, 1 = full; each primitive drains battery_drain · (0.5 + "
        "|forward|/40 mm + |turn|/10°), docked it gains charge_rate a tick",
    ),
    Percept("robot.x", "m", "the robot's position (odometry), x right"),
    Percept("robot.y", "m", "the robot's position (odometry), y up"),
    Percept("robot.heading", "deg", "the robot's heading, counter-clockwise from +x"),
    Percept("out_of_arena", "flag", "the robot left the arena (the run ends)"),
)

#: Leaving the arena ends an episode, as a failure.
TERMINALS = (Terminal("out_of_arena", False, "out_of_arena", "the robot left the arena"),)
