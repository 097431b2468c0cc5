"""The four built-in world backends, declared for :mod:`ethobt.dsl.registry`.

``pyproject.toml`` names these objects under the ``ethobt.worlds`` entry point group, and
``import sims`` registers them too (a checkout run without reinstalling). The heavy
simulators are imported only when a world is built.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ethobt.dsl.registry import Percept, WorldKind
from ethobt.dsl.world import TABLE2_PRIMITIVES, Primitive, World
from ethobt.sims import arena
from ethobt.sims.arena import ARENA_PERCEPTS, TERMINALS
from ethobt.sims.params import ArenaParams, Arm3Params, ArmParams, BulletParams
from ethobt.sims.scene import describe

ARENA_STARTS = {name: start.meaning for name, start in arena.STARTS.items()}

ARENA_GEOMETRY = {
    "arena": f"{2 * arena.HALF_SIZE:g} m x {2 * arena.HALF_SIZE:g} m, centred on the origin",
    "robot radius": f"{arena.ROBOT_RADIUS:g} m",
    "box": f"{2 * arena.BOX_HALF:g} m square",
    "goal zone": f"centre {arena.GOAL_CENTRE} m, radius {arena.GOAL_RADIUS:g} m",
    "dock": f"centre {arena.DOCK_CENTRE} m, radius {arena.DOCK_RADIUS:g} m",
    "camera": f"±{arena.CAMERA_HALF_FOV:g} deg field of view, {arena.CAMERA_RANGE:g} m range",
}


def _arm_percepts(joints: int, hand: bool) -> tuple[Percept, ...]:
    out = [Percept(f"arm.q{i}", "0-1", f"sensed joint {i}, normalised to its range")
           for i in range(joints)]  # fmt: skip
    out.append(Percept("arm.t", "steps", "control steps since reset"))
    for g in ("A", "B"):
        out.append(Percept(f"at_goal_{g}", "flag", f"the posture is within tolerance of goal {g}"))
        out.append(Percept(f"goal_{g}.visible", "flag", f"goal {g} is the one shown"))
    if hand:
        out.append(Percept("arm.hand.x", "m", "hand position in the arm's plane, x"))
        out.append(Percept("arm.hand.y", "m", "hand position in the arm's plane, y"))
    return tuple(out)


#: an arm has no base: a primitive holds the posture for one control step (``sims/arm.py``)
ARM_PRIMITIVES = {"HOLD": Primitive(0, 0)}

ARM_STARTS = {"A": "goal A is shown", "B": "goal B is shown (no start: drawn from the seed)"}


def _kinematic(primitives: Mapping[str, Primitive], **kw: Any) -> World:
    from ethobt.sims.kinematic import KinematicWorld

    return KinematicWorld(primitives, **kw)


def _bullet(primitives: Mapping[str, Primitive], **kw: Any) -> World:
    from ethobt.sims.bullet import BulletWorld

    return BulletWorld(primitives, **kw)


def _arm(primitives: Mapping[str, Primitive], **kw: Any) -> World:
    from ethobt.sims.arm import VirtualArmWorld

    return VirtualArmWorld(primitives, **kw)


def _arm3(primitives: Mapping[str, Primitive], **kw: Any) -> World:
    from ethobt.sims.arm import BulletArm3World

    return BulletArm3World(primitives, **kw)


KINEMATIC = WorldKind(
    "kinematic",
    "fast 2-D arena (numpy): PBIG and battery charging, camera with memory",
    _kinematic,
    ARENA_PERCEPTS,
    ARENA_STARTS,
    arena.DEFAULT_START,
    ArenaParams,
    geometry=ARENA_GEOMETRY,
    terminals=TERMINALS,
    primitives=TABLE2_PRIMITIVES,
    scene=describe,
)
#: The physics arena's Bayes filter also says how sure it is of each estimate.
BULLET_PERCEPTS = ARENA_PERCEPTS + tuple(
    Percept(f"{thing}.confidence", "0-1", f"belief mass of the {thing} filter near its estimate")
    for thing in ("box", "goal", "dock")
)

BULLET = WorldKind(
    "bullet",
    "the same arena in pybullet: differential drive, rendered camera, Bayes filter",
    _bullet,
    BULLET_PERCEPTS,
    ARENA_STARTS,
    arena.DEFAULT_START,
    BulletParams,
    geometry=ARENA_GEOMETRY,
    terminals=TERMINALS,
    primitives=TABLE2_PRIMITIVES,
    scene=describe,
)
ARM = WorldKind(
    "arm",
    "the RNNPB paper's two-joint virtual arm (kinematic), for rnnpb action patterns",
    _arm,
    _arm_percepts(2, hand=True),
    ARM_STARTS,
    None,
    ArmParams,
    joints=2,
    scene=describe,
    primitives=ARM_PRIMITIVES,
    moves=False,
)
ARM3 = WorldKind(
    "arm3",
    "a NAO-like three-joint arm in pybullet (lag, sensor noise), for rnnpb action patterns",
    _arm3,
    _arm_percepts(3, hand=False),
    ARM_STARTS,
    None,
    Arm3Params,
    joints=3,
    scene=describe,
    primitives=ARM_PRIMITIVES,
    moves=False,
)
BUILTIN_WORLDS = (KINEMATIC, BULLET, ARM, ARM3)
