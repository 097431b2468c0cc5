"""The pybullet arena's bodies: the floor with its edge marked, the goal and dock markings, the
box to push and the robot (``assets/robot.urdf``), with the geometry they share.

:func:`build_scene` makes them in a fresh simulation; :class:`ethobt.sims.bullet.BulletWorld`
drives them (Sec. 5.1-5.3 of the ASM paper).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ethobt.sims import arena, quiet_pybullet
from ethobt.sims.perception import OBJECT_RGBA
from ethobt.sims.quiet_pybullet import pb
from ethobt.sims.resources import urdf_path

#: The robot model, a package resource (see :func:`ethobt.sims.resources.urdf_path`).
URDF = "robot.urdf"
WHEEL_RADIUS = 0.035
WHEEL_TRACK = 0.2
BUMPER_FRONT = 0.125  # bumper face, metres ahead of the axle
MAST_X = -0.04  # camera mast, metres ahead of the axle (so: behind it)
CAMERA_HEIGHT = 0.25
CAMERA_TILT = 25.0  # degrees down
BOX_HEIGHT = 0.1
BOX_MASS = 0.2  # kg: light enough to push
BOX_FRICTION = 0.4  # times the floor's 1.0: the box stops when no longer pushed
BUMPER_FRICTION = 0.2  # a smooth plastic face: the box slides along it
TIME_STEP = 1.0 / 120.0
SOLVER_ITERATIONS = 20  # fewer than pybullet's 50: enough for a handful of contacts


def quat(heading_deg: float) -> tuple[float, float, float, float]:
    """The orientation of a heading about the vertical axis, as pybullet's quaternion."""
    q = pb.getQuaternionFromEuler((0.0, 0.0, math.radians(heading_deg)))
    return (q[0], q[1], q[2], q[3])


@dataclass(frozen=True)
class Bodies:
    """The ids of what :func:`build_scene` made, and the robot's joints."""

    floor: int
    box: int
    robot: int
    wheels: tuple[int, int]
    pan_joint: int
    tilt_joint: int
    camera_link: int
    #: the robot base's centre of mass in its URDF frame (position, orientation)
    inertial: tuple[tuple[float, ...], tuple[float, ...]]


def build_scene(c: int) -> Bodies:
    """Reset simulation ``c`` and build the arena in it: no contact caches carried over."""
    quiet_pybullet.quietly(pb.resetSimulation, physicsClientId=c)
    pb.setGravity(0, 0, -9.81, physicsClientId=c)
    pb.setPhysicsEngineParameter(fixedTimeStep=TIME_STEP, numSolverIterations=SOLVER_ITERATIONS,
                                 physicsClientId=c)  # fmt: skip
    plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
    floor_vis = pb.createVisualShape(
        pb.GEOM_BOX, halfExtents=(2.5, 2.5, 0.001), rgbaColor=(0.85, 0.85, 0.82, 1),
        visualFramePosition=(0, 0, -0.001), physicsClientId=c,
    )  # fmt: skip
    floor = pb.createMultiBody(0, plane, floor_vis, physicsClientId=c)
    pb.changeDynamics(floor, -1, lateralFriction=1.0, physicsClientId=c)
    h = arena.HALF_SIZE
    for pos, ext in (
        ((0, h, 0), (h + 0.02, 0.02, 0.001)),
        ((0, -h, 0), (h + 0.02, 0.02, 0.001)),
        ((h, 0, 0), (0.02, h + 0.02, 0.001)),
        ((-h, 0, 0), (0.02, h + 0.02, 0.001)),
    ):
        _marker(c, pb.GEOM_BOX, (0.1, 0.1, 0.1, 1), pos, halfExtents=ext)
    _marker(c, pb.GEOM_CYLINDER, OBJECT_RGBA["goal"], (*arena.GOAL_CENTRE, 0.001),
            radius=arena.GOAL_RADIUS, length=0.002)  # fmt: skip
    _marker(c, pb.GEOM_CYLINDER, OBJECT_RGBA["dock"], (*arena.DOCK_CENTRE, 0.001),
            radius=arena.DOCK_RADIUS, length=0.002)  # fmt: skip
    half = arena.BOX_HALF
    box = pb.createMultiBody(
        BOX_MASS,
        pb.createCollisionShape(pb.GEOM_BOX, halfExtents=(half, half, BOX_HEIGHT / 2),
                                physicsClientId=c),
        pb.createVisualShape(pb.GEOM_BOX, halfExtents=(half, half, BOX_HEIGHT / 2),
                             rgbaColor=OBJECT_RGBA["box"], physicsClientId=c),
        physicsClientId=c,
    )  # fmt: skip
    pb.changeDynamics(box, -1, lateralFriction=BOX_FRICTION, physicsClientId=c)
    robot = pb.loadURDF(urdf_path(URDF), (0, 0, WHEEL_RADIUS), physicsClientId=c)
    joints = {
        pb.getJointInfo(robot, j, physicsClientId=c)[1].decode(): j
        for j in range(pb.getNumJoints(robot, physicsClientId=c))
    }
    wheels = (joints["left_wheel_joint"], joints["right_wheel_joint"])
    info = pb.getDynamicsInfo(robot, -1, physicsClientId=c)
    for w in wheels:  # rubber tyres
        pb.changeDynamics(robot, w, lateralFriction=1.0, physicsClientId=c)
    pb.changeDynamics(robot, joints["bumper_joint"], lateralFriction=BUMPER_FRICTION,
                      physicsClientId=c)  # fmt: skip
    for name in ("rear_caster_joint", "front_skid_joint"):
        pb.changeDynamics(robot, joints[name], lateralFriction=0.0,
                          rollingFriction=0.0, physicsClientId=c)  # fmt: skip
    return Bodies(
        floor,
        box,
        robot,
        wheels,
        joints["pan_joint"],
        joints["tilt_joint"],
        joints["tilt_joint"],  # a joint's index is its child link's index
        (info[3], info[4]),
    )


def _marker(
    c: int, shape: int, rgba: tuple[float, ...], pos: tuple[float, ...], **kw: object
) -> None:
    """A visual-only floor marking (no collision): arena edge, goal zone, dock."""
    vis = pb.createVisualShape(shape, rgbaColor=rgba, physicsClientId=c, **kw)
    pb.createMultiBody(0, -1, vis, basePosition=pos, physicsClientId=c)
