"""``ethobt ros2 sim``: a built-in world run as a ROS 2 node that speaks the topic contract.

Lock-step, so that a task over ros2 moves as it does directly: every ``cmd_vel`` Twist is
one primitive, ``forward = linear.x * T`` and ``turn = angular.z * T`` for the tick period
``T = 1/rate`` (rounded to a micrometre and a micro-degree, which gives back Table 2's values
exactly); the world steps once with it, and its new percepts are published when the
primitive's duration has passed (wall clock), or at once with ``/clock`` advanced by ``T``
(``--sim-time``). Without commands the node republishes its state, as a robot's drivers do,
so that a world started later finds fresh percepts: every ``T`` until the first command, then
only after 2 s without one. The world comes from the kind
table by name (this plug-in imports no other).
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable, Mapping
from typing import Any

from pydantic import ValidationError

from ethobt.base.errors import InvalidInput
from ethobt.dsl.registry import WORLDS
from ethobt.dsl.world import TABLE2_PRIMITIVES, Percepts, Primitive, World
from ethobt.ros2 import contract
from ethobt.ros2.hold import HoldServer
from ethobt.ros2.node import OwnNode, qos

_OBJECTS = ("box", "goal", "dock")
#: once driven, the node republishes its state only after this many seconds without a
#: command (a world that went away), so that an old state does not arrive after a command as
#: if it were the new one (docs/ros2.md); before its first command, every tick
IDLE_S = 2.0


def by_topic() -> dict[str, list[contract.Source]]:
    """The default contract's sources, grouped by topic."""
    topics: dict[str, list[contract.Source]] = {}
    for source in contract.CONTRACT:
        topics.setdefault(source.topic, []).append(source)
    return topics


