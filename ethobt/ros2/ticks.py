"""``ethobt run --observe ros2``: every tick's selection and motivation values on a ROS 2 topic.

Each tick is one ``std_msgs/msg/String`` on ``/ethobt/tick`` whose ``data`` is the tick's
trace line (docs/trace-format.md: percepts, drives, eqs. (1)-(5) per SBM and DBM, the
selection of eq. (4)), so rqt, Foxglove and ``ros2 bag record`` see what a ``--trace`` file
holds; the header and the result line go to ``/ethobt/trace``, as in an MCAP trace
(:mod:`ethobt.traces.mcapfile`).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from ethobt.base.errors import InvalidInput
from ethobt.dsl.registry import ObserverKind
from ethobt.engine.observers import RunInfo, RunResult, TickRecord
from ethobt.traces.mcapfile import TICK_TOPIC, TRACE_TOPIC
from ethobt.traces.observing import ObserverContext
from ethobt.traces.writer import TraceEncoder, TraceSource, dumps


class TickPublisher:
    """An observer that publishes the trace's lines as they are made."""

    def __init__(self, source: TraceSource) -> None:
        from ethobt.ros2 import contract
        from ethobt.ros2.node import OwnNode, qos

        self.source = source
        self.encoder: TraceEncoder | None = None
        self._own = OwnNode("ethobt_ticks")
        string = contract.message_class("std_msgs/msg/String")
        self._string = string
        profile = qos(depth=100)
        self._ticks = self._own.node.create_publisher(string, TICK_TOPIC, profile)
        self._trace = self._own.node.create_publisher(string, TRACE_TOPIC, profile)

    def _send(self, publisher: Any, data: object) -> None:
        message = self._string()
        message.data = dumps(data)
        publisher.publish(message)

    def start(self, info: RunInfo) -> None:
        self.encoder = TraceEncoder(info.task)
        self._send(self._trace, self.encoder.header(info, self.source))

    def tick(self, record: TickRecord) -> None:
        assert self.encoder is not None, "start() comes first"
        self._send(self._ticks, self.encoder.tick(record))

    def end(self, result: RunResult) -> None:
        self._send(self._trace, TraceEncoder.result(result))

    def close(self) -> None:
        self._own.close()


@contextmanager
def _open(context: ObserverContext, arg: str | None) -> Iterator[TickPublisher]:
    try:
        publisher = TickPublisher(context.source)
    except ImportError as err:
        raise InvalidInput(f"--observe ros2 needs the [ros2] extra: {err}") from None
    try:
        yield publisher
    finally:
        publisher.close()


TICKS = ObserverKind(
    "ros2",
    f"each tick's selection and values as std_msgs/String JSON on {TICK_TOPIC} (docs/ros2.md)",
    _open,
)
