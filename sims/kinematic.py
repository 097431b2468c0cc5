"""A fast 2-D kinematic arena (numpy only) for PBIG and battery charging.

A disc robot moves by the primitives of Table 2 of the ASM paper; a box is
pushed by contact (it moves away from the robot's centre by the overlap, so an
off-centre hit pushes it off-line); a forward camera with a limited field of
view sees box, goal zone and dock. Out-of-sight objects are reported from
memory (their last sighting, dead-reckoned into the robot frame; a remembered box
that the robot pushes moves with the push), which is what the paper's
Bayes-filter logical sensors provide; the physics world (``sims/bullet.py``)
estimates the same with a real filter.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from ethobt.base.errors import InvalidInput
from ethobt.dsl.world import (
    TABLE2_PRIMITIVES,
    UNKNOWN_DISTANCE,
    PerceptLayout,
    Percepts,
    PerceptVector,
    Primitive,
    wrap_degrees,
)
from ethobt.sims import arena
from ethobt.sims.arena import ARENA_PERCEPTS
from ethobt.sims.kinematic_math import atan2, hypot
from ethobt.sims.params import ArenaParams, resolve

#: The slots of this world's percept vectors: the arena's percepts, then the ground truth.
LAYOUT = PerceptLayout(
    (*(p.name for p in ARENA_PERCEPTS), "true.robot.x", "true.robot.y", "true.robot.heading",
     "true.box.x", "true.box.y")
)  # fmt: skip


def relative(pose: tuple[float, float, float], point: tuple[float, float]) -> tuple[float, float]:
    """(bearing in degrees, positive to the left; distance in metres) of a point from a pose.

    The angle and the distance are :func:`ethobt.sims.kinematic_math.atan2` and
    :func:`~ethobt.sims.kinematic_math.hypot`, which the batched arena computes with the same
    bits (docs/scaling.md)."""
    dx, dy = point[0] - pose[0], point[1] - pose[1]
    return wrap_degrees(math.degrees(atan2(dy, dx)) - pose[2]), hypot(dx, dy)


def pushed(robot: tuple[float, float], box: tuple[float, float]) -> tuple[float, float] | None:
    """Where a box overlapping the robot at ``robot`` is pushed (out by the overlap, stopped by
    the walls), or None if it does not touch the robot."""
    dx, dy = box[0] - robot[0], box[1] - robot[1]
    dist = hypot(dx, dy)
    reach = arena.ROBOT_RADIUS + arena.BOX_HALF
    if dist >= reach or dist == 0.0:
        return None
    push = reach - dist
    limit = arena.HALF_SIZE - arena.BOX_HALF
    return (
        min(limit, max(-limit, box[0] + dx / dist * push)),
        min(limit, max(-limit, box[1] + dy / dist * push)),
    )


class KinematicWorld:
    """The 2 m x 2 m arena of Sec. 5.2 with the robot, a box, a goal zone and a dock."""

    def __init__(
        self,
        primitives: Mapping[str, Primitive] = TABLE2_PRIMITIVES,
        seed: int = 0,
        start: str | None = None,
        params: ArenaParams | None = None,
        **fields: object,
    ):
        """``params``: a loaded task's validated parameters; else ``fields`` (``motion_noise=``,
        ...) are validated by :class:`ethobt.sims.params.ArenaParams`, their one definition."""
        p = resolve(ArenaParams, params, fields)
        self.primitives: Mapping[str, Primitive] = dict(primitives)
        self.motion_noise = p.motion_noise
        self.sensor_noise = p.sensor_noise
        self.battery_drain = p.battery_drain
        self.charge_rate = p.charge_rate
        self.half_fov = p.half_fov
        self.camera_range = p.camera_range
        self._seed = seed
        self._start = start or arena.DEFAULT_START
        self.reset(seed, start)

    # --- protocol -------------------------------------------------------------------------
    def reset(self, seed: int | None = None, start: str | None = None) -> Percepts:
        if seed is not None:
            self._seed = seed
        self._rng = np.random.default_rng(self._seed)
        name = start or self._start
        if name not in arena.STARTS:
            known = ", ".join(arena.STARTS)
            raise InvalidInput(f"unknown start configuration '{name}' (known: {known})")
        config = arena.STARTS[name]
        self.pose = config.robot
        self.box = config.box
        self.battery = config.battery
        self.steps = 0
        self._memory: dict[str, tuple[float, float] | None] = dict.fromkeys(("box", "goal", "dock"))
        return self._percepts()

    def act(self, primitive: str) -> Percepts:
        try:
            prim = self.primitives[primitive]
        except KeyError:
            raise InvalidInput(
                f"unknown primitive '{primitive}' (known: {', '.join(self.primitives)})"
            ) from None
        forward, turn = prim.forward / 1000.0, prim.turn
        if self.motion_noise > 0.0:
            forward *= 1.0 + self.motion_noise * float(self._rng.standard_normal())
            turn += abs(prim.turn) * self.motion_noise * float(self._rng.standard_normal())
        self._move(forward, turn)
        self.steps += 1
        self.battery = arena.battery_after(
            self.battery, prim, self._docked(), self.battery_drain, self.charge_rate
        )
        return self._percepts()

    def close(self) -> None:
        pass

    # --- dynamics -------------------------------------------------------------------------
    def _move(self, forward: float, turn: float) -> None:
        x, y, heading = self.pose
        mid = math.radians(heading + turn / 2.0)  # arc approximated at its mid heading
        x, y = x + forward * math.cos(mid), y + forward * math.sin(mid)
        self.pose = (x, y, wrap_degrees(heading + turn))
        self._push_box()

    def _push_box(self) -> None:
        """Contact: the box (a disc for contact purposes) moves out of the robot by the overlap.

        The remembered box moves by the same rule (the robot feels the push, as the bullet
        world's Bayes filter pushes its belief out of the robot's footprint), so a box pushed
        out of view is remembered where it went, not where it was last seen.
        """
        x, y, heading = self.pose
        remembered = self._memory["box"]
        if remembered is not None:
            self._memory["box"] = pushed((x, y), remembered) or remembered
        moved = pushed((x, y), self.box)
        if moved is None:
            return
        self.box = moved
        # A box stopped by the wall pushes the robot back out of it.
        dx, dy = moved[0] - x, moved[1] - y
        dist = hypot(dx, dy)
        reach = arena.ROBOT_RADIUS + arena.BOX_HALF
        if 0.0 < dist < reach:
            back = reach - dist
            self.pose = (x - dx / dist * back, y - dy / dist * back, heading)

    def _docked(self) -> bool:
        x, y, _ = self.pose
        return hypot(x - arena.DOCK_CENTRE[0], y - arena.DOCK_CENTRE[1]) <= arena.DOCK_RADIUS

    # --- perception -----------------------------------------------------------------------
    def _observe(self, name: str, where: tuple[float, float]) -> tuple[bool, float, float]:
        """(seen, bearing, dist) of one object: from the camera, else from memory."""
        bearing, dist = relative(self.pose, where)
        seen = abs(bearing) <= self.half_fov and dist <= self.camera_range
        if seen:
            self._memory[name] = where
            if self.sensor_noise > 0.0:
                bearing += 2.0 * self.sensor_noise * float(self._rng.standard_normal())
                dist *= 1.0 + self.sensor_noise * float(self._rng.standard_normal())
        else:
            remembered = self._memory[name]
            bearing, dist = (
                (0.0, UNKNOWN_DISTANCE) if remembered is None else relative(self.pose, remembered)
            )
        return seen, bearing, dist

    def _percepts(self) -> PerceptVector:
        """This tick's percepts in the slots of :data:`LAYOUT` (the fast path of ethobt)."""
        x, y, heading = self.pose
        gx, gy = arena.GOAL_CENTRE
        in_goal = hypot(self.box[0] - gx, self.box[1] - gy) <= arena.GOAL_RADIUS
        values: list[float | bool] = [
            *self._observe("box", self.box),
            *self._observe("goal", arena.GOAL_CENTRE),
            in_goal,
            *self._observe("dock", arena.DOCK_CENTRE),
            self._docked(), self.battery, x, y, heading,
            max(abs(x), abs(y)) > arena.HALF_SIZE,
            x, y, heading, *self.box,
        ]  # fmt: skip
        return PerceptVector(LAYOUT, values)
