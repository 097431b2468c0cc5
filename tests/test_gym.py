"""The gymnasium PBIG environments: spaces, Fig. 11 encoding, reward, termination, seeding."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ethobt.sims.gym
from ethobt.dsl.loading import load_task
from ethobt.engine.interpreter import Interpreter
from ethobt.engine.observers import EachTick
from ethobt.sims import make_world
from ethobt.sims.gym import ACTIONS, fig11_encoder
from tests.conftest import TASKS

BACKENDS = ["kinematic", "bullet"]


def percepts(box_bearing: float, goal_bearing: float, box_dist: float) -> dict[str, float]:
    return {"box.bearing": box_bearing, "goal.bearing": goal_bearing, "box.dist": box_dist}


def test_fig11_state_bins() -> None:
    """The bins of ``tasks/pbig_learn.yaml`` (gamma: [-100, -80, -30, -10, -3, 3, 10, 30, 80,
    100], delta: [0.3, 0.5, 0.8]): the environments observe the same Fig. 11 state the learner
    does."""
    fig11 = fig11_encoder().indices
    assert fig11(percepts(0.0, 3.0, 0.2)) == (0, 0, 5, 0)  # lined up, box close ahead
    assert fig11(percepts(20.0, -30.0, 0.5)) == (1, 1, 7, 2)  # box 50 deg left of goal
    assert fig11(percepts(-25.0, 70.0, 0.8)) == (2, 2, 3, 3)  # box 95 deg right
    assert fig11(percepts(80.0, -60.0, 0.3)) == (1, 3, 9, 1)  # 140 deg apart
    assert fig11(percepts(-40.0, 0.0, 10.0)) == (2, 1, 2, 3)  # never-seen distance
    assert fig11(percepts(90.0, 90.0, 0.2))[2] == 9  # box beside the robot: circling it
    assert fig11(percepts(-120.0, -120.0, 0.2))[2] == 0  # box behind on the right
    # the difference is wrapped: 170 and -170 deg are 20 deg apart
    assert fig11(percepts(170.0, -170.0, 0.5))[:2] == (2, 1)


def test_the_env_and_the_task_file_share_one_fig11_encoding() -> None:
    env = ethobt.sims.gym.PBIGEnv("kinematic", start="right")
    try:
        loaded = load_task(TASKS / "pbig_learn.yaml")
        task_fig11 = Interpreter(loaded.task, loaded.path.parent).encoders["fig11"]
        assert env.observation_space == gymnasium.spaces.MultiDiscrete(list(task_fig11.shape))
        obs, info = env.reset(seed=0)
        for action in (4, 4, 0, 0, 1):
            assert tuple(obs.tolist()) == task_fig11.indices(info)
            obs, _, _, _, info = env.step(np.int64(action))
    finally:
        env.close()


@pytest.mark.parametrize("backend", BACKENDS)
def test_env_passes_the_gymnasium_checker(backend: str) -> None:
    env = gymnasium.make(f"ethobt/PBIG-{backend}-v0")
    try:
        assert env.action_space == gymnasium.spaces.Discrete(10)
        assert env.observation_space == gymnasium.spaces.MultiDiscrete([3, 4, 11, 4])
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # the checker's warnings count as failures
            check_env(env.unwrapped)
    finally:
        env.close()


@pytest.mark.parametrize("backend", BACKENDS)
def test_seeded_resets_are_reproducible(backend: str) -> None:
    env = ethobt.sims.gym.PBIGEnv(backend)
    try:

        def rollout(seed: int) -> list[object]:
            obs, info = env.reset(seed=seed)
            out: list[object] = [obs.tolist(), info["true.robot.x"]]
            for action in (4, 4, 2, 0, 7, 3):
                obs, reward, terminated, truncated, info = env.step(np.int64(action))
                out += [obs.tolist(), reward, info["true.robot.x"], info["box.bearing"]]
            return out

        assert rollout(7) == rollout(7)
        starts = {round(env.reset(seed=s)[1]["true.robot.x"], 2) for s in range(8)}
        assert starts == {0.1, -0.1}  # the seed draws the left or the right start
    finally:
        env.close()


def test_overrun_terminates_without_reward_and_time_limit_truncates() -> None:
    env = ethobt.sims.gym.PBIGEnv("kinematic", start="left", max_steps=5)
    env.reset(seed=0)
    back = np.int64(ACTIONS.index("BACK"))
    results = [env.step(back) for _ in range(5)]
    assert [r[3] for r in results] == [False] * 4 + [True]  # truncated at the limit
    env = ethobt.sims.gym.PBIGEnv("kinematic", start="left", max_steps=50)
    env.reset(seed=0)
    for _ in range(7):
        obs, reward, terminated, truncated, info = env.step(back)
    assert info["out_of_arena"] and terminated and not truncated and reward == 0.0


@pytest.mark.parametrize("backend", BACKENDS)
def test_reward_one_when_the_box_reaches_the_goal(backend: str) -> None:
    """Replay the hand-coded PBIG run's primitives through the env."""
    loaded = load_task(TASKS / "pbig.yaml")
    actions: list[str] = []
    world = make_world(backend, primitives=loaded.task.primitive_table(), start="right")
    result = Interpreter(loaded.task, loaded.path.parent).run(
        world, start="right", observers=[EachTick(lambda r: actions.append(str(r.action)))]
    )
    world.close()
    assert result.success
    env = ethobt.sims.gym.PBIGEnv(backend, start="right")
    env.reset(seed=0)
    rewards = []
    for name in actions:
        obs, reward, terminated, truncated, info = env.step(np.int64(ACTIONS.index(name)))
        rewards.append(reward)
    env.close()
    assert rewards == [0.0] * (len(actions) - 1) + [1.0]
    assert terminated and info["box_in_goal"]


@pytest.mark.parametrize("backend", BACKENDS)
def test_rgb_array_render_draws_the_arena_and_moves_with_the_robot(backend: str) -> None:
    env = gymnasium.make(f"ethobt/PBIG-{backend}-v0", render_mode="rgb_array")
    try:
        assert env.spec is not None
        assert env.spec.max_episode_steps == ethobt.sims.gym.MAX_EPISODE_STEPS
        env.reset(seed=0)
        first = env.render()
        assert isinstance(first, np.ndarray) and first.shape == (320, 320, 3)
        assert first.dtype == np.uint8 and len(np.unique(first.reshape(-1, 3), axis=0)) > 5
        for _ in range(5):
            env.step(np.int64(ACTIONS.index("MOVE_F")))
        assert not np.array_equal(env.render(), first)
    finally:
        env.close()


def test_render_modes_are_declared_and_unknown_ones_rejected() -> None:
    assert ethobt.sims.gym.PBIGEnv.metadata["render_modes"] == ["rgb_array", "human"]
    with pytest.raises(ValueError, match="unknown render_mode"):
        ethobt.sims.gym.PBIGEnv("kinematic", render_mode="ansi")


def test_human_render_on_the_kinematic_world_shows_frames(monkeypatch: pytest.MonkeyPatch) -> None:
    import matplotlib.pyplot as plt

    shown: list[int] = []
    monkeypatch.setattr(plt, "pause", lambda interval: shown.append(1))
    env = ethobt.sims.gym.PBIGEnv("kinematic", render_mode="human")
    env.reset(seed=0)
    env.step(np.int64(0))
    assert env.render() is None and len(shown) == 3  # reset, step, render
    env.close()
