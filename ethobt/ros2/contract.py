"""The topic contract of the ros2 world and the sim node, and a task's remapping of it.

Each percept comes from one field of one topic (``PERCEPT = TOPIC TYPE FIELD``), optionally
passed through an adapter named by an entry point of the group ``ethobt.ros2_adapters``
(``FIELD|ADAPTER``, e.g. ``pose.pose.orientation|yaw_deg``). :data:`CONTRACT` is what
``ethobt ros2 sim`` publishes and the world reads unless a task's ``topics`` parameter maps a
percept elsewhere (docs/ros2.md has the table). Nothing here imports rclpy: message classes
are imported by name only when a world or a node is made.
"""

from __future__ import annotations

import functools
import importlib
import math
import re
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, replace
from importlib import metadata
from typing import Any

from ethobt.base.errors import InvalidInput
from ethobt.dsl.kind_table import unknown
from ethobt.dsl.world import Primitive

ADAPTER_GROUP = "ethobt.ros2_adapters"
#: the flag percept of a robot that stopped talking (the ros2 kind's terminal)
SILENT = "robot.silent"
#: the flag percept of a robot that rejected or aborted an action goal, or refused its cancel
REFUSED = "robot.refused"

#: The detections' layout: ``std_msgs/msg/Float64MultiArray`` with ``data = [seen, bearing, dist]``
#: (seen 1/0; bearing in degrees, positive to the left; distance in metres).
DETECTION = "std_msgs/msg/Float64MultiArray"
ODOMETRY = "nav_msgs/msg/Odometry"
BATTERY = "sensor_msgs/msg/BatteryState"
FLAG = "std_msgs/msg/Bool"
TWIST = "geometry_msgs/msg/Twist"


@dataclass(frozen=True)
class Source:
    """Where one percept comes from: a topic, its message type, a field path (attributes and
    ``[index]``), an adapter by name ("" for none) and a staleness bound (None: the world's)."""

    percept: str
    topic: str
    type: str
    field: str
    adapter: str = ""
    bound: float | None = None


def _detections(thing: str) -> list[Source]:
    topic = f"/detections/{thing}"
    return [
        Source(f"{thing}.seen", topic, DETECTION, "data[0]", "flag"),
        Source(f"{thing}.bearing", topic, DETECTION, "data[1]"),
        Source(f"{thing}.dist", topic, DETECTION, "data[2]"),
    ]


#: The default contract: the arena's percepts (docs/worlds.md) from standard message types.
CONTRACT: tuple[Source, ...] = (
    *_detections("box"),
    *_detections("goal"),
    Source("box_in_goal", "/box_in_goal", FLAG, "data"),
    *_detections("dock"),
    Source("docked", "/docked", FLAG, "data"),
    Source("battery.level", "/battery_state", BATTERY, "percentage"),
    Source("robot.x", "/odom", ODOMETRY, "pose.pose.position.x"),
    Source("robot.y", "/odom", ODOMETRY, "pose.pose.position.y"),
    Source("robot.heading", "/odom", ODOMETRY, "pose.pose.orientation", "yaw_deg"),
    Source("out_of_arena", "/out_of_arena", FLAG, "data"),
)

_ENTRY = re.compile(
    r"^\s*(?P<percept>[A-Za-z_][\w.]*)\s*=\s*(?P<topic>/?[A-Za-z_~][\w/~]*)\s+"
    r"(?P<type>\w+/msg/\w+)\s+(?P<field>[A-Za-z_][\w.\[\]]*)(\|(?P<adapter>\w+))?"
    r"(\s+(?P<bound>\d+(\.\d*)?(e-?\d+)?))?\s*$"
)


