"""The built-in worlds' parameters: the one definition of each (name, type, default, range).

A task's ``world.params`` are validated against these models once, when the task is loaded
(:func:`ethobt.dsl.checks.check_params`), and the world is built from the validated model;
a world made directly in Python validates its keyword arguments here, once.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TypeVar

from pydantic import BaseModel, ConfigDict, Field

from ethobt.sims import arena

Params = TypeVar("Params", bound=BaseModel)


class _Params(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ArenaParams(_Params):
    """Keyword arguments of both arena worlds."""

    motion_noise: float = Field(0.0, ge=0.0, description="std of motion noise, fraction of a step")
    sensor_noise: float = Field(0.0, ge=0.0, description="sensor noise (bullet: pixel noise / 255)")
    battery_drain: float = Field(0.004, ge=0.0, description="battery used by a half-step at rest")
    charge_rate: float = Field(0.05, gt=0.0, description="charge gained per step on the dock")
    half_fov: float = Field(arena.CAMERA_HALF_FOV, gt=0.0, le=180.0, description="deg")
    camera_range: float = Field(arena.CAMERA_RANGE, gt=0.0, description="m")


class BulletParams(ArenaParams):
    """The physics arena's extra keyword arguments."""

    camera: bool = Field(True, description="segment rendered frames (false: geometric sensing)")
    pan: float = Field(0.0, description="camera pan, deg")
    pan_scan: float = Field(0.0, ge=0.0, description="amplitude of a triangle-wave pan scan, deg")


class ArmParams(_Params):
    """The two-joint arm's keyword arguments."""

    gain: float = Field(1.0, gt=0.0, le=1.0, description="fraction of the way to a target")
    sensor_noise: float = Field(0.0, ge=0.0, description="std of sensed joints (normalised)")
    goal_tolerance: float = Field(0.05, gt=0.0, description="posture distance of at_goal_*")


class Arm3Params(_Params):
    """The pybullet three-joint arm's keyword arguments."""

    lag: int = Field(1, ge=0, description="control steps before a target reaches the motors")
    sensor_noise: float = Field(0.005, ge=0.0, description="std of sensed joints (normalised)")
    max_velocity: float = Field(3.0, gt=0.0, description="motor speed limit, rad/s")
    goal_tolerance: float = Field(0.05, gt=0.0, description="posture distance of at_goal_*")


def resolve(model: type[Params], params: Params | None, fields: Mapping[str, object]) -> Params:
    """A world's parameters: the validated model it was given (a loaded task's), or its keyword
    arguments validated here (a world made in Python), never both."""
    if params is None:
        return model(**fields)
    if fields:
        raise TypeError(f"give a world's parameters as a model or as keywords, not both: {fields}")
    return params
