"""gymnasium environments of the PBIG task (Sec. 5 of the ASM paper) on either world.

``import ethobt.sims.gym`` registers ``ethobt/PBIG-kinematic-v0`` and ``ethobt/PBIG-bullet-v0``.
Actions are the ten primitives of Table 2 (``Discrete(10)``); the observation is the
Fig. 11 state encoding of ``tasks/pbig_learn.yaml`` (``MultiDiscrete``, the same bins the
learner uses); the continuous percepts are in ``info``. An episode terminates on the goal or
on a terminal percept of the world kind (:attr:`ethobt.dsl.registry.WorldKind.terminals`).
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, SupportsFloat

import gymnasium
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from ethobt.base.errors import InvalidInput
from ethobt.dsl import registry
from ethobt.dsl.loading import load_task
from ethobt.dsl.world import TABLE2_PRIMITIVES, Percepts
from ethobt.engine.patterns import StateEncoder

if TYPE_CHECKING:
    from matplotlib.image import AxesImage

#: Action index -> primitive name, in Table 2's order.
ACTIONS: tuple[str, ...] = tuple(TABLE2_PRIMITIVES)

#: The task file whose ``state_encoders: fig11`` is the observation: the one Fig. 11 encoding
#: (its γ and δ bins are docs/learning.md's), which the learner and the environments share.
FIG11_TASK = Path(__file__).resolve().parents[1] / "tasks" / "pbig_learn.yaml"
#: Primitives per episode before it is truncated (the registered specs' ``max_episode_steps``).
MAX_EPISODE_STEPS = 300


def fig11_encoder(task: str | Path = FIG11_TASK) -> StateEncoder:
    """Fig. 11 of the ASM paper, state = <alpha, beta, gamma, delta>, as ``task`` declares it
    (``state_encoders: fig11``); a feature's index is the number of bin edges its value reaches."""
    path = Path(task)
    if not path.is_file():
        raise InvalidInput(f"no task file {path} to read the Fig. 11 encoding from: pass task=")
    features = load_task(path).task.state_encoders.get("fig11")
    if features is None:
        raise InvalidInput(f"{path} declares no 'state_encoders: fig11'")
    return StateEncoder("fig11", features)


