"""The gymnasium VectorEnv of PBIG: step by step what gymnasium's SyncVectorEnv of PBIGEnv gives."""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import SyncVectorEnv

from ethobt.sims.gym import PBIGEnv
from ethobt.sims.gym_vector import PBIGVectorEnv


def _pair(n: int, **kw: object) -> tuple[PBIGVectorEnv, SyncVectorEnv]:
    return PBIGVectorEnv(n, **kw), SyncVectorEnv([lambda: PBIGEnv(**kw) for _ in range(n)])


def test_the_vector_env_steps_as_gymnasiums_sync_vector_env_of_single_envs() -> None:
    ours, sync = _pair(5, max_steps=25, motion_noise=0.05, sensor_noise=0.02)
    assert ours.observation_space == sync.observation_space
    assert ours.action_space == sync.action_space
    assert ours.metadata["autoreset_mode"] == sync.metadata["autoreset_mode"]
    a, b = ours.reset(seed=7), sync.reset(seed=7)
    assert data_equivalence(a, b, exact=True)
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(80):
        actions = rng.integers(0, 10, size=5)
        got, want = ours.step(actions), sync.step(actions)
        assert data_equivalence(got, want, exact=True)
        assert ours.observation_space.contains(got[0])
        ends += int(got[2].sum() + got[3].sum())
    assert ends >= 5  # episodes ended and were reset on the next step
    ours.close()
    sync.close()


def test_a_reset_without_a_seed_goes_on_with_each_envs_own_generator() -> None:
    ours, sync = _pair(3, start="right")
    ours.reset(seed=[1, 2, 3])
    sync.reset(seed=[1, 2, 3])
    assert data_equivalence(ours.reset(), sync.reset(), exact=True)


def test_make_vec_builds_the_batched_env() -> None:
    env = gymnasium.make_vec(
        "ethobt/PBIG-kinematic-v0", num_envs=4, vectorization_mode="vector_entry_point"
    )
    obs, _ = env.reset(seed=0)
    assert obs.shape == (4, 4) and isinstance(env.unwrapped, PBIGVectorEnv)
    env.close()
