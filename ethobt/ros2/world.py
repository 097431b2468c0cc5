"""The ros2 world: percepts from topics, each primitive a ``geometry_msgs/Twist`` for one tick.

A tick is one primitive: :meth:`Ros2World.act` publishes the primitive's Twist (its forward
millimetres and turn degrees spread over one tick period, ``1/rate`` s of the ROS clock), then
waits until the tick's end on the ROS clock and until every percept is fresh: the robot sent
its message after the command, or it is no older (header stamp, else when it was sent) than
its staleness bound. A stale percept is **waited for**, never used (docs/ros2.md); a wait
longer than ``silence`` wall seconds ends the run: the world reports ``robot.silent`` (a terminal
percept, so the trace closes normally) and keeps its ``failure``, a :class:`RobotSilent`
naming the silent topic, for the command to report with exit status 6.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any

from ethobt.base.errors import EXIT_REFUSED, EXIT_SILENT, EthobtError, InvalidInput
from ethobt.dsl.registry import WORLDS
from ethobt.dsl.world import PerceptLayout, PerceptVector, Primitive
from ethobt.ros2 import contract
from ethobt.ros2.actions import goal_specs
from ethobt.ros2.goals import Goals, GoalTrouble, goal_message
from ethobt.ros2.node import OwnNode, qos
from ethobt.ros2.params import Ros2Params

#: a robot needs time to be discovered: the first percepts are waited for this much longer
DISCOVERY_S = 10.0


class RobotSilent(EthobtError):
    """No fresh message on a percept's topic within the world's ``silence`` seconds."""

    exit_code = EXIT_SILENT

    def __init__(self, topic: str, seconds: float, primitives: int) -> None:
        super().__init__(
            f"ros2 world: no fresh message on {topic} for {seconds:g} s: the robot is silent "
            f"(the run ended after {primitives} primitives; its trace is kept)"
        )
        self.topic = topic


class GoalFault(EthobtError):
    """An action goal that went wrong (docs/ros2.md): a server that did not answer in time
    (exit 6, as a silent robot), or one that rejected or aborted a goal or refused a cancel
    (exit 7)."""

    def __init__(self, trouble: GoalTrouble, primitives: int) -> None:
        silent = ": the robot is silent" if trouble.silent else ""
        super().__init__(
            f"ros2 world: {trouble}{silent} (the run ended after {primitives} primitives; "
            "its trace is kept)"
        )
        self.exit_code = EXIT_SILENT if trouble.silent else EXIT_REFUSED
        self.silent = trouble.silent


class Ros2World:
    """A robot reached over ROS 2 (``world: {backend: ros2, params: {...}}``)."""

    def __init__(
        self,
        primitives: Mapping[str, Primitive],
        seed: int = 0,
        start: str | None = None,
        params: Ros2Params | None = None,
    ) -> None:
        _refuse_start(start)
        self.primitives: Mapping[str, Primitive] = dict(primitives)
        self.params = p = params or Ros2Params()
        self.sources = contract.with_bound(contract.sources(p.topics, _declared()), p.bound())
        self.layout = PerceptLayout(
            [*(s.percept for s in self.sources), contract.SILENT, contract.REFUSED]
        )
        self.failure: RobotSilent | GoalFault | None = None
        self.ticks = 0
        self._period_ns = int(round(p.period() * 1e9))
        #: topic -> (message, its time on the ROS clock: header stamp, else when it came in;
        #: when the robot sent it, wall clock ns: DDS's source timestamp; its stamp or 0)
        self._messages: dict[str, tuple[Any, int, int, int]] = {}
        self._since_wall_ns = 0  # when the last command went out (or the reset began)
        self._since_stamp_ns = 0  # the same on the ROS clock (0 at a reset: any stamp will do)
        self._own = OwnNode("ethobt_world", use_sim_time=p.use_sim_time)
        node = self._own.node
        profile = qos(p.reliability, p.durability, p.depth)
        topics = {s.topic: s.type for s in self.sources}
        self._subscriptions: list[tuple[Any, Callable[[Any, Any], None]]] = []
        for topic, type_name in topics.items():
            receive = self._receiver(topic)
            kind = contract.message_class(type_name)
            sub = node.create_subscription(kind, topic, receive, profile)
            self._subscriptions.append((sub, receive))
        twist = contract.message_class(contract.TWIST)
        self._twist = twist
        self._cmd = node.create_publisher(twist, p.cmd_vel, qos(depth=p.depth))
        #: the ROS time (ns) of the last command, for the latency benchmark
        self.commanded_ns = 0
        specs = goal_specs(p.actions, self.primitives)
        for name, spec in specs.items():
            goal_message(spec, self.primitives[name])  # a field the goal lacks: exit 2 now
        self._goals = Goals(self._own, specs, p.goal_timeout) if specs else None
        self._grace = p.bound()
        self._answered_ns = 0  # ROS time when the last tick's percepts were all fresh

    def _receiver(self, topic: str) -> Any:
        def receive(message: Any, info: Mapping[str, Any]) -> None:
            stamp = getattr(getattr(message, "header", None), "stamp", None)
            at = stamp.sec * 1_000_000_000 + stamp.nanosec if stamp is not None else 0
            sent = int(info["source_timestamp"])
            stamped = at
            if not at:  # no header: when it was sent, on the wall clock; under sim time, now
                at = self._own.now_ns() if self.params.use_sim_time else sent
            self._messages[topic] = (message, at, sent, stamped)

        return receive

    # --- the World protocol -------------------------------------------------------------------
    def reset(self, seed: int | None = None, start: str | None = None) -> PerceptVector:
        """A robot is not put back to a start: this waits for its first fresh percepts."""
        _refuse_start(start)
        self.failure, self.ticks, self._answered_ns = None, 0, 0
        self._since_wall_ns, self._since_stamp_ns = time.time_ns(), 0
        return self._percepts(self._own.now_ns(), self.params.silence + DISCOVERY_S)

    def act(self, primitive: str) -> PerceptVector:
        try:
            prim = self.primitives[primitive]
        except KeyError:
            known = ", ".join(self.primitives)
            raise InvalidInput(f"unknown primitive '{primitive}' (known: {known})") from None
        if self.failure is not None:
            raise self.failure
        start = self._own.now_ns()
        try:
            self.ticks += 1  # the tick is in the trace, whether or not its goal runs
            goes_on = self._order(primitive, prim)
            # a running goal is paced by the robot: its next state ends the tick (no drift)
            end = self._answered_ns + self._period_ns // 2 if goes_on else start + self._period_ns
            return self._percepts(
                end,
                self.params.period() + self.params.silence,
                lambda: self._again(primitive, prim),
            )
        except GoalTrouble as trouble:
            self.failure = fault = GoalFault(trouble, self.ticks)
            return self._vector(silent=fault.silent, refused=not fault.silent)

    def close(self) -> None:
        if self._own.context.ok():
            if self._goals is not None:
                self._goals.close()  # a goal still running is cancelled first
            self._command(0.0, 0.0)  # the base stops when the run ends
        self._own.close()

    # --- inside -------------------------------------------------------------------------------
    def _order(self, primitive: str, prim: Primitive) -> bool:
        """The primitive's command: a running goal of another primitive is cancelled (and its
        end confirmed) first; a goal primitive starts its goal or lets it go on (True); any
        other primitive is one Twist."""
        goals = self._goals
        if goals is not None and goals.running and goals.running.spec.primitive != primitive:
            goals.cancel()
        if goals is None or primitive not in goals.specs:
            self._command(*contract.twist_of(prim, self.params.period()))
            return False
        if goals.finished():
            goals.end()
        self._mark()  # the robot's answer to this tick is what it sends from now on
        if goals.running is not None:
            return True
        goals.send(primitive, prim)
        return False

    def _again(self, primitive: str, prim: Primitive) -> None:
        """While a goal primitive's tick waits for percepts, its goal ended by itself (it was
        held for its ticks). Its last state may still be on its way (the action's messages are
        taken before the topics'): it is waited for up to the staleness bound; if none comes,
        the next goal of the same primitive goes out."""
        goals = self._goals
        if goals is None or primitive not in goals.specs or not goals.finished():
            return
        if self._own.spin_until(lambda: self._stale(self._own.now_ns()) is None, self._grace):
            return  # this tick's answer came: the ended goal is taken at the next tick
        goals.end()
        self._mark()
        goals.send(primitive, prim)

    def _mark(self) -> None:
        self._since_stamp_ns = self.commanded_ns = self._own.now_ns()
        self._since_wall_ns = time.time_ns()

    def _command(self, forward: float, turn: float) -> None:
        message = self._twist()
        message.linear.x, message.angular.z = forward, turn
        self._mark()
        self._cmd.publish(message)

    def _stale(self, now: int) -> str | None:
        """The topic of the first percept not fresh at ROS time ``now``; None if all are.

        Fresh: the robot sent it after the last command, and a stamped one was measured after
        it too (its answer to it); or it is no older than its bound (a sensor slower than the
        tick). "Sent" is DDS's source timestamp, not when this process took the message:
        copies of an old state queued here, or sent again, are not the answer."""
        for source in self.sources:
            got = self._messages.get(source.topic)
            assert source.bound is not None  # with_bound gave every source one
            if got is None:
                return source.topic
            answer = got[2] > self._since_wall_ns and (not got[3] or got[3] > self._since_stamp_ns)
            if not answer and now - got[1] > source.bound * 1e9:
                return source.topic
        return None

    def _percepts(
        self, tick_ns: int, timeout: float, waiting: Callable[[], None] = lambda: None
    ) -> PerceptVector:
        """The percepts at the end of a tick (ROS time ``tick_ns``), every one fresh;
        ``waiting()`` is called while a percept is stale after the tick's end."""
        own, deadline = self._own, time.monotonic() + timeout
        waiting_for = "/clock" if self.params.use_sim_time else ""
        while True:
            self._drain()
            now = own.now_ns()
            if now >= tick_ns:
                stale = self._stale(now)
                if stale is None:
                    self._answered_ns = now
                    return self._vector(silent=False)
                waiting_for = stale
                waiting()
            left = deadline - time.monotonic()
            if left <= 0.0:
                self.failure = RobotSilent(waiting_for, self.params.silence, self.ticks)
                return self._vector(silent=True)
            wait = (tick_ns - now) / 1e9 if now < tick_ns and not self.params.use_sim_time else 0.05
            own.executor.spin_once(timeout_sec=min(wait, left, 0.05))

    def _drain(self) -> None:
        """Take every percept message already here, straight from its subscription: the
        executor takes one message per ``spin_once`` and builds a new wait set for each (some
        0.12 ms a call at load 10 on the 2-core machine; ten calls a tick before, four now;
        docs/ros2.md, Latency)."""
        for sub, receive in self._subscriptions:
            with sub.handle:
                while (taken := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                    receive(*taken)

    def _vector(self, silent: bool, refused: bool = False) -> PerceptVector:
        values: list[float | bool] = []
        for source in self.sources:
            got = self._messages.get(source.topic)
            values.append(0.0 if got is None else contract.value_of(got[0], source))
        values.extend((silent, refused))
        return PerceptVector(self.layout, values)


def _declared() -> frozenset[str]:
    return WORLDS["ros2"].percept_names()


def _refuse_start(start: str | None) -> None:
    if start is not None:
        raise InvalidInput(
            f"the ros2 world cannot put a robot at start '{start}': start the robot there "
            "(for the sim node: ethobt ros2 sim --start NAME)"
        )