class PBIGEnv(gymnasium.Env[npt.NDArray[np.int64], np.int64]):
    """Push the box into the goal: reward 1 on ``box_in_goal``; overruns end the episode.

    ``start`` names a start of ``ethobt.sims.arena.STARTS``; ``None`` draws ``left`` or ``right``
    from the reset seed. Episodes are truncated after ``max_steps`` primitives. ``task`` is the
    task file whose ``state_encoders: fig11`` is the observation (:func:`fig11_encoder`).

    ``render_mode="rgb_array"``: :meth:`render` returns the arena (walls, goal, dock, box,
    robot with its camera's field of view, the path so far) as an RGB array, drawn from the
    world's true state. ``"human"``: the physics world opens its pybullet window (given a
    display); otherwise the same picture is shown in a matplotlib window after every step
    (where matplotlib has an interactive backend).
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(
        self,
        backend: str = "kinematic",
        start: str | None = None,
        max_steps: int = MAX_EPISODE_STEPS,
        render_mode: str | None = None,
        task: str | Path = FIG11_TASK,
        **world_params: Any,
    ) -> None:
        from ethobt.sims import make_world

        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            known = ", ".join(self.metadata["render_modes"])
            raise InvalidInput(f"unknown render_mode '{render_mode}' (known: {known})")
        self.render_mode = render_mode
        self.start = start
        self.max_steps = max_steps
        #: "human" on the physics world: its own pybullet window shows the scene
        self._gui = render_mode == "human" and backend == "bullet" and _has_display()
        if self._gui:
            world_params = {"gui": True, **world_params}
        self.world = make_world(backend, primitives=TABLE2_PRIMITIVES, **world_params)
        kind = registry.world(backend)
        self.terminals = kind.terminals
        self.scene = (None if kind.scene is None else kind.scene(self.world)) or {}
        self.encoder = fig11_encoder(task)
        self._percepts: Percepts = {}
        self._path: list[tuple[float, float]] = []
        self._window: AxesImage | None = None
        self.action_space = spaces.Discrete(len(ACTIONS))
        self.observation_space = spaces.MultiDiscrete(list(self.encoder.shape))
        self._steps = 0

    def _observe(self, percepts: Percepts) -> tuple[npt.NDArray[np.int64], dict[str, float]]:
        self._percepts = percepts
        self._path.append(
            (float(percepts.get("true.robot.x", 0.0)), float(percepts.get("true.robot.y", 0.0)))
        )
        if self.render_mode == "human":
            self.render()
        info: dict[str, float] = {k: v for k, v in percepts.items() if math.isfinite(float(v))}
        return np.array(self.encoder.indices(percepts), dtype=np.int64), info

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.int64], dict[str, float]]:
        super().reset(seed=seed)
        start = (options or {}).get("start", self.start)
        if start is None:
            start = ("left", "right")[int(self.np_random.integers(2))]
        world_seed = int(self.np_random.integers(2**31))
        self._steps = 0
        self._path = []
        return self._observe(self.world.reset(seed=world_seed, start=start))

    def step(
        self, action: np.int64
    ) -> tuple[npt.NDArray[np.int64], SupportsFloat, bool, bool, dict[str, float]]:
        percepts = self.world.act(ACTIONS[int(action)])
        self._steps += 1
        goal = bool(percepts["box_in_goal"])
        terminated = goal or any(bool(percepts[t.percept]) for t in self.terminals)
        truncated = not terminated and self._steps >= self.max_steps
        obs, info = self._observe(percepts)
        return obs, 1.0 if goal else 0.0, terminated, truncated, info

    def render(self) -> npt.NDArray[np.uint8] | None:
        """The arena as an (H, W, 3) RGB array (``rgb_array``), or shown in a window (``human``)."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() without a render_mode: pass render_mode='rgb_array'")
            return None
        if self._gui:
            return None  # the physics world draws itself in its pybullet window
        frame = self._frame()
        if self.render_mode == "human":
            self._show(frame)
            return None
        return frame

    def _frame(self) -> npt.NDArray[np.uint8]:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        from ethobt.views.scene_draw import draw_arena

        fig = Figure(figsize=(4, 4), dpi=80)
        canvas = FigureCanvasAgg(fig)
        ax = fig.add_axes((0.02, 0.02, 0.96, 0.96))
        ax.set_axis_off()
        if len(self._path) > 1:
            xs, ys = zip(*self._path, strict=True)
            ax.plot(xs, ys, "-", color="#4c6ef5", lw=1.5)
        state = {k.removeprefix("true."): v for k, v in self._percepts.items()}
        draw_arena(ax, self.scene, state)
        canvas.draw()  # type: ignore[no-untyped-call]
        rgba = np.asarray(canvas.buffer_rgba())  # type: ignore[no-untyped-call]
        return rgba[..., :3].copy()

    def _show(self, frame: npt.NDArray[np.uint8]) -> None:
        import matplotlib.pyplot as plt

        if self._window is None:
            plt.ion()
            _, ax = plt.subplots(figsize=(4, 4))
            ax.set_axis_off()
            self._window = ax.imshow(frame)
        else:
            self._window.set_data(frame)
        plt.pause(1.0 / self.metadata["render_fps"])

    def close(self) -> None:
        if self._window is not None:
            import matplotlib.pyplot as plt

            plt.close(self._window.get_figure(root=True))
            self._window = None
        self.world.close()


def _has_display() -> bool:
    """Whether a window can open (on Linux: DISPLAY or WAYLAND_DISPLAY is set)."""
    return not sys.platform.startswith("linux") or bool(
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    )


for _backend in ("kinematic", "bullet"):
    _id = f"ethobt/PBIG-{_backend}-v0"
    if _id not in gymnasium.registry:
        gymnasium.register(
            id=_id,
            entry_point="ethobt.sims.gym:PBIGEnv",
            vector_entry_point=(
                "ethobt.sims.gym_vector:PBIGVectorEnv" if _backend == "kinematic" else None
            ),
            kwargs={"backend": _backend},
            max_episode_steps=MAX_EPISODE_STEPS,
        )
