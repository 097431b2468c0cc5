"""A gymnasium ``VectorEnv`` of the PBIG task on N kinematic arenas stepped together.

``PBIGVectorEnv(num_envs)`` is :class:`ethobt.sims.gym.PBIGEnv` N times over one
:class:`~ethobt.sims.kinematic_batch.BatchKinematicWorld`: sub-environment i behaves as a
``PBIGEnv`` reset with seed ``seed + i`` (its own ``np_random`` draws the start and the world
seed, as the single env's does), the observation is the Fig. 11 encoding of every arena
(``MultiDiscrete``, batched), the reward 1.0 on ``box_in_goal``, and an ended episode resets on
the next step (gymnasium's ``NEXT_STEP`` autoreset, as ``SyncVectorEnv``). The infos are the
single envs' merged as ``SyncVectorEnv`` merges them. ``gymnasium.make_vec`` of the kinematic
PBIG id with ``vectorization_mode="vector_entry_point"`` builds one.
tests/test_gym_vector.py checks it step by step against ``SyncVectorEnv`` of ``PBIGEnv``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ethobt.base.errors import InvalidInput
from ethobt.dsl import registry
from ethobt.dsl.world import TABLE2_PRIMITIVES
from ethobt.engine.batch_expr import BatchExpression
from ethobt.sims.gym import ACTIONS, FIG11_TASK, MAX_EPISODE_STEPS, fig11_encoder
from ethobt.sims.kinematic_batch import BatchKinematicWorld

Obs = npt.NDArray[np.int64]


class PBIGVectorEnv(VectorEnv[Obs, npt.NDArray[np.int64], npt.NDArray[Any]]):
    """N PBIG episodes on the batched kinematic world; see the module docstring."""

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int,
        backend: str = "kinematic",
        start: str | None = None,
        max_steps: int = MAX_EPISODE_STEPS,
        task: str | Path = FIG11_TASK,
        max_episode_steps: int | None = None,
        **world_params: Any,
    ) -> None:
        """``max_episode_steps`` (what ``gymnasium.make_vec`` passes from the registered spec)
        overrides ``max_steps``."""
        if backend != "kinematic":
            raise InvalidInput(f"PBIGVectorEnv steps the kinematic world only, not '{backend}'")
        if num_envs < 1:
            raise InvalidInput(f"num_envs must be at least 1, got {num_envs}")
        self.num_envs = num_envs
        self.start = start
        self.max_steps = max_steps if max_episode_steps is None else max_episode_steps
        self.world = BatchKinematicWorld(TABLE2_PRIMITIVES, **world_params)
        self.terminals = [
            self.world.layout.index[t.percept] for t in registry.world(backend).terminals
        ]
        self._goal = self.world.layout.index["box_in_goal"]
        encoder = fig11_encoder(task)
        self._features = [
            (BatchExpression(expr, self.world.layout), np.array(bins, dtype=float)[:, None])
            for expr, bins in encoder._features
        ]
        self.single_action_space = spaces.Discrete(len(ACTIONS))
        self.single_observation_space = spaces.MultiDiscrete(list(encoder.shape))
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self._actions = np.array([self.world.primitive_names.index(a) for a in ACTIONS])
        self._randoms = [seeding.np_random()[0] for _ in range(num_envs)]
        self._steps = np.zeros(num_envs, dtype=np.int64)
        self._ended = np.zeros(num_envs, dtype=bool)
        self._columns = np.zeros((len(self.world.layout), num_envs))
        self._started = False

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Obs, dict[str, Any]]:
        super().reset(seed=seed if isinstance(seed, int) else None)
        seeds: list[int | None] = (
            [seed + i for i in range(self.num_envs)]
            if isinstance(seed, int)
            else list(seed or [None] * self.num_envs)
        )
        if len(seeds) != self.num_envs:
            raise InvalidInput(f"{len(seeds)} seeds for {self.num_envs} environments")
        for i, s in enumerate(seeds):
            if s is not None:
                self._randoms[i] = seeding.np_random(s)[0]
        start = (options or {}).get("start", self.start)
        everyone = np.arange(self.num_envs)
        if not self._started:
            self.world.reset([0] * self.num_envs, ["left"] * self.num_envs)
            self._started = True
        self._columns = self._reset(everyone, start)
        self._ended[:] = False
        return self._observe(), self._infos(everyone)

    def _reset(self, envs: np.ndarray, start: str | None) -> np.ndarray:
        """Envs ``envs`` anew, each drawing its start and world seed as ``PBIGEnv.reset``."""
        starts, seeds = [], []
        for i in envs.tolist():
            rng = self._randoms[i]
            starts.append(("left", "right")[int(rng.integers(2))] if start is None else start)
            seeds.append(int(rng.integers(2**31)))
        self._steps[envs] = 0
        return self.world.reset_agents(envs, seeds, starts)

    def step(
        self, actions: npt.NDArray[np.int64]
    ) -> tuple[
        Obs, npt.NDArray[np.float64], npt.NDArray[np.bool_], npt.NDArray[np.bool_], dict[str, Any]
    ]:
        acts = np.asarray(actions, dtype=np.int64).reshape(self.num_envs)
        resetting = self._ended.copy()
        stepping = ~resetting
        self._columns = self.world.act(self._actions[acts], stepping)
        self._steps[stepping] += 1
        if resetting.any():
            self._columns = self._reset(np.flatnonzero(resetting), self.start)
        goal = self._columns[self._goal] != 0.0
        terminated = goal.copy()
        for slot in self.terminals:
            terminated |= self._columns[slot] != 0.0
        terminated &= stepping
        truncated = stepping & ~terminated & (self._steps >= self.max_steps)
        reward = np.where(stepping & goal, 1.0, 0.0)
        self._ended = terminated | truncated
        return self._observe(), reward, terminated, truncated, self._infos(np.arange(self.num_envs))

    def _observe(self) -> Obs:
        """The Fig. 11 bins of every env: the number of edges each feature reaches."""
        rows = self.world.row
        out = np.empty((self.num_envs, len(self._features)), dtype=np.int64)
        for j, (feature, edges) in enumerate(self._features):
            out[:, j] = (feature(self._columns, rows) >= edges).sum(axis=0)
        return out

    def _infos(self, envs: np.ndarray) -> dict[str, Any]:
        """Each env's finite percepts, merged as ``SyncVectorEnv`` merges its envs' infos."""
        infos: dict[str, Any] = {}
        for i in envs.tolist():
            info = {k: v for k, v in self.world.row(i).items() if math.isfinite(float(v))}
            infos = self._add_info(infos, info, i)
        return infos
