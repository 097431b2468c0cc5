"""Arm worlds for imitated movements: the virtual two-joint arm and a three-joint pybullet arm.

Both implement :class:`ethobt.dsl.world.JointWorld`. The two-joint arm (Sec. IV-B of the
RNNPB paper) is kinematic: each control step the joints move a fraction ``gain`` of the
way to their target. The three-joint arm (Sec. IV-C) is ``assets/arm3.urdf`` with the
NAO right arm's shoulder pitch, shoulder roll and elbow roll limits under pybullet
position control; targets reach the motors ``lag`` control steps late (actuator lag)
and the sensed joints carry Gaussian noise, the "unexpected factors" eq. (11) copes with.

Percepts: ``arm.q0..arm.q{n-1}`` (sensed, normalised 0-1), ``arm.t`` (control steps
since reset), ``at_goal_A`` / ``at_goal_B`` (true posture within ``goal_tolerance`` of a
goal), ``goal_A.visible`` / ``goal_B.visible`` (which goal is shown this episode: the
``start`` of :meth:`reset`, "A" or "B", else drawn from the seed), and for the two-joint
arm ``arm.hand.x`` / ``arm.hand.y``; ground truth under ``true.q*``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Mapping, Sequence
from typing import Protocol

import matplotlib.axes
import numpy as np

from ethobt.base.arm_geometry import ARM2, ARM3, ArmGeometry, forward_kinematics
from ethobt.base.errors import InvalidInput
from ethobt.dsl.world import Percepts, Primitive
from ethobt.sims.params import Arm3Params, ArmParams, resolve

URDF = "arm3.urdf"  # a package resource, see :func:`ethobt.sims.resources.urdf_path`
GOALS = ("A", "B")


class Movement(Protocol):
    """What :func:`run_movement` executes: an rnnpb movement
    (``ethobt.rnnpb.pattern.RnnpbActionPattern``; a plug-in imports no other)."""

    @property
    def finished(self) -> bool: ...

    def reset(self) -> None: ...

    def step(self, percepts: Percepts) -> np.ndarray: ...


class _ArmWorld(ABC):
    """Joint state, goal choice and percepts shared by both arms."""

    robot: ArmGeometry

    def __init__(
        self,
        primitives: Mapping[str, Primitive] | None,
        seed: int,
        goal_tolerance: float,
        sensor_noise: float,
    ) -> None:
        self.primitives: Mapping[str, Primitive] = dict(primitives or {})
        self.goal_tolerance = goal_tolerance
        self.sensor_noise = sensor_noise
        self._rng = np.random.default_rng(seed)
        self.goal = "A"
        self.t = 0

    @property
    def n_joints(self) -> int:
        """Number of joints (2 or 3)."""
        return len(self.robot.init)

    def _choose_goal(self, seed: int | None, start: str | None) -> None:
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        if start is not None and start not in GOALS:
            raise InvalidInput(f"unknown start {start!r}: the shown goal must be 'A' or 'B'")
        self.goal = start or GOALS[int(self._rng.integers(len(GOALS)))]
        self.t = 0

    @abstractmethod
    def _true_q(self) -> np.ndarray:
        """The true normalised joint angles."""

    @abstractmethod
    def act_joints(self, targets: Sequence[float] | np.ndarray) -> Percepts:
        """Move the joints towards normalised targets for one control step."""

    def percepts(self) -> Percepts:
        """The current percepts (sensed joints with noise, goal flags)."""
        q = self._true_q()
        sensed = np.clip(q + self._rng.normal(0.0, self.sensor_noise, q.shape), 0.0, 1.0)
        out: dict[str, float | bool] = {f"arm.q{i}": float(v) for i, v in enumerate(sensed)}
        out.update({f"true.q{i}": float(v) for i, v in enumerate(q)})
        out["arm.t"] = float(self.t)
        for g in GOALS:
            dist = float(np.linalg.norm(q - np.asarray(self.robot.goals[g])))
            out[f"at_goal_{g}"] = dist < self.goal_tolerance
            out[f"goal_{g}.visible"] = self.goal == g
        return out

    def _check_targets(self, targets: Sequence[float] | np.ndarray) -> np.ndarray:
        arr = np.asarray(targets, dtype=float)
        if arr.shape != (self.n_joints,) or not np.all(np.isfinite(arr)):
            raise ValueError(f"expected {self.n_joints} finite joint targets, got {list(targets)}")
        clipped: np.ndarray = np.clip(arr, 0.0, 1.0)
        return clipped

    def act(self, primitive: str) -> Percepts:
        """A primitive holds the current posture for one control step (an arm has no base);
        rnnpb action patterns move it with :meth:`act_joints`."""
        if primitive not in self.primitives:
            raise InvalidInput(
                f"unknown primitive {primitive!r}: the arm world is driven by joints"
            )
        return self.act_joints(self._true_q())


class VirtualArmWorld(_ArmWorld):
    """The two-joint virtual arm of Fig. 5 (joints 0-180 degrees, normalised), kinematic."""

    robot = ARM2

    def __init__(
        self,
        primitives: Mapping[str, Primitive] | None = None,
        seed: int = 0,
        start: str | None = None,
        params: ArmParams | None = None,
        **fields: object,
    ) -> None:
        """``params``: validated parameters; else ``fields`` (``gain=``, ...) validated by
        :class:`ethobt.sims.params.ArmParams`."""
        p = resolve(ArmParams, params, fields)
        super().__init__(primitives, seed, p.goal_tolerance, p.sensor_noise)
        self.gain = p.gain
        self.q = np.asarray(self.robot.init, dtype=float)
        self.reset(seed, start)

    def _true_q(self) -> np.ndarray:
        return self.q.copy()

    def reset(self, seed: int | None = None, start: str | None = None) -> Percepts:
        """Back to the initial posture; show goal ``start`` ("A"/"B", else random)."""
        self._choose_goal(seed, start)
        self.q = np.asarray(self.robot.init, dtype=float)
        return self.percepts()

    def act_joints(self, targets: Sequence[float] | np.ndarray) -> Percepts:
        """Move each joint ``gain`` of the way to its normalised target."""
        self.q = self.q + self.gain * (self._check_targets(targets) - self.q)
        self.t += 1
        return self.percepts()

    def percepts(self) -> Percepts:
        """Joint percepts plus the hand position in the plane."""
        out = dict(super().percepts())
        hand = forward_kinematics(self.q)[2]
        out["arm.hand.x"], out["arm.hand.y"] = float(hand[0]), float(hand[1])
        return out

    def close(self) -> None:
        """Nothing to release."""


def draw_arm(ax: matplotlib.axes.Axes, q: Sequence[float], colour: str = "grey") -> None:
    """Draw the two-joint arm at normalised posture q (shoulder, elbow, hand)."""
    pts = forward_kinematics(np.asarray(q, dtype=float))
    ax.plot(pts[:, 0], pts[:, 1], "-o", color=colour, lw=2)
    ax.set_aspect("equal")


class BulletArm3World(_ArmWorld):
    """The NAO-like three-joint arm in pybullet with position control, lag and sensor noise."""

    robot = ARM3
    SUBSTEPS = 8  # physics steps of 1/240 s per control step (30 Hz control)

    def __init__(
        self,
        primitives: Mapping[str, Primitive] | None = None,
        seed: int = 0,
        start: str | None = None,
        params: Arm3Params | None = None,
        **fields: object,
    ) -> None:
        """``params``: validated parameters; else ``fields`` (``lag=``, ...) validated by
        :class:`ethobt.sims.params.Arm3Params`."""
        from ethobt.sims import quiet_pybullet
        from ethobt.sims.quiet_pybullet import pb
        from ethobt.sims.resources import urdf_path

        p = resolve(Arm3Params, params, fields)
        super().__init__(primitives, seed, p.goal_tolerance, p.sensor_noise)
        self._pb = pb
        self._client = int(quiet_pybullet.quietly(pb.connect, pb.DIRECT))
        pb.setGravity(0, 0, -9.81, physicsClientId=self._client)
        self._body = pb.loadURDF(urdf_path(URDF), useFixedBase=True, physicsClientId=self._client)
        self._joints = [0, 1, 2]
        info = [pb.getJointInfo(self._body, j, physicsClientId=self._client) for j in self._joints]
        self._lower = np.array([i[8] for i in info])
        self._upper = np.array([i[9] for i in info])
        self.lag = p.lag
        self.max_velocity = p.max_velocity
        self._pending: deque[np.ndarray] = deque()
        self.reset(seed, start)

    def _to_rad(self, q: np.ndarray) -> np.ndarray:
        rad: np.ndarray = self._lower + q * (self._upper - self._lower)
        return rad

    def _true_q(self) -> np.ndarray:
        states = self._pb.getJointStates(self._body, self._joints, physicsClientId=self._client)
        rad = np.array([s[0] for s in states])
        q: np.ndarray = np.clip((rad - self._lower) / (self._upper - self._lower), 0.0, 1.0)
        return q

    def _command(self, q: np.ndarray) -> None:
        for j, target in zip(self._joints, self._to_rad(q), strict=True):
            self._pb.setJointMotorControl2(
                self._body,
                j,
                self._pb.POSITION_CONTROL,
                targetPosition=float(target),
                force=5.0,
                maxVelocity=self.max_velocity,
                physicsClientId=self._client,
            )

    def reset(self, seed: int | None = None, start: str | None = None) -> Percepts:
        """Arm to the initial posture, motors holding it; show goal ``start``."""
        self._choose_goal(seed, start)
        init = np.asarray(self.robot.init, dtype=float)
        for j, rad in zip(self._joints, self._to_rad(init), strict=True):
            self._pb.resetJointState(self._body, j, float(rad), physicsClientId=self._client)
        self._pending = deque([init] * self.lag)
        self._command(init)
        return self.percepts()

    def act_joints(self, targets: Sequence[float] | np.ndarray) -> Percepts:
        """Queue the targets; the motors get the ones from ``lag`` steps ago."""
        self._pending.append(self._check_targets(targets))
        self._command(self._pending.popleft())
        for _ in range(self.SUBSTEPS):
            self._pb.stepSimulation(physicsClientId=self._client)
        self.t += 1
        return self.percepts()

    def close(self) -> None:
        """Disconnect from pybullet."""
        if self._client >= 0:
            self._pb.disconnect(physicsClientId=self._client)
            self._client = -1


def run_movement(
    world: VirtualArmWorld | BulletArm3World, pattern: Movement, start: str | None = None
) -> np.ndarray:
    """Execute an ``RnnpbActionPattern`` on an arm from its initial posture (eq. (11) in the
    loop) and return the true joint trajectory (L, n_joints), comparable with a reference."""
    percepts = world.reset(start=start)
    pattern.reset()
    rows = [world._true_q()]
    while not pattern.finished:
        percepts = world.act_joints(pattern.step(percepts))
        rows.append(world._true_q())
    return np.asarray(rows)
