"""Drawing a world's scene (its kind's ``scene``, e.g. ``ethobt.sims.scene.describe``) on
matplotlib axes: used by ``ethobt plot`` and by the gymnasium environments' ``render``. The
scene names its walls, zones and bodies, so nothing here knows a world. Imports no pyplot, so
it never picks a backend.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from matplotlib.axes import Axes
from matplotlib.patches import Circle, Rectangle, Wedge

from ethobt.dsl.world import scene_pose


def body_position(body: Mapping[str, Any], state: Mapping[str, Any]) -> tuple[float, float] | None:
    """Where a scene's body is in a true state (``NAME.x``, ``NAME.y``), if the state has it."""
    x, y = f"{body['name']}.x", f"{body['name']}.y"
    return (float(state[x]), float(state[y])) if x in state and y in state else None


def draw_arena(
    ax: Axes,
    scene: Mapping[str, Any],
    state: Mapping[str, Any] | None,
    first: Mapping[str, Any] | None = None,
) -> None:
    """Walls, zones, bodies (and where they were in ``first``) and the robot with its camera's
    field of view; ``state`` holds the pose the scene names and each body's ``NAME.x/y``."""
    half = float(scene.get("half_size", 1.0))
    ax.add_patch(Rectangle((-half, -half), 2 * half, 2 * half, fill=False, lw=3, ec="#343a40"))
    for zone in scene.get("zones", ()):
        centre = (zone["x"], zone["y"])
        ax.add_patch(Circle(centre, zone["r"], fc=zone["colour"], alpha=0.5, label=zone["name"]))
    for body in scene.get("bodies", ()):
        b, name = float(body["half"]), body["name"]
        places = [(first, 0.3, f"{name} (start)"), (state, 0.9, name)]
        for where, alpha, label in places:
            xy = None if where is None else body_position(body, where)
            if xy is not None:
                x, y = xy
                ax.add_patch(
                    Rectangle((x - b, y - b), 2 * b, 2 * b, fc=body["colour"], alpha=alpha,
                              label=label)  # fmt: skip
                )
    pose = scene_pose(scene)
    if state is not None and pose is not None and pose[0] in state:
        _draw_robot(ax, [float(state[k]) for k in pose], scene)
    ax.set_xlim(-half - 0.05, half + 0.05)
    ax.set_ylim(-half - 0.05, half + 0.05)
    ax.set_aspect("equal")


def _draw_robot(ax: Axes, pose: list[float], scene: Mapping[str, Any]) -> None:
    x, y, heading = pose
    fov, reach = float(scene.get("half_fov", 30.0)), min(float(scene.get("camera_range", 1)), 0.6)
    ax.add_patch(Wedge((x, y), reach, heading - fov, heading + fov, fc="#fab005", alpha=0.2))
    r = float(scene.get("robot_radius", 0.12))
    ax.add_patch(Circle((x, y), r, fc="#495057", alpha=0.8))
    h = math.radians(heading)
    ax.plot([x, x + r * math.cos(h)], [y, y + r * math.sin(h)], color="white", lw=2)
