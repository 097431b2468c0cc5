"""Learning, recognition (eq. 10), generation and the rnnpb action pattern on arm worlds.

One short fixed-seed training run (one network, Adam) is shared by the tests of this file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ethobt.dsl.world import JointWorld
from ethobt.rnnpb.experiment import ExperimentConfig, ExperimentResult, run_experiment
from ethobt.rnnpb.metrics import errors
from ethobt.rnnpb.model_io import Model, save_model
from ethobt.rnnpb.pattern import RnnpbActionPattern
from ethobt.rnnpb.references import ARM3, references
from ethobt.rnnpb.training import Hyper, generate, recognize
from ethobt.sims.arm import BulletArm3World, VirtualArmWorld

ITERATIONS = 1000
#: Measured with this seed: the worst E_goal over the six actions is 0.020 after 1000 Adam
#: iterations; the bound leaves room for BLAS rounding differences.
E_GOAL_BOUND = 0.04


@pytest.fixture(scope="module")
def trained() -> ExperimentResult:
    config = ExperimentConfig(
        networks=1,
        iterations=ITERATIONS,
        hyper=Hyper("adam", 3e-3, 3e-2),
        eval_every=50,
        checkpoints=(0,),
    )
    return run_experiment(config)


@pytest.fixture(scope="module")
def model_file(trained: ExperimentResult, tmp_path_factory: pytest.TempPathFactory) -> Path:
    params, pb = trained.checkpoints[ITERATIONS]
    refs = trained.refs
    model = Model(
        params=params,
        sizes=refs.robot.sizes,
        timing=refs.timing,
        hyper=trained.config.hyper,
        names=refs.names,
        pb=pb[0],
        y0=refs.sequences[0, 0],
        demos=refs.sequences,
        iterations=ITERATIONS,
    )
    path = tmp_path_factory.mktemp("rnnpb") / "arm.npz"
    save_model(path, model)
    return path


def test_generation_reaches_both_goals(trained: ExperimentResult) -> None:
    final = trained.e_goal[-1, 0]
    assert final.max() < E_GOAL_BOUND
    assert trained.e_goal[0, 0].min() > 0.2  # untrained: far from every goal
    assert trained.success() == {
        "all_actions": 1,
        "mean_over_actions": 1,
        "recognized_all_actions": 1,
    }
    params, pb = trained.checkpoints[ITERATIONS]
    seqs = np.swapaxes(trained.refs.sequences, 0, 1)
    gen = generate(params, trained.refs.robot.sizes, pb, seqs[0], 50)[:, 0]
    goal_a = np.asarray(trained.refs.robot.goals["A"])
    goal_b = np.asarray(trained.refs.robot.goals["B"])
    assert np.linalg.norm(gen[-1, :3] - goal_a, axis=1).max() < 0.05
    assert np.linalg.norm(gen[-1, 3:] - goal_b, axis=1).max() < 0.05


def test_goal_is_learned_before_means(trained: ExperimentResult) -> None:
    """Developmental order with one threshold for both: mean E_goal < 0.03 is reached while
    the mean E_shape is still above 0.03 (measured: iteration 250 against 700)."""
    order = trained.developmental_order(0.03)
    assert (order["goal_first"], order["shape_first"], order["same_evaluation"]) == (1, 0, 0)
    goal_curve = trained.e_goal[:, 0].mean(axis=1)
    shape_curve = trained.e_shape[:, 0].mean(axis=1)
    reached = int(np.argmax(goal_curve < 0.03))
    assert shape_curve[reached] > 0.03


def test_recognition_recovers_training_pbs(trained: ExperimentResult) -> None:
    params, pb = trained.checkpoints[ITERATIONS]
    sizes = trained.refs.robot.sizes
    seqs = np.swapaxes(trained.refs.sequences, 0, 1)
    x, _ = recognize(params, sizes, seqs)
    learned = pb[0]
    nearest = np.argmin(np.linalg.norm(x[0][:, None] - learned[None], axis=-1), axis=1)
    assert nearest.tolist() == list(range(6))
    regen = generate(params, sizes, x, seqs[0], 50)[:, 0]
    assert errors(seqs, regen, trained.refs.timing).e_goal.max() < 0.05


def _run(ap: RnnpbActionPattern, world: JointWorld, goal: str) -> dict[str, float | bool]:
    percepts = dict(world.reset(seed=1, start=goal))
    ap.reset()
    while not ap.finished:
        percepts = dict(world.act_joints(ap.step(percepts).tolist()))
    return percepts


def test_action_pattern_steps_the_virtual_arm(model_file: Path, tmp_path: Path) -> None:
    demo_b = tmp_path / "B1.csv"
    refs = references(1)
    demo_b.write_text("q0,q1\n" + "\n".join(f"{a},{b}" for a, b in refs.sequences[3]) + "\n")
    world = VirtualArmWorld(gain=0.8, sensor_noise=0.005)
    assert isinstance(world, JointWorld)
    from ethobt.rnnpb.model_io import load_model

    learned = load_model(model_file).pb
    reach_a = RnnpbActionPattern(model_file, pb=learned[0].tolist())
    end = _run(reach_a, world, "A")
    assert end["at_goal_A"] and not end["at_goal_B"] and end["goal_A.visible"]
    assert end["arm.t"] == 49
    reach_b = RnnpbActionPattern(model_file, demo=demo_b)
    end = _run(reach_b, world, "B")
    assert end["at_goal_B"] and not end["at_goal_A"]
    assert reach_b.finished
    world.close()


def test_action_pattern_errors(model_file: Path, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="exactly one"):
        RnnpbActionPattern(model_file)
    with pytest.raises(ValueError, match="exactly one"):
        RnnpbActionPattern(model_file, pb=[0.5, 0.5], demo=tmp_path / "x.csv")
    with pytest.raises(ValueError, match="2 values"):
        RnnpbActionPattern(model_file, pb=[0.5, 0.5, 0.5])
    with pytest.raises(ValueError, match="no such model"):
        RnnpbActionPattern(tmp_path / "absent.npz", pb=[0.5, 0.5])
    ap = RnnpbActionPattern(model_file, pb=[0.5, 0.5])
    with pytest.raises(ValueError, match="arm.q1"):
        ap.step({"arm.q0": 0.2})


def test_action_pattern_drives_the_bullet_arm(tmp_path: Path) -> None:
    """An (untrained) three-joint model steps the pybullet arm with lag and sensor noise."""
    from ethobt.rnnpb.network import init_params

    refs = references(1, "arm3")
    model = Model(
        params=init_params(ARM3.sizes, [0]),
        sizes=ARM3.sizes,
        timing=refs.timing,
        hyper=Hyper(),
        names=refs.names,
        pb=np.full((4, 2), 0.5),
        y0=np.asarray(ARM3.init),
        demos=refs.sequences,
    )
    save_model(tmp_path / "arm3.npz", model)
    ap = RnnpbActionPattern(tmp_path / "arm3.npz", pb=[0.3, 0.7])
    world = BulletArm3World(lag=2, sensor_noise=0.01)
    try:
        percepts = world.reset(seed=0, start="B")
        assert percepts["goal_B.visible"] and not percepts["goal_A.visible"]
        assert percepts["arm.q0"] == pytest.approx(ARM3.init[0], abs=0.05)
        targets = ap.step(percepts)
        assert targets.shape == (3,) and np.all((targets > 0) & (targets < 1))
        for _ in range(40):  # 2.4 rad at 3 rad/s: about 24 control steps plus the lag
            percepts = world.act_joints(targets)
        # position control has moved the joints to the (constant) targets despite the lag
        sensed = np.array([percepts[f"true.q{i}"] for i in range(3)])
        assert np.allclose(sensed, targets, atol=0.03)
        assert percepts["arm.t"] == 40
        with pytest.raises(ValueError, match="3 finite"):
            world.act_joints([0.5, 0.5])
        with pytest.raises(ValueError, match="primitive"):
            world.act("MOVE_F")
    finally:
        world.close()