class SimNode:
    """A world of the kind table stepped by ``cmd_vel``, its percepts on the contract's topics."""

    def __init__(
        self,
        world: str = "kinematic",
        start: str | None = None,
        seed: int = 0,
        rate: float = 10.0,
        sim_time: bool = False,
        params: Mapping[str, object] | None = None,
        goals: str = "ok",
    ) -> None:
        kind = WORLDS[world]
        missing = sorted({s.percept for s in contract.CONTRACT} - kind.percept_names())
        if missing or not kind.moves or world == "ros2":
            raise InvalidInput(
                f"ethobt ros2 sim: world '{world}' does not report the contract's percepts "
                f"({', '.join(missing) or 'it is no simulated mobile base'})"
            )
        if start is not None and kind.starts and start not in kind.starts:
            raise InvalidInput(f"ethobt ros2 sim: unknown start '{start}' for world '{world}'")
        self.period = 1.0 / rate
        self.sim_time = sim_time
        try:
            model = kind.params.model_validate(dict(params or {}))
        except ValidationError as err:
            first = err.errors()[0]
            where = ".".join(str(x) for x in first["loc"])
            raise InvalidInput(f"ethobt ros2 sim: --param {where}: {first['msg']}") from None
        self.world: World = kind.build(TABLE2_PRIMITIVES, seed=seed, start=start, params=model)
        self._table: dict[str, Primitive] = {}
        self.world.primitives = self._table  # any (forward, turn) a Twist carries
        self.percepts: Percepts = self.world.reset(seed=seed, start=start)
        self.steps = 0
        self._sim_ns = 1_000_000_000  # ROS time 0 reads as "no clock yet": start at 1 s
        self._state_ns = self._sim_ns if sim_time else time.time_ns()
        self._own = OwnNode("ethobt_sim")
        self._publishers = self._make_publishers()
        twist = contract.message_class(contract.TWIST)
        self._pending: deque[tuple[float, Primitive]] = deque()
        self._own.node.create_subscription(twist, "/cmd_vel", self._on_cmd, qos())
        self._hold = HoldServer(self._own, self.period, goals)  # primitives as action goals
        self._last_publish = 0.0
        self._published_ns = 0
        #: per command: wall time since the percepts before it were published (the benchmark)
        self.latencies_ns: list[int] = []
        self.commands_ns: list[int] = []  # when each command arrived (perf_counter)
        self.describe = (
            f"ethobt ros2 sim: {world} world, start {start or kind.default_start}, seed {seed}, "
            f"{rate:g} Hz{', sim time on /clock' if sim_time else ''}"
        )

    def _make_publishers(self) -> dict[str, Any]:
        node, profile = self._own.node, qos()
        made = {
            topic: node.create_publisher(contract.message_class(s[0].type), topic, profile)
            for topic, s in by_topic().items()
        }
        if self.sim_time:
            made["/clock"] = node.create_publisher(
                contract.message_class("rosgraph_msgs/msg/Clock"), "/clock", qos(depth=1)
            )
        return made

    def _on_cmd(self, twist: Any) -> None:
        now = time.perf_counter_ns()
        self.latencies_ns.append(now - self._published_ns)
        self.commands_ns.append(now)
        self._hold.command_came()
        prim = contract.primitive_of(twist.linear.x, twist.angular.z, self.period)
        due = time.monotonic() + (0.0 if self.sim_time else self.period)
        self._pending.append((due, prim))

    # --- the loop -----------------------------------------------------------------------------
    def spin(self, running: Callable[[], bool] = lambda: True) -> None:
        """Step and publish until ``running()`` is false (Ctrl-C ends the command)."""
        self.publish()
        while running():
            now = time.monotonic()
            if self._pending and self._pending[0][0] <= now:
                self.step(self._pending.popleft()[1])
                continue
            held = self._hold.due(now)
            if held is not None:
                self.step(held)
                self._hold.stepped()  # after the step's percepts: then its feedback and end
                continue
            idle = IDLE_S if self.steps else self.period
            if not self._pending and now - self._last_publish >= max(idle, self.period):
                self._own.executor.spin_once(timeout_sec=0.0)  # a command first, if one came
                if not self._pending:
                    self.publish()
                continue
            dues = [t for t in (self._pending[0][0] if self._pending else None,
                                self._hold.next_due()) if t is not None]  # fmt: skip
            wait = min(dues) - now if dues else self.period
            self._own.executor.spin_once(timeout_sec=max(0.0, min(wait, self.period)))

    def step(self, prim: Primitive) -> None:
        """One primitive in the world, then its percepts (and the advanced clock)."""
        key = f"{prim.forward!r},{prim.turn!r}"
        self._table.setdefault(key, prim)
        self.percepts = self.world.act(key)  # a zero Twist too: STAY charges on the dock
        self.steps += 1
        self._sim_ns += int(round(self.period * 1e9))
        self._state_ns = self._sim_ns if self.sim_time else time.time_ns()
        self.publish()

    def publish(self) -> None:
        """The current percepts on every topic of the contract, stamped when the state came to
        be (on the sim's clock): sent again, a state keeps its stamp, so that a world never
        takes it for the answer to a later command."""
        stamp_ns = self._state_ns
        if self.sim_time:
            clock = contract.message_class("rosgraph_msgs/msg/Clock")()
            _stamp(clock.clock, stamp_ns)
            self._publishers["/clock"].publish(clock)
            time.sleep(0.001)  # let /clock reach the world before the unstamped topics
        for topic, message in self.messages(stamp_ns).items():
            self._publishers[topic].publish(message)
        self._last_publish = time.monotonic()
        self._published_ns = time.perf_counter_ns()

    def messages(self, stamp_ns: int) -> dict[str, Any]:
        """This state's message on each topic of the contract (docs/ros2.md has the table)."""
        p, topics = self.percepts, by_topic()
        out: dict[str, Any] = {}
        for thing in _OBJECTS:
            topic = topics[f"/detections/{thing}"][0]
            msg = contract.message_class(topic.type)()
            msg.data = [float(p[f"{thing}.seen"]), float(p[f"{thing}.bearing"]),
                        float(p[f"{thing}.dist"])]  # fmt: skip
            out[topic.topic] = msg
        for name in ("box_in_goal", "docked", "out_of_arena"):
            msg = contract.message_class(contract.FLAG)()
            msg.data = bool(p[name])
            out[f"/{name}"] = msg
        battery = contract.message_class(contract.BATTERY)()
        _stamp(battery.header.stamp, stamp_ns)
        battery.percentage = float(p["battery.level"])
        battery.present = True
        out["/battery_state"] = battery
        odom = contract.message_class(contract.ODOMETRY)()
        _stamp(odom.header.stamp, stamp_ns)
        odom.header.frame_id, odom.child_frame_id = "odom", "base_link"
        odom.pose.pose.position.x = float(p["robot.x"])
        odom.pose.pose.position.y = float(p["robot.y"])
        half = math.radians(float(p["robot.heading"])) / 2.0
        odom.pose.pose.orientation.z, odom.pose.pose.orientation.w = math.sin(half), math.cos(half)
        out["/odom"] = odom
        return out

    def close(self) -> None:
        self.world.close()
        self._hold.close()
        self._own.close()


def _stamp(stamp: Any, ns: int) -> None:
    stamp.sec, stamp.nanosec = divmod(ns, 1_000_000_000)
