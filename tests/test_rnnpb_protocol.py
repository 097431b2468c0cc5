"""The paper protocol (teacher forcing, NAO-like arm3, eq. 11), sharded experiments that give
the same numbers in any layout and resume bitwise, and the one-threshold developmental order."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ethobt.rnnpb.experiment import ExperimentConfig, ShardSpec, run_experiment, train_shard
from ethobt.rnnpb.metrics import developmental_order, order_sensitivity, wilson_interval
from ethobt.rnnpb.network import init_params, init_pb_internal, loss_and_gradients
from ethobt.rnnpb.plant import NaoLike, Plant, demonstrate
from ethobt.rnnpb.protocol import demonstrations, generate_on_arm
from ethobt.rnnpb.references import ARM3, references
from ethobt.rnnpb.training import Hyper, generate, refine_pb

SMALL = dict(iterations=40, eval_every=10, checkpoints=(0, 20), recognize_iterations=20)


def test_the_arm_answers_a_target_lag_steps_late_at_the_servo_gain() -> None:
    plant = Plant(NaoLike(lag=2, gain=0.5, noise=0.0), np.zeros((1, 1)), [np.random.default_rng(0)])
    seen = []
    for _ in range(4):
        plant.step(np.ones((1, 1)))
        seen.append(float(plant.q[0, 0]))
    assert seen == [0.0, 0.0, 0.5, 0.75]


def test_arm3_demonstrations_carry_the_chosen_noise_and_lag() -> None:
    refs = references(robot="arm3")
    nao = NaoLike()
    demos = demonstrations(refs, "paper", nao, seed=0)
    assert demos.shape == refs.sequences.shape
    waits = demos[:, :10] - refs.sequences[:, :10]  # at rest: sensor noise alone
    assert waits.std() == pytest.approx(nao.noise, rel=0.3)
    lagged = np.abs(demos[:, 10:40] - refs.sequences[:, 10:40]).mean()
    exact = demonstrate(refs.sequences, NaoLike(lag=0, gain=1.0, noise=0.0), 0)
    assert np.allclose(exact, refs.sequences) and lagged > 3 * nao.noise
    assert demonstrations(refs, "ours", nao, 0) is refs.sequences
    assert demonstrations(references(1), "paper", nao, 0) is not None


def test_eq11_with_an_ideal_arm_is_closed_loop_generation() -> None:
    sizes = ARM3.sizes
    params = init_params(sizes, [3, 4])
    pb = np.random.default_rng(0).random((2, 4, 2)).astype(np.float32)
    y0 = np.asarray(ARM3.init, dtype=np.float32)
    ideal = NaoLike(lag=0, gain=1.0, noise=0.0)
    on_arm = generate_on_arm(params, sizes, pb, y0, 20, ideal, [3, 4])
    assert np.allclose(on_arm, generate(params, sizes, pb, y0, 20), atol=1e-6)
    noisy = generate_on_arm(params, sizes, pb, y0, 20, NaoLike(), [3, 4])
    assert not np.allclose(noisy, on_arm, atol=1e-3)


def test_the_paper_protocol_trains_teacher_forced() -> None:
    assert ExperimentConfig(protocol="paper").hyper.teacher_forcing
    assert not ExperimentConfig().hyper.teacher_forcing
    with pytest.raises(ValueError, match="protocol"):
        ExperimentConfig(protocol="nature")


@pytest.mark.parametrize("robot,protocol", [("arm2", "ours"), ("arm3", "paper")])
def test_shard_layout_and_backend_do_not_change_a_number(
    robot: str, protocol: str, tmp_path: Path
) -> None:
    one = ExperimentConfig(robot=robot, networks=4, protocol=protocol, **SMALL)  # type: ignore[arg-type]
    whole = run_experiment(one)
    split = run_experiment(
        ExperimentConfig(robot=robot, networks=4, protocol=protocol, shard_size=2, **SMALL),  # type: ignore[arg-type]
        backend="local",
        jobs=2,
        store=tmp_path,
    )
    for name in ("e_goal", "e_shape"):
        assert np.array_equal(getattr(whole, name), getattr(split, name))
    assert np.array_equal(whole.imitation.e_goal, split.imitation.e_goal)
    assert np.array_equal(whole.checkpoints[20][1], split.checkpoints[20][1])
    assert whole.summary()["success"] == split.summary()["success"]


def test_an_interrupted_shard_resumes_bitwise(tmp_path: Path) -> None:
    config = ExperimentConfig(networks=2, hyper=Hyper.default("adam"), save_every=15, **SMALL)  # type: ignore[arg-type]
    spec = ShardSpec(config, 0, 2, str(tmp_path))
    untouched = train_shard(ShardSpec(config, 0, 2))

    def killed(it: int) -> None:
        if it == 25:
            raise KeyboardInterrupt  # stopped after the state saved at iteration 15

    with pytest.raises(KeyboardInterrupt):
        train_shard(spec, killed)
    assert len(list(tmp_path.glob("*.state.npz"))) == 1
    resumed = train_shard(spec)
    assert np.array_equal(resumed.iterations, untouched.iterations)
    assert np.array_equal(resumed.e_goal, untouched.e_goal)
    assert np.array_equal(resumed.imitation.pb, untouched.imitation.pb)
    for it in (0, 20, 40):
        for a, b in zip(resumed.checkpoints[it][0].arrays(), untouched.checkpoints[it][0].arrays(),
                        strict=True):
            assert np.array_equal(a, b)


def test_one_threshold_decides_goal_or_means_first() -> None:
    its = np.array([0, 10, 20, 30])
    # network 0: goal below 0.05 at 10, shape at 30; network 1: shape first; network 2: neither
    goal = np.array([[0.9, 0.9, 0.9], [0.04, 0.9, 0.9], [0.03, 0.02, 0.9], [0.01, 0.01, 0.9]])
    shape = np.array([[0.9, 0.9, 0.9], [0.9, 0.01, 0.9], [0.9, 0.01, 0.9], [0.04, 0.01, 0.9]])
    e_goal, e_shape = goal[:, :, None], shape[:, :, None]
    order = developmental_order(e_goal, e_shape, its, 0.05)
    assert (order["goal_first"], order["shape_first"], order["reaching_both"]) == (1, 1, 2)
    assert order["goal_first_share"] == pytest.approx(1 / 3)
    loose = order_sensitivity(e_goal, e_shape, its, (0.05, 0.95))
    assert [row["same_evaluation"] for row in loose] == [0, 3]


def test_success_intervals_are_wilson_intervals() -> None:
    low, high = wilson_interval(36, 100)
    assert (round(low, 3), round(high, 3)) == (0.273, 0.458)
    assert wilson_interval(0, 32)[0] == 0.0 and wilson_interval(32, 32)[1] == 1.0


def test_recognition_from_a_given_pb_lowers_the_generation_error() -> None:
    sizes = ARM3.sizes
    params = init_params(sizes, [5, 6])
    refs = np.swapaxes(references(robot="arm3").sequences, 0, 1).astype(np.float32)
    u0 = init_pb_internal(4, 2, [5, 6])
    before = loss_and_gradients(params, sizes, u0, refs)[1].loss
    u = refine_pb(params, sizes, refs, u0.copy(), 30)
    after = loss_and_gradients(params, sizes, u, refs)[1].loss
    assert np.all(after < before)
