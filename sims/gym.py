"""gymnasium environments of the PBIG task (Sec. 5 of the ASM paper) on either world.

``import ethobt.sims.gym`` registers ``ethobt/PBIG-kinematic-v0`` and ``ethobt/PBIG-bullet-v0``.
Actions are the ten primitives of Table 2 (``Discrete(10)``); the observation is the
Fig. 11 state encoding (``MultiDiscrete``); the continuous percepts are in ``info``.
"""

from __future__ import annotations

import math
import os
import sys
from typing import Any, SupportsFloat

import gymnasium
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from ethobt.dsl.world import TABLE2_PRIMITIVES, Percepts
from ethobt.sims import arena

#: Action index -> primitive name, in Table 2's order.
ACTIONS: tuple[str, ...] = tuple(TABLE2_PRIMITIVES)

#: Number of bins of each Fig. 11 feature (alpha, beta, gamma, delta).
FIG11_SHAPE = (3, 4, 5, 3)
ALIGN_THRESHOLD = 10.0  # deg: alpha's "threshold", the same as beta's first bin
BEARING_CENTRE = 5.0  # deg: gamma's "box straight ahead"
CLOSE, NEAR = 0.3, 0.6  # m: delta's bin edges (0.3 = the tasks' "box close")
#: Primitives per episode before it is truncated (the registered specs' ``max_episode_steps``).
MAX_EPISODE_STEPS = 300


def fig11_state(percepts: Percepts) -> tuple[int, int, int, int]:
    """Fig. 11 of the ASM paper: state = <alpha, beta, gamma, delta>.

    With d = box.bearing - goal.bearing (wrapped into [-180, 180)):
    alpha = 0 if |d| < 10 deg, 1 if the box is left of the goal (d > 0), else 2;
    beta = 0, 1, 2 for |d| < 10, 70, 120 deg and 3 beyond (the paper stops at 120);
    gamma, the box's bearing b: 0 for |b| <= 5, 1 for 5 < b <= 30, 2 for -30 <= b < -5,
    3 for b > 30 and 4 for b < -30 (the camera's half field of view is 30 deg);
    delta, which the paper also calls "according to the angle of a box", is taken as
    the box distance: 0 up to 0.3 m, 1 up to 0.6 m, 2 beyond (or never seen).
    """
    b = float(percepts["box.bearing"])
    d = (b - float(percepts["goal.bearing"]) + 180.0) % 360.0 - 180.0
    alpha = 0 if abs(d) < ALIGN_THRESHOLD else 1 if d > 0 else 2
    beta = sum(1 for edge in (ALIGN_THRESHOLD, 70.0, 120.0) if abs(d) >= edge)
    if abs(b) <= BEARING_CENTRE:
        gamma = 0
    elif abs(b) <= arena.CAMERA_HALF_FOV:
        gamma = 1 if b > 0 else 2
    else:
        gamma = 3 if b > 0 else 4
    dist = float(percepts["box.dist"])
    delta = 0 if dist <= CLOSE else 1 if dist <= NEAR else 2
    return alpha, beta, gamma, delta


class PBIGEnv(gymnasium.Env[npt.NDArray[np.int64], np.int64]):
    """Push the box into the goal: reward 1 on ``box_in_goal``; overruns end the episode.

    ``start`` names a start of ``ethobt.sims.arena.STARTS``; ``None`` draws ``left`` or ``right``
    from the reset seed. Episodes are truncated after ``max_steps`` primitives.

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
        **world_params: Any,
    ) -> None:
        from ethobt.sims import make_world
        from ethobt.sims.scene import describe

        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            known = ", ".join(self.metadata["render_modes"])
            raise ValueError(f"unknown render_mode '{render_mode}' (known: {known})")
        self.render_mode = render_mode
        self.start = start
        self.max_steps = max_steps
        #: "human" on the physics world: its own pybullet window shows the scene
        self._gui = render_mode == "human" and backend == "bullet" and _has_display()
        if self._gui:
            world_params = {"gui": True, **world_params}
        self.world = make_world(backend, primitives=TABLE2_PRIMITIVES, **world_params)
        self.scene = describe(self.world) or {}
        self._percepts: Percepts = {}
        self._path: list[tuple[float, float]] = []
        self._window: Any = None
        self.action_space = spaces.Discrete(len(ACTIONS))
        self.observation_space = spaces.MultiDiscrete(list(FIG11_SHAPE))
        self._steps = 0

    def _observe(self, percepts: Percepts) -> tuple[npt.NDArray[np.int64], dict[str, Any]]:
        self._percepts = percepts
        self._path.append(
            (float(percepts.get("true.robot.x", 0.0)), float(percepts.get("true.robot.y", 0.0)))
        )
        if self.render_mode == "human":
            self.render()
        info: dict[str, Any] = {k: v for k, v in percepts.items() if math.isfinite(float(v))}
        return np.array(fig11_state(percepts), dtype=np.int64), info

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.int64], dict[str, Any]]:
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
    ) -> tuple[npt.NDArray[np.int64], SupportsFloat, bool, bool, dict[str, Any]]:
        percepts = self.world.act(ACTIONS[int(action)])
        self._steps += 1
        goal = bool(percepts["box_in_goal"])
        terminated = goal or bool(percepts["out_of_arena"])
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

            plt.close(self._window.figure)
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
            kwargs={"backend": _backend},
            max_episode_steps=MAX_EPISODE_STEPS,
        )
