"""One rclpy node in a context of its own, shared by the world, the sim node and the tick
publisher: made with ``use_sim_time`` as asked, spun by the caller (one thread, no hidden
executor thread, so that a run stays deterministic). ``ROS_DOMAIN_ID`` and
``ROS_AUTOMATIC_DISCOVERY_RANGE`` come from the environment, as for any ROS 2 node.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions


def qos(reliability: str = "reliable", durability: str = "volatile", depth: int = 10) -> QoSProfile:
    """A QoS profile from the names the world's parameters use."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE
        if reliability == "reliable"
        else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL
        if durability == "transient_local"
        else DurabilityPolicy.VOLATILE,
    )


class OwnNode:
    """A node, its context and a single-threaded executor; ``close()`` releases all three."""

    def __init__(self, name: str, use_sim_time: bool = False) -> None:
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(
            name,
            context=self.context,
            parameter_overrides=[Parameter("use_sim_time", value=use_sim_time)],
        )
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def now_ns(self) -> int:
        """The node's ROS clock (sim time under ``use_sim_time``), in nanoseconds."""
        return int(self.node.get_clock().now().nanoseconds)

    def spin_until(self, done: Callable[[], bool], timeout: float) -> bool:
        """Handle messages until ``done()`` or ``timeout`` wall seconds passed; ``done()``."""
        deadline = time.monotonic() + timeout
        while not done():
            left = deadline - time.monotonic()
            if left <= 0.0:
                return done()
            self.executor.spin_once(timeout_sec=min(left, 0.05))
        return True

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=0.0)
        self.node.destroy_node()
        if self.context.ok():
            rclpy.shutdown(context=self.context)
