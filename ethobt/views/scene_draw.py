"""Drawing a world's scene (``ethobt.sims.scene.describe``) on matplotlib axes: used by
``ethobt plot``
and by the gymnasium environments' ``render``. Imports no pyplot, so it never picks a backend.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from matplotlib.patches import Circle, Rectangle, Wedge


def draw_arena(
    ax: Any,
    scene: Mapping[str, Any],
    state: Mapping[str, Any] | None,
    box_start: tuple[float, float] | None = None,
) -> None:
    """Walls, goal, dock, the box (and where it started) and the robot with its camera's field
    of view; ``state`` holds ``robot.x/y/heading`` and ``box.x/y`` (the true state)."""
    half = float(scene.get("half_size", 1.0))
    ax.add_patch(Rectangle((-half, -half), 2 * half, 2 * half, fill=False, lw=3, ec="#343a40"))
    for key, colour in (("goal", "#74c0fc"), ("dock", "#ffd43b")):
        if key in scene:
            g = scene[key]
            ax.add_patch(Circle((g["x"], g["y"]), g["r"], fc=colour, alpha=0.5, label=key))
    b = float(scene.get("box_half", 0.075))
    boxes = [(box_start, 0.3, "box (start)")] if box_start is not None else []
    if state is not None and "box.x" in state:
        boxes.append(((state["box.x"], state["box.y"]), 0.9, "box"))
    for (x, y), alpha, label in boxes:
        ax.add_patch(
            Rectangle((x - b, y - b), 2 * b, 2 * b, fc="#c0392b", alpha=alpha, label=label)
        )
    if state is not None and "robot.x" in state:
        _draw_robot(ax, state, scene)
    ax.set_xlim(-half - 0.05, half + 0.05)
    ax.set_ylim(-half - 0.05, half + 0.05)
    ax.set_aspect("equal")


def _draw_robot(ax: Any, state: Mapping[str, Any], scene: Mapping[str, Any]) -> None:
    x, y, heading = state["robot.x"], state["robot.y"], state["robot.heading"]
    fov, reach = float(scene.get("half_fov", 30.0)), min(float(scene.get("camera_range", 1)), 0.6)
    ax.add_patch(Wedge((x, y), reach, heading - fov, heading + fov, fc="#fab005", alpha=0.2))
    r = float(scene.get("robot_radius", 0.12))
    ax.add_patch(Circle((x, y), r, fc="#495057", alpha=0.8))
    h = math.radians(heading)
    ax.plot([x, x + r * math.cos(h)], [y, y + r * math.sin(h)], color="white", lw=2)
