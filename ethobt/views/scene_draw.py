"""Drawing a world's scene (``ethobt.sims.scene.describe``) on matplotlib axes: used by
``ethobt plot`` and by the gymnasium environments' ``render``. Imports no pyplot, so it never
picks a backend. The scene may come from a trace file, so a missing or malformed size falls
back to the arena's default rather than failing the drawing.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from matplotlib.axes import Axes
from matplotlib.patches import Circle, Rectangle, Wedge

#: the true state drawn: ``robot.x/y/heading`` and ``box.x/y`` (a world's percepts)
State = Mapping[str, float | bool]


def number(data: Mapping[str, object], key: str, default: float) -> float:
    """``data[key]`` as a float, or ``default`` where it is missing or not a number."""
    value = data.get(key, default)
    return float(value) if isinstance(value, int | float) else default


def draw_arena(
    ax: Axes,
    scene: Mapping[str, object],
    state: State | None,
    box_start: tuple[float, float] | None = None,
) -> None:
    """Walls, goal, dock, the box (and where it started) and the robot with its camera's field
    of view; ``state`` holds ``robot.x/y/heading`` and ``box.x/y`` (the true state)."""
    half = number(scene, "half_size", 1.0)
    ax.add_patch(Rectangle((-half, -half), 2 * half, 2 * half, fill=False, lw=3, ec="#343a40"))
    for key, colour in (("goal", "#74c0fc"), ("dock", "#ffd43b")):
        g = scene.get(key)
        if isinstance(g, Mapping):
            centre = (number(g, "x", 0.0), number(g, "y", 0.0))
            ax.add_patch(Circle(centre, number(g, "r", 0.0), fc=colour, alpha=0.5, label=key))
    b = number(scene, "box_half", 0.075)
    boxes = [(box_start, 0.3, "box (start)")] if box_start is not None else []
    if state is not None and "box.x" in state:
        boxes.append(((float(state["box.x"]), float(state["box.y"])), 0.9, "box"))
    for (x, y), alpha, label in boxes:
        ax.add_patch(
            Rectangle((x - b, y - b), 2 * b, 2 * b, fc="#c0392b", alpha=alpha, label=label)
        )
    if state is not None and "robot.x" in state:
        _draw_robot(ax, state, scene)
    ax.set_xlim(-half - 0.05, half + 0.05)
    ax.set_ylim(-half - 0.05, half + 0.05)
    ax.set_aspect("equal")


def _draw_robot(ax: Axes, state: State, scene: Mapping[str, object]) -> None:
    x, y = float(state["robot.x"]), float(state["robot.y"])
    heading = float(state["robot.heading"])
    fov, reach = number(scene, "half_fov", 30.0), min(number(scene, "camera_range", 1.0), 0.6)
    ax.add_patch(Wedge((x, y), reach, heading - fov, heading + fov, fc="#fab005", alpha=0.2))
    r = number(scene, "robot_radius", 0.12)
    ax.add_patch(Circle((x, y), r, fc="#495057", alpha=0.8))
    h = math.radians(heading)
    ax.plot([x, x + r * math.cos(h)], [y, y + r * math.sin(h)], color="white", lw=2)