def sources(topics: str, declared: Iterable[str]) -> tuple[Source, ...]:
    """The contract with a task's ``topics`` entries (``;``-separated) over it, by percept.

    A malformed entry, an undeclared percept or an unknown adapter is an :class:`InvalidInput`
    naming the entry."""
    names = set(declared)
    table = {s.percept: s for s in CONTRACT}
    usage = "PERCEPT = TOPIC PKG/msg/TYPE FIELD[|ADAPTER] [STALENESS]"
    for found in entries(topics, _ENTRY, "topics", usage):
        percept = found["percept"]
        if percept not in names:
            raise InvalidInput(f"ros2 world: topics entry names an undeclared percept '{percept}'")
        bound = float(found["bound"]) if found["bound"] else None
        table[percept] = Source(
            percept, found["topic"], found["type"], found["field"], found["adapter"] or "", bound
        )
    for source in table.values():
        adapter(source.adapter)
    return tuple(table.values())


def with_bound(all_sources: Iterable[Source], bound: float) -> tuple[Source, ...]:
    """Every source with a staleness bound: its own, else ``bound``."""
    return tuple(s if s.bound is not None else replace(s, bound=bound) for s in all_sources)


def entries(text: str, pattern: re.Pattern[str], what: str, usage: str) -> Iterator[re.Match[str]]:
    """The ``;``-separated entries of the world parameter ``what``, each matched by
    ``pattern``; an entry that does not match is an :class:`InvalidInput` naming it."""
    for entry in (e.strip() for e in text.split(";") if e.strip()):
        found = pattern.match(entry)
        if found is None:
            raise InvalidInput(f"ros2 world: {what} entry '{entry}' is not '{usage}'")
        yield found


def message_class(type_name: str, kind: str = "msg") -> Any:
    """The rosidl class of ``pkg/msg/Type`` (or of ``pkg/action/Type``, ``kind="action"``),
    imported now."""
    package, _, name = type_name.split("/")
    try:
        return getattr(importlib.import_module(f"{package}.{kind}"), name)
    except (ImportError, AttributeError):
        word = "message" if kind == "msg" else kind
        raise InvalidInput(f"ros2 world: no {word} type '{type_name}' is installed") from None


_PATH = re.compile(r"([A-Za-z_]\w*)|\[(\d+)\]")


def read_field(message: object, path: str) -> object:
    """The value at ``path`` (``pose.pose.position.x``, ``data[1]``) of a message."""
    value: Any = message
    for attribute, index in _PATH.findall(path):
        value = getattr(value, attribute) if attribute else value[int(index)]
    return value


def yaw_degrees(quaternion: Any) -> float:
    """The heading (degrees, counter-clockwise) of a planar orientation quaternion."""
    q = quaternion
    yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
    return math.degrees(yaw)


def twist_of(primitive: Primitive, period: float) -> tuple[float, float]:
    """The Twist (m/s forward, rad/s counter-clockwise) that makes ``primitive`` in ``period`` s."""
    return primitive.forward / 1000.0 / period, math.radians(primitive.turn) / period


def primitive_of(forward: float, turn: float, period: float) -> Primitive:
    """The primitive a Twist held for ``period`` s makes, in millimetres and degrees rounded
    to 1e-6, so that :func:`twist_of` and back gives a primitive of Table 2 exactly."""
    return Primitive(round(forward * period * 1000.0, 6), round(math.degrees(turn * period), 6))


def flag(value: Any) -> bool:
    """A number read as a flag: true above one half."""
    return float(value) > 0.5


@functools.cache
def adapter(name: str) -> Callable[[Any], float | bool] | None:
    """The adapter called ``name``: an entry point of ``ethobt.ros2_adapters`` (the built-in
    ``yaw_deg`` and ``flag`` register exactly as a user's do)."""
    if not name:
        return None
    entries = {e.name: e for e in metadata.entry_points(group=ADAPTER_GROUP)}
    if name not in entries:
        raise InvalidInput(unknown("ros2 adapter", name, entries))
    loaded: Callable[[Any], float | bool] = entries[name].load()
    return loaded


def value_of(message: object, source: Source) -> float | bool:
    """The percept ``source`` names, read from ``message``."""
    raw = read_field(message, source.field)
    convert = adapter(source.adapter)
    if convert is not None:
        return convert(raw)
    return raw if isinstance(raw, bool) else float(raw)  # type: ignore[arg-type]
