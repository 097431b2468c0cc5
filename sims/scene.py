"""Static geometry of a world for drawing it (monitor, plots): plain JSON data.

The built-in world kinds' ``scene`` (:attr:`ethobt.dsl.registry.WorldKind.scene`). Recorded in
the trace header (``scene``), so that a trace is drawn without importing a simulator; the
moving parts (the robot, each body, joints) come from each tick's ``true`` state. A plane
scene names what to draw, so the drawing code knows no arena: square walls at ``half_size``,
disc ``zones`` (name, centre, radius, colour), square ``bodies`` (name, half side, colour)
whose centre is the true state's ``NAME.x`` and ``NAME.y``, and the robot's ``pose``
percepts (x, y, heading).
"""

from __future__ import annotations

from ethobt.sims import arena


def describe(world: object) -> dict[str, object] | None:
    """The arena (walls, zones, bodies, sizes, camera) or the arm (links, joints); None if
    unknown."""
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
            "zones": [
                _zone("goal", arena.GOAL_CENTRE, arena.GOAL_RADIUS, "#74c0fc"),
                _zone("dock", arena.DOCK_CENTRE, arena.DOCK_RADIUS, "#ffd43b"),
            ],
            "bodies": [{"name": "box", "half": arena.BOX_HALF, "colour": "#c0392b"}],
            "pose": ["robot.x", "robot.y", "robot.heading"],
            "robot_radius": arena.ROBOT_RADIUS,
            "half_fov": float(half_fov),
            "camera_range": float(camera_range),
        }
    return None


def _zone(name: str, centre: tuple[float, float], radius: float, colour: str) -> dict[str, object]:
    return {"name": name, "x": centre[0], "y": centre[1], "r": radius, "colour": colour}
