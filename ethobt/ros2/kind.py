"""The ``ros2`` world kind: a robot (or ``ethobt ros2 sim``) reached over ROS 2 topics.

Its percepts are the arena's (declared by the ``kinematic`` kind, looked up in the kind table
by name: this plug-in imports no other), read from the topics of
:data:`ethobt.ros2.contract.CONTRACT`, plus ``robot.silent``, the terminal percept of a robot
that stopped talking. Building the world imports rclpy (the ``[ros2]`` extra); validating a
task does not.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ethobt.base.errors import InvalidInput
from ethobt.dsl.registry import WORLDS, Percept, WorldKind
from ethobt.dsl.world import TABLE2_PRIMITIVES, Primitive, Terminal, World
from ethobt.ros2.contract import CONTRACT, REFUSED, SILENT
from ethobt.ros2.params import Ros2Params

_ARENA = WORLDS["kinematic"]
_CONTRACT_NAMES = {s.percept for s in CONTRACT}

PERCEPTS = (
    *(p for p in _ARENA.percepts if p.name in _CONTRACT_NAMES),
    Percept(SILENT, "flag", "no fresh message on a percept's topic within world.params.silence"),
    Percept(REFUSED, "flag", "the robot rejected or aborted an action goal, or refused a cancel"),
)
TERMINALS = (
    *_ARENA.terminals,
    Terminal(SILENT, False, "silent", "the robot went silent"),
    Terminal(REFUSED, False, "refused", "the robot refused an action goal"),
)


def _build(primitives: Mapping[str, Primitive], **kw: Any) -> World:
    try:
        from ethobt.ros2.world import Ros2World
    except ImportError as err:
        raise InvalidInput(
            f"the ros2 world needs the [ros2] extra (pip install 'ethobt[ros2]'): {err}"
        ) from None
    return Ros2World(primitives, **kw)


ROS2 = WorldKind(
    "ros2",
    "a robot over ROS 2: percepts from topics, primitives as Twists on cmd_vel or action goals",
    _build,
    PERCEPTS,
    {},
    None,
    Ros2Params,
    terminals=TERMINALS,
    primitives=TABLE2_PRIMITIVES,
)
