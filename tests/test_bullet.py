"""The pybullet arena: wheel-driven primitives, rendered-frame perception, battery, tasks."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import pytest
from matplotlib.image import imread

from ethobt.dsl.loading import load_task
from ethobt.dsl.world import World
from ethobt.engine.interpreter import Interpreter
from ethobt.sims import arena, make_world
from ethobt.sims.bullet import BulletWorld
from ethobt.sims.calibration import view_object
from ethobt.sims.kinematic import KinematicWorld, relative
from tests.conftest import TASKS


@pytest.fixture(scope="module")
def world() -> Iterator[BulletWorld]:
    w = BulletWorld()
    yield w
    w.close()


def test_bullet_world_satisfies_the_protocol_and_reports_every_percept(world: BulletWorld) -> None:
    from ethobt.sims.backends import BULLET

    assert isinstance(world, World)
    p = world.reset(start="left")
    assert {k for k in p if not k.startswith("true.")} == BULLET.percept_names()
    assert {"box.confidence", "true.robot.x", "true.box.x"} <= set(p)
    assert (p["true.robot.x"], p["true.robot.y"]) == pytest.approx((0.1, -0.75), abs=2e-3)
    assert (p["true.box.x"], p["true.box.y"]) == pytest.approx((-0.2, -0.05), abs=1e-3)


def test_forward_and_turn_primitives_move_the_wheels_as_table_2_says(world: BulletWorld) -> None:
    world.reset(start="left")
    for _ in range(5):
        p = world.act("MOVE_F")
    assert p["true.robot.y"] - -0.75 == pytest.approx(0.2, abs=0.01)  # 5 x 40 mm
    assert p["true.robot.x"] == pytest.approx(0.1, abs=0.005)
    for _ in range(18):
        p = world.act("TURN_L")
    assert p["true.robot.heading"] == pytest.approx(180.0, abs=3.0) or p[
        "true.robot.heading"
    ] == pytest.approx(-180.0, abs=3.0)
    assert math.dist((p["true.robot.x"], p["true.robot.y"]), (0.1, -0.55)) < 0.01
    # dead reckoning from the wheel encoders follows the real motion
    assert math.dist((p["robot.x"], p["robot.y"]), (p["true.robot.x"], p["true.robot.y"])) < 0.01


def test_the_bumper_pushes_the_box(world: BulletWorld) -> None:
    world.reset(start="left")
    for _ in range(5):
        world.act("TURN_L")  # face the box (23 deg to the left)
    for _ in range(22):
        p = world.act("MOVE_F")
    moved = math.dist((p["true.box.x"], p["true.box.y"]), (-0.2, -0.05))
    assert moved > 0.1  # pushed, by contact only
    assert p["true.box.y"] > -0.05
    assert p["box.dist"] == pytest.approx(0.2, abs=0.03)  # held against the bumper


def test_overrun_and_unknown_names(world: BulletWorld) -> None:
    world.reset(start="left")
    for _ in range(7):
        p = world.act("BACK")
    assert p["out_of_arena"] is True  # 0.28 m backwards from y = -0.75
    with pytest.raises(ValueError, match="unknown primitive 'JUMP'"):
        world.act("JUMP")
    with pytest.raises(ValueError, match="unknown start configuration 'nowhere'"):
        world.reset(start="nowhere")


def test_battery_drains_like_the_kinematic_world_and_charges_on_the_dock(
    world: BulletWorld,
) -> None:
    kin = KinematicWorld(start="low_battery")
    p = world.reset(start="low_battery")
    assert p["battery.level"] == 0.3
    for prim in ("MOVE_F", "TURN_L", "BACK_R", "MOVE_FL"):
        p, q = world.act(prim), kin.act(prim)
        assert p["battery.level"] == pytest.approx(q["battery.level"])
    world.place((*arena.DOCK_CENTRE, 45.0), (0.5, 0.5))
    p = world.act("TURN_L")
    assert p["docked"] is True
    assert p["battery.level"] == pytest.approx(q["battery.level"] - 0.004 + 0.05)


@pytest.mark.parametrize("dist", [0.4, 0.6, 0.9, 1.3])
def test_rendered_box_bearing_and_distance_within_tolerance(
    world: BulletWorld, dist: float
) -> None:
    """Raw camera error for a visible, uncut box: 2.5 deg and 15 % (docs/physics-world.md)."""
    for bearing in (-20.0, 0.0, 20.0):
        for yaw in (0.0, 30.0):
            found, true_bearing, true_dist = view_object(world, "box", dist, bearing, yaw)
            assert found is not None
            assert found.bearing == pytest.approx(true_bearing, abs=2.5)
            assert found.dist == pytest.approx(true_dist, rel=0.15)


@pytest.mark.parametrize("name", ["goal", "dock"])
def test_rendered_floor_patches_bearing_and_distance(world: BulletWorld, name: str) -> None:
    for dist in (0.6, 1.2, 2.0):
        for bearing in (-15.0, 0.0, 15.0):
            found, true_bearing, true_dist = view_object(world, name, dist, bearing)
            assert found is not None
            assert found.bearing == pytest.approx(true_bearing, abs=1.5)
            assert found.dist == pytest.approx(true_dist, rel=0.1)


def test_panned_camera_bearings_include_the_pan_angle() -> None:
    w = BulletWorld(pan=20.0)
    try:
        p = w.reset(start="left")
        assert w.pan_angle() == pytest.approx(20.0, abs=0.5)
        pose = (p["true.robot.x"], p["true.robot.y"], p["true.robot.heading"])
        bx, by = p["true.box.x"], p["true.box.y"]
        true_bearing = math.degrees(math.atan2(by - pose[1], bx - pose[0])) - pose[2]
        assert p["box.seen"] is True
        assert p["box.bearing"] == pytest.approx(true_bearing, abs=2.0)
    finally:
        w.close()


def test_scanning_camera_sweeps_and_still_tracks_the_box() -> None:
    w = BulletWorld(pan_scan=25.0)
    try:
        pans, errors = [], []
        for i in range(24):
            p = w.act("TURN_R" if i < 10 else "TURN_L")
            pans.append(w.pan_angle())
            pose = (p["true.robot.x"], p["true.robot.y"], p["true.robot.heading"])
            true_bearing, _ = relative(pose, (p["true.box.x"], p["true.box.y"]))
            errors.append(abs(p["box.bearing"] - true_bearing))
    finally:
        w.close()
    assert max(pans) - min(pans) > 45.0  # the head sweeps +-25 deg
    assert max(errors[-8:]) < 2.0  # the box, seen through a panned camera


def test_gui_without_a_display_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    with pytest.raises(ValueError, match="needs a display"):
        BulletWorld(gui=True)


def test_snapshots_save_top_view_and_camera_frames(tmp_path: Path) -> None:
    w = BulletWorld(snapshots=tmp_path, snapshot_every=2)
    try:
        for _ in range(4):
            w.act("TURN_L")
    finally:
        w.close()
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [f"{kind}_{t:05d}.png" for kind in ("camera", "top") for t in (0, 2, 4)]
    assert imread(tmp_path / "camera_00002.png").shape[:2] == (120, 160)
    assert imread(tmp_path / "top_00000.png").shape[:2] == (320, 320)


@pytest.mark.parametrize("start", ["left", "right"])
def test_hand_coded_pbig_task_succeeds_in_the_bullet_world(start: str) -> None:
    loaded = load_task(TASKS / "pbig.yaml")
    world = make_world("bullet", primitives=loaded.task.primitive_table(), start=start)
    try:
        result = Interpreter(loaded.task, loaded.path.parent).run(world, start=start)
    finally:
        world.close()
    assert result.success and result.reason == "goal"
    assert result.steps < 200
