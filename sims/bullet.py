"""The pybullet arena: a differential-drive robot with a pan/tilt camera (Sec. 5.1-5.3, ASM paper).

The playground of ``ethobt.sims.arena`` rebuilt in rigid-body physics: a 2 m x 2 m floor with
its edge marked, a red box to push, a green goal zone and a blue charging dock. Each
Table 2 primitive becomes wheel velocity commands run until the wheel encoders have
turned through the angles the wheel geometry asks for; what the robot really does is
what physics gives (slip, contact with the box). Percepts come from the camera image
through ``ethobt.sims.perception`` (HSV blobs -> Bayes-filter logical sensors); the robot's
own pose is dead-reckoned from the wheel encoders. Ground truth is under ``true.*``. The
bodies and the geometry they share are built by :mod:`ethobt.sims.bullet_scene`.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import numpy.typing as npt

from ethobt.base.errors import InvalidInput
from ethobt.base.fileio import open_atomic
from ethobt.dsl.world import TABLE2_PRIMITIVES, PerceptLayout, Percepts, PerceptVector, Primitive
from ethobt.sims import arena, quiet_pybullet
from ethobt.sims.bullet_scene import (
    BOX_HEIGHT,
    BUMPER_FRONT,
    CAMERA_HEIGHT,
    CAMERA_TILT,
    MAST_X,
    TIME_STEP,
    WHEEL_RADIUS,
    WHEEL_TRACK,
    build_scene,
    quat,
)
from ethobt.sims.params import BulletParams, resolve
from ethobt.sims.perception import (
    AreaCalibration,
    CameraModel,
    Detection,
    LogicalSensors,
    Pose,
    detect,
    load_calibration,
    wrap_deg,
)
from ethobt.sims.quiet_pybullet import pb

WHEEL_SPEED = 6.0  # rad/s, about 0.21 m/s at the rim
WHEEL_ACCEL = 60.0  # rad/s^2: no wheel slip at start and stop
MOTOR_FORCE = 2.0  # N m
MAX_STEPS = 120  # per primitive: one simulated second at most
PAN_PERIOD = 36  # primitives per pan scan (when scanning)


class BulletWorld:
    """The PBIG and charging arena in pybullet; implements ``ethobt.dsl.world.World``."""

    def __init__(
        self,
        primitives: Mapping[str, Primitive] = TABLE2_PRIMITIVES,
        seed: int = 0,
        start: str | None = None,
        params: BulletParams | None = None,
        gui: bool = False,
        snapshots: Path | None = None,
        snapshot_every: int = 10,
        calibration: Mapping[str, AreaCalibration] | None = None,
        **fields: object,
    ) -> None:
        """``params``: a loaded task's validated parameters; else ``fields`` (``pan=``, ...)
        validated by :class:`ethobt.sims.params.BulletParams`. The rest only show the run
        (window, snapshots) or replace the colour calibration."""
        p = resolve(BulletParams, params, fields)
        self.primitives: Mapping[str, Primitive] = dict(primitives)
        self.motion_noise = p.motion_noise
        self.sensor_noise = p.sensor_noise  # std of Gaussian pixel noise, as a fraction of 255
        self.camera_range = p.camera_range
        self.battery_drain = p.battery_drain
        self.charge_rate = p.charge_rate
        self.use_camera = p.camera
        self.snapshots = Path(snapshots) if snapshots is not None else None
        self.snapshot_every = snapshot_every
        self.pan_centre = p.pan
        self.pan_scan = p.pan_scan  # amplitude (deg) of a triangle-wave scan around ``pan``
        self.camera = CameraModel(half_fov=p.half_fov)
        self.calibration = calibration if calibration is not None else load_calibration()
        self.sensors = LogicalSensors()
        if gui and sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
            raise InvalidInput("the pybullet window needs a display, and DISPLAY is not set")
        self.client = int(quiet_pybullet.quietly(pb.connect, pb.GUI if gui else pb.DIRECT))
        if gui:  # look down on the arena, without pybullet's side panels
            pb.configureDebugVisualizer(pb.COV_ENABLE_GUI, 0, physicsClientId=self.client)
            pb.resetDebugVisualizerCamera(2.6, 0.0, -65.0, (0.0, -0.2, 0.0),
                                          physicsClientId=self.client)  # fmt: skip
        self.odometry: Pose = (0.0, 0.0, 0.0)
        self._layout: PerceptLayout | None = None  # the slots of the percept vectors
        self._seed, self._start = seed, start
        self.reset(seed, start)

    # -- World protocol ----------------------------------------------------------------

    def reset(self, seed: int | None = None, start: str | None = None) -> Percepts:
        """Put robot and box at a named start of ``ethobt.sims.arena.STARTS``; clear the beliefs."""
        if seed is not None:
            self._seed = seed
        self.rng = np.random.default_rng(self._seed)
        name = start or self._start or arena.DEFAULT_START
        if name not in arena.STARTS:
            known = ", ".join(arena.STARTS)
            raise InvalidInput(f"unknown start configuration '{name}' (known: {known})")
        cfg = arena.STARTS[name]
        self._build()
        self.ticks = 0
        self.place(cfg.robot, cfg.box)
        self.battery = cfg.battery
        self.sensors.reset()
        self._settle(20)
        return self._perceive()

    def _build(self) -> None:
        """A fresh simulation of the arena (:func:`ethobt.sims.bullet_scene.build_scene`)."""
        b = build_scene(self.client)
        self.floor, self.box, self.robot, self.wheels = b.floor, b.box, b.robot, b.wheels
        self.pan_joint, self.tilt_joint, self.camera_link = b.pan_joint, b.tilt_joint, b.camera_link
        self._inertial = b.inertial

    def place(self, robot: Pose, box: tuple[float, float], box_yaw: float = 0.0) -> None:
        """Set up a scene (episode start, calibration): robot and box at rest, camera aimed.

        The odometry restarts at the true pose: the robot knows where it starts.
        """
        c = self.client
        com = pb.multiplyTransforms((robot[0], robot[1], WHEEL_RADIUS), quat(robot[2]),
                                    *self._inertial)  # fmt: skip
        pb.resetBasePositionAndOrientation(self.robot, *com, physicsClientId=c)
        pb.resetBaseVelocity(self.robot, (0, 0, 0), (0, 0, 0), physicsClientId=c)
        for j in range(pb.getNumJoints(self.robot, physicsClientId=c)):
            pb.resetJointState(self.robot, j, 0.0, 0.0, physicsClientId=c)
        pb.resetJointState(self.robot, self.tilt_joint, math.radians(CAMERA_TILT),
                           physicsClientId=c)  # fmt: skip
        pb.resetJointState(self.robot, self.pan_joint, math.radians(self._pan_target()),
                           physicsClientId=c)  # fmt: skip
        pb.resetBasePositionAndOrientation(self.box, (*box, BOX_HEIGHT / 2), quat(box_yaw),
                                           physicsClientId=c)  # fmt: skip
        pb.resetBaseVelocity(self.box, (0, 0, 0), (0, 0, 0), physicsClientId=c)
        self.odometry = robot
        self._encoders = self._wheel_angles()

    def act(self, primitive: str) -> Percepts:
        """Run one Table 2 primitive as wheel velocity commands, then perceive."""
        if primitive not in self.primitives:
            known = ", ".join(self.primitives)
            raise InvalidInput(f"unknown primitive '{primitive}' (known: {known})")
        prim = self.primitives[primitive]
        forward = prim.forward / 1000.0
        turn = math.radians(prim.turn)
        travel = np.array([forward - turn * WHEEL_TRACK / 2, forward + turn * WHEEL_TRACK / 2])
        if self.motion_noise > 0:
            travel *= 1.0 + self.motion_noise * self.rng.standard_normal(2)
        self._drive(travel / WHEEL_RADIUS)
        self.ticks += 1
        self.battery = arena.battery_after(
            self.battery, prim, self._docked(), self.battery_drain, self.charge_rate
        )
        self.sensors.predict(self.odometry, BUMPER_FRONT + arena.BOX_HALF)
        return self._perceive()

    def close(self) -> None:
        if pb.isConnected(self.client):
            pb.disconnect(self.client)

    # -- motion ------------------------------------------------------------------------

    def _wheel_angles(self) -> npt.NDArray[np.float64]:
        states = pb.getJointStates(self.robot, self.wheels, physicsClientId=self.client)
        return np.array([s[0] for s in states])

    def _command(self, velocities: npt.NDArray[np.float64]) -> None:
        pb.setJointMotorControlArray(
            self.robot, self.wheels, pb.VELOCITY_CONTROL, targetVelocities=velocities.tolist(),
            forces=[MOTOR_FORCE, MOTOR_FORCE], physicsClientId=self.client,
        )  # fmt: skip
        pb.setJointMotorControlArray(
            self.robot, (self.pan_joint, self.tilt_joint), pb.POSITION_CONTROL,
            targetPositions=(math.radians(self._pan_target()), math.radians(CAMERA_TILT)),
            forces=(1.0, 1.0), physicsClientId=self.client,
        )  # fmt: skip

    def _pan_target(self) -> float:
        """Pan angle (deg): fixed at ``pan``, or a triangle-wave scan of ``pan_scan`` about it.

        One scan period is ``PAN_PERIOD`` primitives.
        """
        phase = (self.ticks / PAN_PERIOD) % 1.0
        wave = 4.0 * phase - 1.0 if phase < 0.5 else 3.0 - 4.0 * phase
        return self.pan_centre + self.pan_scan * wave

    def _drive(self, angles: npt.NDArray[np.float64]) -> None:
        """Turn the wheels through ``angles`` (rad) on a trapezoidal velocity profile.

        The wheel that turns furthest follows the profile (acceleration ``WHEEL_ACCEL``,
        cruise ``WHEEL_SPEED``, stopping when its encoder reaches the target); the other
        wheel keeps the same fraction of its own target -- the way a motor controller
        with encoders executes a move. The base itself is never placed by hand.
        """
        start = self._wheel_angles()
        lead = int(np.argmax(np.abs(angles)))
        total = abs(float(angles[lead]))
        target = np.where(np.abs(angles) > 1e-9, angles, 1e-9)
        speed = 0.0
        for _ in range(MAX_STEPS if total > 1e-3 else 0):
            fraction = (self._wheel_angles() - start) / target  # of each wheel's own target
            remaining = total * (1.0 - float(fraction[lead]))
            if remaining < 1e-3:
                break
            speed = min(WHEEL_SPEED, speed + WHEEL_ACCEL * TIME_STEP,
                        math.sqrt(2.0 * WHEEL_ACCEL * remaining))  # fmt: skip
            lag = 0.2 * (fraction[lead] - fraction) * angles / TIME_STEP  # keep them in step
            self._command(speed * angles / total + lag)
            self._step()
        self._settle(4)

    def _settle(self, steps: int) -> None:
        self._command(np.zeros(2))
        for _ in range(steps):
            self._step()

    def _step(self) -> None:
        """One physics step, with odometry integrated from the wheel encoders."""
        pb.stepSimulation(physicsClientId=self.client)
        enc = self._wheel_angles()
        dl, dr = (enc - self._encoders) * WHEEL_RADIUS
        self._encoders = enc
        x, y, heading = self.odometry
        dtheta = (dr - dl) / WHEEL_TRACK
        mid = math.radians(heading) + dtheta / 2
        ds = (dl + dr) / 2
        self.odometry = (
            x + ds * math.cos(mid),
            y + ds * math.sin(mid),
            heading + math.degrees(dtheta),
        )

    # -- perception --------------------------------------------------------------------

    def true_pose(self) -> Pose:
        """The axle midpoint and heading (pybullet reports the base's centre of mass)."""
        com = pb.getBasePositionAndOrientation(self.robot, physicsClientId=self.client)
        pos, orn = pb.multiplyTransforms(*com, *pb.invertTransform(*self._inertial))
        yaw = pb.getEulerFromQuaternion(orn)[2]
        return pos[0], pos[1], math.degrees(yaw)

    def box_position(self) -> tuple[float, float]:
        pos, _ = pb.getBasePositionAndOrientation(self.box, physicsClientId=self.client)
        return pos[0], pos[1]

    def _docked(self) -> bool:
        x, y, _ = self.true_pose()
        return math.dist((x, y), arena.DOCK_CENTRE) <= arena.DOCK_RADIUS

    def pan_angle(self) -> float:
        """The pan joint's actual angle in degrees (left positive)."""
        state = pb.getJointState(self.robot, self.pan_joint, physicsClientId=self.client)
        return math.degrees(state[0])

    def camera_position(self) -> tuple[float, float, float]:
        """The camera link's true position in the world."""
        state = pb.getLinkState(self.robot, self.camera_link, computeForwardKinematics=True,
                                physicsClientId=self.client)  # fmt: skip
        return state[4][0], state[4][1], state[4][2]

    def render_camera(self) -> npt.NDArray[np.uint8]:
        """The robot camera's RGB image (TinyRenderer) from the camera link's pose."""
        state = pb.getLinkState(self.robot, self.camera_link, computeForwardKinematics=True,
                                physicsClientId=self.client)  # fmt: skip
        pos, orn = state[4], state[5]
        rot = np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)
        target = np.asarray(pos) + rot[:, 0]
        view = pb.computeViewMatrix(pos, target.tolist(), rot[:, 2].tolist())
        cam = self.camera
        proj = pb.computeProjectionMatrixFOV(cam.vertical_fov, cam.width / cam.height, 0.02, 5.0)
        return self._image(cam.width, cam.height, view, proj)

    def render_top(self, size: int = 320) -> npt.NDArray[np.uint8]:
        """A top-down RGB view of the whole arena (for snapshots)."""
        view = pb.computeViewMatrix((0, 0, 6.0), (0, 0, 0), (0, 1, 0))
        proj = pb.computeProjectionMatrixFOV(2 * math.degrees(math.atan(1.15 / 6.0)), 1.0, 1.0, 7.0)
        return self._image(size, size, view, proj)

    def _image(self, w: int, h: int, view: object, proj: object) -> npt.NDArray[np.uint8]:
        img = pb.getCameraImage(
            w,
            h,
            view,
            proj,
            renderer=pb.ER_TINY_RENDERER,
            flags=pb.ER_NO_SEGMENTATION_MASK,
            physicsClientId=self.client,
        )
        return np.reshape(np.asarray(img[2], dtype=np.uint8), (h, w, 4))[..., :3]

    def camera_pose(self) -> Pose:
        """The camera's position and the robot's heading in the odometry frame."""
        x, y, heading = self.odometry
        h = math.radians(heading)
        return x + MAST_X * math.cos(h), y + MAST_X * math.sin(h), heading

    def _visible_ranges(self) -> dict[str, tuple[float, float]]:
        """Horizontal distances from the camera at which each object is inside the image."""
        low = math.tan(math.radians(CAMERA_TILT + self.camera.vertical_fov / 2))
        return {
            "box": ((CAMERA_HEIGHT - BOX_HEIGHT) / low + arena.BOX_HALF, self.camera_range),
            "goal": (CAMERA_HEIGHT / low, self.camera_range),
            "dock": (CAMERA_HEIGHT / low, self.camera_range),
        }

    def _geometric_detections(self) -> dict[str, Detection | None]:
        """Camera off: ideal detections from ground truth, for the objects in the field of view."""
        pos = self.camera_position()
        heading, pan = self.true_pose()[2], self.pan_angle()
        ranges = self._visible_ranges()
        found: dict[str, Detection | None] = {}
        for name, (ox, oy) in self.object_positions().items():
            bearing = float(wrap_deg(math.degrees(math.atan2(oy - pos[1], ox - pos[0])) - heading))
            dist = math.hypot(ox - pos[0], oy - pos[1])
            lo, hi = ranges[name]
            visible = abs(wrap_deg(bearing - pan)) <= self.camera.half_fov and lo <= dist <= hi
            found[name] = Detection(bearing, dist, None) if visible else None
        return found

    def object_positions(self) -> dict[str, tuple[float, float]]:
        return {"box": self.box_position(), "goal": arena.GOAL_CENTRE, "dock": arena.DOCK_CENTRE}

    def _perceive(self) -> Percepts:
        pan = self.pan_angle()
        if self.use_camera:
            rgb = self.render_camera()
            if self.sensor_noise > 0:
                noise = self.rng.normal(0.0, 255.0 * self.sensor_noise, rgb.shape)
                rgb = np.clip(rgb + noise, 0, 255).astype(np.uint8)
            detections = detect(rgb, self.camera, self.calibration, pan)
            if self.snapshots is not None and self.ticks % self.snapshot_every == 0:
                self._snapshot(rgb)
        else:
            detections = self._geometric_detections()
        self.sensors.update(self.camera_pose(), pan, detections, self.camera.half_fov,
                            self._visible_ranges())  # fmt: skip
        x, y, heading = self.true_pose()
        bx, by = self.box_position()
        out: dict[str, float | bool] = self.sensors.percepts(self.odometry, detections)
        out.update({
            "box_in_goal": math.dist((bx, by), arena.GOAL_CENTRE) <= arena.GOAL_RADIUS,
            "docked": self._docked(),
            "battery.level": self.battery,
            "robot.x": self.odometry[0],
            "robot.y": self.odometry[1],
            "robot.heading": float(wrap_deg(self.odometry[2])),
            "out_of_arena": max(abs(x), abs(y)) > arena.HALF_SIZE,
            "true.robot.x": x,
            "true.robot.y": y,
            "true.robot.heading": heading,
            "true.box.x": bx,
            "true.box.y": by,
        })  # fmt: skip
        # The fast path of ethobt: the same names in the same order every tick, as one vector.
        if self._layout is None or self._layout.names != tuple(out):
            self._layout = PerceptLayout(out)
        return PerceptVector(self._layout, list(out.values()))

    def _snapshot(self, rgb: npt.NDArray[np.uint8]) -> None:
        from matplotlib.image import imsave

        assert self.snapshots is not None
        for kind, image in (("top", self.render_top()), ("camera", rgb)):
            with open_atomic(self.snapshots / f"{kind}_{self.ticks:05d}.png") as fh:
                imsave(fh, image, format="png")
