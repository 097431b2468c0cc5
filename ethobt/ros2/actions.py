"""Primitives that go out as ROS 2 action goals instead of a Twist: a task's ``actions`` entries.

Each entry maps one primitive to a goal of an action server (docs/ros2.md):
``PRIMITIVE = ACTION PKG/action/TYPE [FIELD=VALUE ...]``, where ``FIELD`` is a path into the
goal (``nested_field.float64_value``) and ``VALUE`` a number, ``true``/``false``, or the
primitive's own ``forward`` (mm) or ``turn`` (degrees). The goal runs while the tree selects the
primitive; switching away cancels it (:mod:`ethobt.ros2.goals`). :data:`HOLD_ACTION` is the
action that ``ethobt ros2 sim`` serves. Nothing here imports rclpy.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass

from ethobt.base.errors import InvalidInput
from ethobt.dsl.world import Primitive
from ethobt.ros2.contract import entries

#: The sim node's action: hold a primitive for some ticks. No Nav2 message wheel exists, so it is
#: typed with the generic ``test_msgs/action/NestedMessage`` (the ``ros-test-msgs`` wheel): the
#: goal's ``nested_field`` carries ``float64_value`` = forward mm and ``float32_value`` = turn
#: degrees per tick, ``uint32_value`` = ticks to hold (0: until cancelled); feedback and result
#: carry the ticks done in ``nested_field.uint32_value``.
HOLD_ACTION = "/ethobt/hold"
HOLD_TYPE = "test_msgs/action/NestedMessage"
FORWARD_FIELD = "nested_field.float64_value"
TURN_FIELD = "nested_field.float32_value"
TICKS_FIELD = "nested_field.uint32_value"


@dataclass(frozen=True)
class GoalSpec:
    """One primitive's goal: the action's name and type, and the goal's fields (path, value
    source: a number, a bool, or ``forward``/``turn`` of the primitive)."""

    primitive: str
    action: str
    type: str
    fields: tuple[tuple[str, float | bool | str], ...]

    def values(self, prim: Primitive) -> tuple[tuple[str, float | bool], ...]:
        """The goal's field values for ``prim``."""
        own = {"forward": prim.forward, "turn": prim.turn}
        return tuple((path, own[v] if isinstance(v, str) else v) for path, v in self.fields)


def hold(primitive: str, ticks: int = 0) -> str:
    """The ``actions`` entry that maps ``primitive`` to the sim node's hold goal."""
    return (
        f"{primitive} = {HOLD_ACTION} {HOLD_TYPE} {FORWARD_FIELD}=forward {TURN_FIELD}=turn "
        f"{TICKS_FIELD}={ticks}"
    )


_ENTRY = re.compile(
    r"^\s*(?P<primitive>[A-Za-z_]\w*)\s*=\s*(?P<action>/?[A-Za-z_~][\w/~]*)\s+"
    r"(?P<type>\w+/action/\w+)(?P<fields>(\s+[A-Za-z_][\w.\[\]]*=\S+)*)\s*$"
)
_NUMBER = re.compile(r"^-?\d+(\.\d*)?(e-?\d+)?$")


def _value(text: str, entry: str) -> float | bool | str:
    if text in ("forward", "turn"):
        return text
    if text in ("true", "false"):
        return text == "true"
    if _NUMBER.match(text):
        return float(text)
    raise InvalidInput(
        f"ros2 world: actions entry '{entry}': a field's value is a number, true, false, "
        f"forward or turn, not '{text}'"
    )


def goal_specs(actions: str, primitives: Iterable[str]) -> dict[str, GoalSpec]:
    """The task's ``actions`` entries (``;``-separated), by primitive; a malformed entry or an
    unknown primitive is an :class:`InvalidInput` naming the entry."""
    names, specs = set(primitives), {}
    usage = "PRIMITIVE = ACTION PKG/action/TYPE [FIELD=VALUE ...]"
    for found in entries(actions, _ENTRY, "actions", usage):
        entry = found.string
        name = found["primitive"]
        if name not in names:
            raise InvalidInput(f"ros2 world: actions entry names an unknown primitive '{name}'")
        pairs = (f.split("=", 1) for f in found["fields"].split())
        fields = tuple((path, _value(text, entry)) for path, text in pairs)
        specs[name] = GoalSpec(name, found["action"], found["type"], fields)
    return specs
