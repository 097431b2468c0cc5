"""``ethobt ros2 sim``'s action server: ``/ethobt/hold`` holds one primitive for some ticks.

A goal (:data:`ethobt.ros2.actions.HOLD_TYPE`) carries a primitive and a number of ticks (0:
until cancelled); the node steps its world with it once per tick period, lock-step as for
``cmd_vel``, sends the ticks done as feedback, and succeeds after the last. A cancel is
accepted and the goal ends (canceled) before the next step. ``--goals`` makes a faulty server
for the tests: ``reject`` rejects every goal, ``abort`` aborts a goal after its first step,
``refuse`` refuses every cancel, ``mute`` is discovered but never answers. Each goal's fate is
one line on stderr, and so is a command that comes while a goal runs (the client did not wait
for its cancel to be confirmed: the bug class this server is there to catch).

No callback here awaits: rclpy 9's executor runs a pending task at every ``spin_once`` before
it waits on anything (a new wait each call when the timeout differs), so a goal that awaited
its end would starve ``cmd_vel``, cancels and all. A goal is accepted and held without
``execute()``; only when it ends is it executed, by a callback that sets its end at once.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from typing import Any

from rclpy.action.server import ActionServer, CancelResponse, GoalResponse
from rclpy.node import Node

from ethobt.dsl.world import Primitive
from ethobt.ros2.actions import HOLD_ACTION, HOLD_TYPE
from ethobt.ros2.contract import message_class, primitive_of
from ethobt.ros2.node import OwnNode

MODES = ("ok", "reject", "abort", "refuse", "mute")


def say(text: str) -> None:
    """One line of the sim's log, on stderr."""
    print(f"ethobt ros2 sim: {text}", file=sys.stderr, flush=True)


@dataclass
class _Hold:
    number: int
    handle: Any  # rclpy.action.server.ServerGoalHandle
    prim: Primitive
    ticks: int  # 0: until cancelled
    due: float  # monotonic time of the next step
    steps: int = 0
    how: str = ""  # how it ended: succeeded, aborted, canceled


class HoldServer:
    """The hold action; the node's loop asks :meth:`due` for a step and reports it back."""

    def __init__(self, own: OwnNode, period: float, mode: str = "ok") -> None:
        self.period, self.mode = period, mode
        self._type = message_class(HOLD_TYPE, "action")
        self.active: _Hold | None = None
        self._ended: dict[bytes, _Hold] = {}
        self._goals = 0
        #: --goals mute: the server lives on a node that is never spun (discovered, silent)
        self._mute = Node("ethobt_sim_mute", context=own.context) if mode == "mute" else None
        self._server = ActionServer(
            self._mute or own.node, self._type, HOLD_ACTION, execute_callback=self._finish,
            goal_callback=self._goal, cancel_callback=self._cancel,
            handle_accepted_callback=self._accepted,
        )  # fmt: skip

    def _goal(self, _: Any) -> GoalResponse:
        self._goals += 1
        if self.mode == "reject":
            say(f"goal {self._goals}: rejected (--goals reject)")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _cancel(self, _: Any) -> CancelResponse:
        if self.mode == "refuse":
            say(f"goal {self._goals}: cancel refused (--goals refuse)")
            return CancelResponse.REJECT
        return CancelResponse.ACCEPT

    def _accepted(self, handle: Any) -> None:
        if self.active is not None:
            say(f"goal {self._goals} came while goal {self.active.number} runs: that one aborts")
            self._end(self.active, "aborted")
        field = handle.request.nested_field
        prim = primitive_of(field.float64_value / 1000.0, math.radians(field.float32_value), 1.0)
        due = time.monotonic() + self.period
        self.active = _Hold(self._goals, handle, prim, int(field.uint32_value), due)

    def _finish(self, handle: Any) -> Any:
        """The execute callback, called once a goal has ended: its end and its result."""
        hold = self._ended.pop(bytes(handle.goal_id.uuid))
        getattr(handle, {"succeeded": "succeed", "aborted": "abort"}.get(hold.how, hold.how))()
        result = self._type.Result()
        result.nested_field.uint32_value = hold.steps
        return result

    def command_came(self) -> None:
        """A ``cmd_vel`` came: while a goal runs, that is a client that did not cancel it."""
        if self.active is not None:
            say(f"cmd_vel came while goal {self.active.number} runs")

    def due(self, now: float) -> Primitive | None:
        """The running goal's primitive if its next step is due; a cancelled goal ends here."""
        hold = self.active
        if hold is None:
            return None
        if hold.handle.is_cancel_requested:
            self._end(hold, "canceled")
            return None
        return hold.prim if hold.due <= now else None

    def next_due(self) -> float | None:
        return None if self.active is None else self.active.due

    def stepped(self) -> None:
        """The due step was made: feedback, and the goal's end after its last tick."""
        hold = self.active
        assert hold is not None
        hold.steps += 1
        hold.due += self.period
        feedback = self._type.Feedback()
        feedback.nested_field.uint32_value = hold.steps
        hold.handle.publish_feedback(feedback)
        if self.mode == "abort":
            self._end(hold, "aborted")
        elif hold.ticks and hold.steps >= hold.ticks:
            self._end(hold, "succeeded")

    def _end(self, hold: _Hold, how: str) -> None:
        hold.how = how
        self._ended[bytes(hold.handle.goal_id.uuid)] = hold
        hold.handle.execute()  # -> _finish, at the executor's next turn
        say(f"goal {hold.number}: {how} after {hold.steps} ticks")
        if self.active is hold:
            self.active = None

    def close(self) -> None:
        self._server.destroy()
        if self._mute is not None:
            self._mute.destroy_node()
