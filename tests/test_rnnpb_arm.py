"""The arm worlds of sims/arm.py: joint control, percepts and goal flags."""

from __future__ import annotations

import numpy as np
import pytest

from ethobt.dsl.world import TABLE2_PRIMITIVES, JointWorld, Primitive
from ethobt.rnnpb.references import ARM2
from ethobt.sims import make_world
from ethobt.sims.arm import VirtualArmWorld, draw_arm


def test_virtual_arm_moves_by_gain_and_flags_goals() -> None:
    world = VirtualArmWorld(gain=0.5, seed=3)
    assert isinstance(world, JointWorld)
    p = world.reset(start="A")
    assert (p["arm.q0"], p["arm.q1"]) == ARM2.init
    assert p["goal_A.visible"] and not p["goal_B.visible"]
    assert not p["at_goal_A"] and p["arm.t"] == 0
    goal = np.asarray(ARM2.goals["A"])
    p = world.act_joints(goal)
    assert p["arm.q0"] == pytest.approx((ARM2.init[0] + goal[0]) / 2)
    for _ in range(10):
        p = world.act_joints(goal)
    assert p["at_goal_A"] and not p["at_goal_B"] and p["arm.t"] == 11
    hand = np.array([p["arm.hand.x"], p["arm.hand.y"]])
    theta = np.deg2rad(goal * 180)
    expected = [
        np.cos(theta[0]) + 0.8 * np.cos(theta.sum()),
        np.sin(theta[0]) + 0.8 * np.sin(theta.sum()),
    ]
    assert np.allclose(hand, expected, atol=1e-3)
    with pytest.raises(ValueError, match="start"):
        world.reset(start="C")


def test_shown_goal_is_drawn_from_the_seed() -> None:
    world = VirtualArmWorld()
    shown = {world.reset(seed=s)["goal_A.visible"] for s in range(12)}
    assert shown == {True, False}
    a = [world.reset(seed=7)["goal_B.visible"] for _ in range(3)]
    assert len(set(a)) == 1


def test_primitives_hold_the_posture_and_factory() -> None:
    world = make_world("arm", primitives={"HOLD": Primitive(0, 0)}, start="B")
    assert isinstance(world, VirtualArmWorld)
    world.act_joints([0.5, 0.5])
    before = world.percepts()
    after = world.act("HOLD")
    assert after["arm.q0"] == before["arm.q0"] and after["arm.t"] == 2
    with pytest.raises(ValueError, match="unknown primitive"):
        world.act("MOVE_F")
    with pytest.raises(ValueError, match="unknown world backend 'arm9'"):
        make_world("arm9", primitives={})
    table2 = make_world("arm", primitives=TABLE2_PRIMITIVES)
    assert set(table2.primitives) == set(TABLE2_PRIMITIVES)


def test_draw_arm_plots_shoulder_elbow_hand() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    draw_arm(ax, [0.5, 0.0])
    xs, ys = ax.lines[0].get_data()
    assert np.allclose(xs, [0.0, 0.0, 0.0], atol=1e-12) and np.allclose(ys, [0.0, 1.0, 1.8])
    plt.close(fig)


def test_trained_arm3_movements_reach_their_goals_on_the_bullet_arm() -> None:
    """demos/arm3_model.npz (network 89 of the arm3 Adam run) executed with eq. (11)."""
    from pathlib import Path

    from ethobt.rnnpb.metrics import errors
    from ethobt.rnnpb.model_io import load_model
    from ethobt.rnnpb.pattern import RnnpbActionPattern
    from ethobt.sims.arm import BulletArm3World, run_movement

    path = Path(__file__).resolve().parent.parent / "demos" / "arm3_model.npz"
    model = load_model(path)
    world = BulletArm3World(lag=1, sensor_noise=0.005)
    try:
        for i, name in enumerate(model.names):
            ap = RnnpbActionPattern(path, pb=model.pb[i].tolist())
            traj = run_movement(world, ap, start=name[0])
            assert traj.shape == (50, 3)
            # measured: E_goal 0.004-0.014 for A1, A2, B1, B2 with this lag and noise
            assert errors(model.demos[i], traj, model.timing).e_goal < 0.03, name
            assert world.percepts()[f"at_goal_{name[0]}"]
    finally:
        world.close()
