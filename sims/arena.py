"""Arena layout shared by the kinematic and the pybullet worlds.

The 2 m x 2 m playground of Sec. 5.2 of the ASM paper, centred on the origin
(x right, y up, metres; headings in degrees counter-clockwise from +x). Both
backends read this module so that the same named start gives the same scene.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from ethobt.dsl.world import Primitive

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


#: Fig. 12: (a) the box ahead-left of the robot, (b) ahead-right; the goal beyond.
STARTS: Mapping[str, StartConfiguration] = {
    "left": StartConfiguration(robot=(0.1, -0.75, 90.0), box=(-0.2, -0.05)),
    "right": StartConfiguration(robot=(-0.1, -0.75, 90.0), box=(0.2, -0.05)),
    "low_battery": StartConfiguration(robot=(0.1, -0.75, 90.0), box=(-0.2, -0.05), battery=0.3),
    # On the charging dock, facing +x: neither box nor goal in view (as after recharging).
    "docked": StartConfiguration(robot=(*DOCK_CENTRE, 0.0), box=(-0.2, -0.05)),
}
DEFAULT_START = "left"
