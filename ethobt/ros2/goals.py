"""The ros2 world's action client side: at most one goal runs, and preemption cancels it cleanly.

The bug class of BehaviorTree.ROS2 #18/#75 (and Nav2 #6426): a node halted while its goal runs,
or before the server acknowledged it, leaves the goal running or fails on an unknown handle.
Here a goal is sent only after the last one has ended: :meth:`Goals.send` waits for the
server's answer (accepted, or rejected: reported by name), and :meth:`Goals.cancel` waits until
the server confirms the cancel *and* the goal has ended (its result came, status canceled or
succeeded), each within ``timeout`` seconds; a server that does not answer in time, refuses the
cancel, or aborts a goal is a :class:`GoalTrouble` naming the action and the primitive.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from action_msgs.msg import GoalStatus
from action_msgs.srv import CancelGoal
from rclpy.action.client import ActionClient

from ethobt.base.errors import InvalidInput
from ethobt.dsl.world import Primitive
from ethobt.ros2.actions import GoalSpec
from ethobt.ros2.contract import message_class
from ethobt.ros2.node import OwnNode

_ENDED = {GoalStatus.STATUS_SUCCEEDED: "succeeded", GoalStatus.STATUS_CANCELED: "canceled",
          GoalStatus.STATUS_ABORTED: "aborted"}  # fmt: skip


class GoalTrouble(Exception):
    """A goal that went wrong; ``silent``: the server did not answer within the timeout."""

    def __init__(self, what: str, silent: bool) -> None:
        super().__init__(what)
        self.silent = silent


def goal_message(spec: GoalSpec, prim: Primitive) -> Any:
    """The goal for ``prim``: each field set, cast to the field's own type (bool, int, float)."""
    goal = message_class(spec.type, "action").Goal()
    for path, value in spec.values(prim):
        *parents, last = path.split(".")
        try:
            owner = goal
            for attribute in parents:
                owner = getattr(owner, attribute)
            current = getattr(owner, last)
            cast = bool if isinstance(current, bool) else int if isinstance(current, int) else float
            setattr(owner, last, cast(round(value) if cast is int else value))
        except (AttributeError, AssertionError, TypeError, ValueError) as err:
            raise InvalidInput(
                f"ros2 world: actions entry for {spec.primitive}: cannot set '{path}' of a "
                f"{spec.type} goal to {value!r} ({err})"
            ) from None
    return goal


@dataclass
class _Running:
    spec: GoalSpec
    handle: Any  # rclpy.action.client.ClientGoalHandle
    result: Any  # rclpy.task.Future of the GetResult response


class Goals:
    """One action client per action the task names; ``running`` is the goal in progress."""

    def __init__(self, own: OwnNode, specs: Mapping[str, GoalSpec], timeout: float) -> None:
        self._own, self.specs, self.timeout = own, dict(specs), timeout
        self._clients: dict[tuple[str, str], ActionClient[Any, Any, Any]] = {}
        for spec in self.specs.values():
            key = (spec.action, spec.type)
            if key not in self._clients:
                kind = message_class(spec.type, "action")
                self._clients[key] = ActionClient(own.node, kind, spec.action)
        self.running: _Running | None = None
        self._late: Any = None  # a goal request not answered in time: cancelled if it comes

    def send(self, primitive: str, prim: Primitive) -> None:
        """Send ``primitive``'s goal and wait for the server's answer: accepted, it runs."""
        assert self.running is None, "the last goal ends first"
        spec = self.specs[primitive]
        client = self._clients[(spec.action, spec.type)]
        if not self._own.spin_until(client.server_is_ready, self.timeout):
            raise GoalTrouble(f"no action server {spec.action} for the goal for {primitive} "
                              f"within {self.timeout:g} s", silent=True)  # fmt: skip
        future = client.send_goal_async(goal_message(spec, prim))
        if not self._own.spin_until(future.done, self.timeout):
            self._late = future
            raise GoalTrouble(
                f"action server {spec.action} did not answer the goal for {primitive} within "
                f"{self.timeout:g} s", silent=True,
            )  # fmt: skip
        handle = future.result()
        if handle is None or not handle.accepted:
            raise GoalTrouble(
                f"action server {spec.action} rejected the goal for {primitive}", False
            )
        self.running = _Running(spec, handle, handle.get_result_async())

    def finished(self) -> bool:
        """Whether the running goal has ended by itself (its result came)."""
        return self.running is not None and bool(self.running.result.done())

    def end(self, allowed: tuple[int, ...] = (GoalStatus.STATUS_SUCCEEDED,)) -> None:
        """Take the ended goal's result: a status outside ``allowed`` is reported by name."""
        assert self.running is not None
        run, self.running = self.running, None
        status = run.result.result().status
        if status not in allowed:
            word = _ENDED.get(status, f"ended with status {status}")
            raise GoalTrouble(f"action server {run.spec.action} {word} the goal for "
                              f"{run.spec.primitive}", silent=False)  # fmt: skip

    def cancel(self) -> None:
        """Cancel the running goal; return once the server confirmed it and the goal ended."""
        run = self.running
        if run is None:
            return
        if run.result.done():  # it ended by itself before the tree switched away
            self.end()
            return
        name, primitive = run.spec.action, run.spec.primitive
        answer = run.handle.cancel_goal_async()
        if not self._own.spin_until(answer.done, self.timeout):
            raise GoalTrouble(f"action server {name} did not answer the cancel of the goal for "
                              f"{primitive} within {self.timeout:g} s", silent=True)  # fmt: skip
        response = answer.result()
        mine = bytes(run.handle.goal_id.uuid)
        canceling = any(bytes(g.goal_id.uuid) == mine for g in response.goals_canceling)
        ended = response.return_code == CancelGoal.Response.ERROR_GOAL_TERMINATED
        if not (canceling or ended or run.result.done()):
            self.running = None
            raise GoalTrouble(f"action server {name} refused to cancel the goal for {primitive}",
                              silent=False)  # fmt: skip
        if not self._own.spin_until(run.result.done, self.timeout):
            raise GoalTrouble(f"action server {name} confirmed the cancel of the goal for "
                              f"{primitive} but did not end it within {self.timeout:g} s",
                              silent=True)  # fmt: skip
        self.end((GoalStatus.STATUS_CANCELED, GoalStatus.STATUS_SUCCEEDED))

    def close(self) -> None:
        """At the run's end: cancel what still runs, a late-accepted goal too (best effort)."""
        late, self._late = self._late, None
        if late is not None and late.done() and late.result().accepted:
            self._own.spin_until(late.result().cancel_goal_async().done, self.timeout)
        if self.running is not None:
            try:
                self.cancel()
            except GoalTrouble:
                pass
        for client in self._clients.values():
            client.destroy()
