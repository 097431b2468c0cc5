"""The ``ros2`` world's parameters (``world.params`` of a task): their one definition.

Like the built-in worlds' (``sims/params.py``), this model is the kind's declaration: the
validator, the JSON Schema of ``world.params``, the DSL reference and ``--help`` read it.
Nothing here imports rclpy, so a task over ros2 validates without the ``[ros2]`` extra.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field


class Ros2Params(BaseModel):
    """Keyword arguments of the ros2 world (docs/ros2.md)."""

    model_config = ConfigDict(extra="forbid")

    rate: float = Field(10.0, gt=0.0, le=1000.0, description="ticks per second on the ROS "
                        "clock; a primitive is a Twist held for 1/rate s")  # fmt: skip
    use_sim_time: bool = Field(False, description="tick on the /clock topic (ROS sim time)")
    cmd_vel: str = Field("/cmd_vel", min_length=1, description="geometry_msgs/Twist topic")
    topics: str = Field(
        "",
        description="percepts mapped to other topics than the default contract: "
        "'PERCEPT = TOPIC TYPE FIELD [STALENESS]; ...' (docs/ros2.md)",
    )
    staleness: float | None = Field(
        None, gt=0.0, description="s; a percept older than this at a tick is waited for "
        "(default: half the tick period)",
    )  # fmt: skip
    silence: float = Field(3.0, gt=0.0, le=3600.0, description="s without a fresh percept "
                           "before the run ends as 'silent'")  # fmt: skip
    reliability: Literal["reliable", "best_effort"] = Field(
        "reliable", description="QoS reliability of the percept subscriptions"
    )
    durability: Literal["volatile", "transient_local"] = Field(
        "volatile", description="QoS durability of the percept subscriptions"
    )
    depth: int = Field(10, ge=1, le=10_000, description="QoS history depth")
    actions: str = Field(
        "",
        description="primitives sent as ROS 2 action goals instead of a Twist: "
        "'PRIMITIVE = ACTION PKG/action/TYPE [FIELD=VALUE ...]; ...' (docs/ros2.md)",
    )
    goal_timeout: float = Field(
        2.0, gt=0.0, le=3600.0,
        description="s for an action server to answer a goal or a cancel, and to end a goal",
    )  # fmt: skip

    def period(self) -> float:
        """One tick, in seconds of the ROS clock: the duration of one primitive."""
        return 1.0 / self.rate

    def bound(self) -> float:
        """The staleness bound of a percept without its own."""
        return self.staleness if self.staleness is not None else 0.5 * self.period()
