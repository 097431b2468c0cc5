"""Static geometry of a world for drawing it (monitor, plots): plain JSON data.

Recorded in the trace header (``scene``), so that a trace is drawn without importing a
simulator; the moving parts (robot, box, joints) come from each tick's ``true`` state.
"""

from __future__ import annotations

from typing import Any

from ethobt.sims import arena


def describe(world: object) -> dict[str, Any] | None:
    """The arena (walls, goal, dock, sizes, camera) or the arm (links, joints); None if unknown."""
    from ethobt.base.arm_geometry import JOINT_RANGE_DEG, LINKS, ArmGeometry

    robot = getattr(world, "robot", None)
    if isinstance(robot, ArmGeometry):  # the arm worlds
        return {
            "kind": "arm",
            "joints": len(robot.init),
            # the two-joint arm's links (Fig. 5); the three-joint arm as a planar schematic
            "links": list(LINKS) if len(robot.init) == 2 else [*LINKS, 0.6],
            "joint_range_deg": JOINT_RANGE_DEG,
            "goals": {name: list(q) for name, q in robot.goals.items()},
        }
    camera = getattr(world, "camera", world)  # the physics world keeps it in its camera model
    half_fov = getattr(camera, "half_fov", None)
    camera_range = getattr(world, "camera_range", None)
    if half_fov is not None and camera_range is not None:
        return {
            "kind": "arena",
            "half_size": arena.HALF_SIZE,
            "goal": {"x": arena.GOAL_CENTRE[0], "y": arena.GOAL_CENTRE[1], "r": arena.GOAL_RADIUS},
            "dock": {"x": arena.DOCK_CENTRE[0], "y": arena.DOCK_CENTRE[1], "r": arena.DOCK_RADIUS},
            "robot_radius": arena.ROBOT_RADIUS,
            "box_half": arena.BOX_HALF,
            "half_fov": float(half_fov),
            "camera_range": float(camera_range),
        }
    return None
