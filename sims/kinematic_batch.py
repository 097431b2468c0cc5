"""N kinematic arenas stepped together: :class:`~ethobt.sims.kinematic.KinematicWorld` in numpy.

Agent k's arena is bitwise the single world made with agent k's seed and start
(tests/test_batch.py): the arithmetic is the same IEEE operations element by element, the
builtins ``min``/``max`` keep their first-argument rule, ``hypot`` and ``atan2`` are
:mod:`ethobt.sims.kinematic_math`'s (the single world's bits in numpy), and ``np.sin``/``np.cos``
gave ``math``'s bits on 10 million inputs. Noise (``motion_noise``, ``sensor_noise``) comes from one
``numpy.random.default_rng(seed)`` per agent, drawn in the single world's order (motion,
then box, goal and dock when seen), so each agent's stream is its single world's; without
noise no generator is made. See docs/scaling.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from ethobt.base.errors import InvalidInput
from ethobt.dsl.world import TABLE2_PRIMITIVES, UNKNOWN_DISTANCE, PerceptVector, Primitive
from ethobt.engine.batch_expr import wrap_degrees as _wrap
from ethobt.engine.batch_run import BatchWorldKind
from ethobt.sims import arena
from ethobt.sims.kinematic import LAYOUT
from ethobt.sims.kinematic_math import atan2, hypot
from ethobt.sims.params import ArenaParams, resolve

#: the slots that hold flags (booleans in the single world's percept lists)
FLAGS = tuple(LAYOUT.index[n] for n in ("box.seen", "goal.seen", "box_in_goal", "dock.seen",
                                         "docked", "out_of_arena"))  # fmt: skip
_OBJECTS = ("box", "goal", "dock")
_Pose = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
#: ``math.radians`` and ``math.degrees`` are ``x * (pi / 180)`` and ``x * (180 / pi)``
_RADIANS, _DEGREES = math.pi / 180.0, 180.0 / math.pi


def _within(dx: np.ndarray, dy: np.ndarray, r: float) -> np.ndarray:
    """``hypot(dx, dy) <= r`` element by element, as the single world decides it."""
    inside: np.ndarray = hypot(dx, dy) <= r
    return inside


def _first_max(a: np.ndarray | float, b: np.ndarray) -> np.ndarray:
    return np.where(b > a, b, a)  # max(a, b)


def _first_min(a: np.ndarray | float, b: np.ndarray) -> np.ndarray:
    return np.where(b < a, b, a)  # min(a, b)


def _pushed(
    x: np.ndarray, y: np.ndarray, bx: np.ndarray, by: np.ndarray, where: np.ndarray | bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``sims.kinematic.pushed`` per agent (only where ``where``): the positions of the agents
    whose box touches the robot, and where those boxes go."""
    dx, dy = bx - x, by - y
    reach = arena.ROBOT_RADIUS + arena.BOX_HALF
    h = hypot(dx, dy)
    c = np.flatnonzero((h < reach) & (h != 0.0) & where)
    dxc, dyc, dist = dx[c], dy[c], h[c]
    push = reach - dist
    limit = arena.HALF_SIZE - arena.BOX_HALF
    nbx = _first_min(limit, _first_max(-limit, bx[c] + dxc / dist * push))
    nby = _first_min(limit, _first_max(-limit, by[c] + dyc / dist * push))
    return c, nbx, nby


class BatchKinematicWorld:
    """N arenas of Sec. 5.2 with a robot, a box, a goal zone and a dock each."""

    layout = LAYOUT

    def __init__(
        self,
        primitives: Mapping[str, Primitive] = TABLE2_PRIMITIVES,
        params: ArenaParams | None = None,
        **fields: object,
    ):
        p = resolve(ArenaParams, params, fields)
        self.params = p
        self.primitive_names = tuple(primitives)
        self._forward = np.array([primitives[n].forward for n in self.primitive_names], float)
        self._turn = np.array([primitives[n].turn for n in self.primitive_names], float)
        self._moved = np.array(
            [abs(primitives[n].forward) / 40.0 + abs(primitives[n].turn) / 10.0
             for n in self.primitive_names]
        )  # fmt: skip
        self._rngs: list[np.random.Generator] = []
        self._rows: dict[int, PerceptVector] = {}

    def reset(self, seeds: Sequence[int], starts: Sequence[str | None]) -> np.ndarray:
        """Every agent anew: agent k with world seed ``seeds[k]`` at start ``starts[k]``."""
        n = len(seeds)
        self.x, self.y, self.heading = np.zeros(n), np.zeros(n), np.zeros(n)
        self.bx, self.by, self.battery = np.zeros(n), np.zeros(n), np.zeros(n)
        self.steps = np.zeros(n, dtype=np.int64)
        self._memory = {o: (np.zeros(n, bool), np.zeros(n), np.zeros(n)) for o in _OBJECTS}
        self._rngs = []
        self._columns = np.empty((len(LAYOUT), n))
        return self.reset_agents(np.arange(n), seeds, starts)

    def reset_agents(
        self, agents: np.ndarray, seeds: Sequence[int], starts: Sequence[str | None]
    ) -> np.ndarray:
        """Agents ``agents`` anew (the others go on as they are), as :meth:`reset` does."""
        names = [start or arena.DEFAULT_START for start in starts]
        position = {name: i for i, name in enumerate(dict.fromkeys(names))}  # each start once
        for name in position:
            if name not in arena.STARTS:
                known = ", ".join(arena.STARTS)
                raise InvalidInput(f"unknown start configuration '{name}' (known: {known})")
        configs = [arena.STARTS[name] for name in position]
        which = np.array([position[name] for name in names], dtype=np.intp)  # agent's config
        if self.params.motion_noise > 0.0 or self.params.sensor_noise > 0.0:
            if not self._rngs:
                self._rngs = [np.random.default_rng(0) for _ in range(len(self.x))]
            for k, seed in zip(agents.tolist(), seeds, strict=True):
                self._rngs[k] = np.random.default_rng(seed)
        self.x[agents] = np.array([c.robot[0] for c in configs])[which]
        self.y[agents] = np.array([c.robot[1] for c in configs])[which]
        self.heading[agents] = np.array([c.robot[2] for c in configs])[which]
        self.bx[agents] = np.array([c.box[0] for c in configs])[which]
        self.by[agents] = np.array([c.box[1] for c in configs])[which]
        self.battery[agents] = np.array([c.battery for c in configs])[which]
        self.steps[agents] = 0
        for seen_once, _, _ in self._memory.values():
            seen_once[agents] = False
        return self._percepts(np.asarray(agents))

    def act(self, primitives: np.ndarray, acting: np.ndarray) -> np.ndarray:
        """One primitive (an index into ``primitive_names``) for every acting agent."""
        idx = np.flatnonzero(acting)
        prim = primitives[idx]
        forward, turn = self._forward[prim] / 1000.0, self._turn[prim]
        noise = self.params.motion_noise
        if noise > 0.0:
            z = np.array([self._rngs[k].standard_normal(2) for k in idx.tolist()]).reshape(-1, 2)
            forward = forward * (1.0 + noise * z[:, 0])
            turn = turn + np.abs(self._turn[prim]) * noise * z[:, 1]
        pose = self._move(idx, forward, turn)
        self.steps[idx] += 1
        x, y = pose[0], pose[1]
        docked = _within(x - arena.DOCK_CENTRE[0], y - arena.DOCK_CENTRE[1], arena.DOCK_RADIUS)
        p = self.params
        level = _first_max(0.0, self.battery[idx] - p.battery_drain * (0.5 + self._moved[prim]))
        charged = _first_min(1.0, level + p.charge_rate)
        self.battery[idx] = np.where(docked, charged, level)
        return self._percepts(idx, docked, pose)

    def close(self) -> None:
        pass

    def _move(self, idx: np.ndarray, forward: np.ndarray, turn: np.ndarray) -> _Pose:
        """The single world's ``_move`` and ``_push_box``; the push only for agents in contact.
        The moved agents' new (x, y, heading, box x, box y), as stored."""
        heading = self.heading[idx]
        mid = np.multiply(heading + turn / 2.0, _RADIANS)  # np.radians' bits, 1/5 of its time
        x = self.x[idx] + forward * np.cos(mid)
        y = self.y[idx] + forward * np.sin(mid)
        heading = self.heading[idx] = _wrap(heading + turn)
        known, mx, my = self._memory["box"]  # the remembered box follows a push too
        m, mbx, mby = _pushed(x, y, mx[idx], my[idx], known[idx])
        mx[idx[m]], my[idx[m]] = mbx, mby
        bx, by = self.bx[idx], self.by[idx]
        c, nbx, nby = _pushed(x, y, bx, by, True)
        if c.size:
            self.bx[idx[c]], self.by[idx[c]] = nbx, nby
            bx[c], by[c] = nbx, nby
            xc, yc = x[c], y[c]
            dx2, dy2 = nbx - xc, nby - yc  # a box stopped by the wall pushes the robot back
            dist2 = hypot(dx2, dy2)
            reach = arena.ROBOT_RADIUS + arena.BOX_HALF
            back_out = (dist2 > 0.0) & (dist2 < reach)
            safe = np.where(back_out, dist2, 1.0)
            back = reach - dist2
            x[c] = np.where(back_out, xc - dx2 / safe * back, xc)
            y[c] = np.where(back_out, yc - dy2 / safe * back, yc)
        self.x[idx], self.y[idx] = x, y
        return x, y, heading, bx, by

    @staticmethod
    def _relative(
        pose: tuple[np.ndarray, np.ndarray, np.ndarray], px: np.ndarray | float,
        py: np.ndarray | float,
    ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        """:func:`~ethobt.sims.kinematic.relative`: (bearing, distance) of points from poses."""
        x, y, h = pose
        dx, dy = px - x, py - y
        angle = np.multiply(atan2(dy, dx), _DEGREES)  # np.degrees' bits, 1/5 of its time
        return _wrap(angle - h), hypot(dx, dy)

    def _observe(
        self, idx: np.ndarray, pose: tuple[np.ndarray, np.ndarray, np.ndarray], name: str,
        px: np.ndarray | float, py: np.ndarray | float,
    ) -> list[np.ndarray]:  # fmt: skip
        """(seen, bearing, dist) of one object: from the camera, else from memory. A fixed
        object (``px``, ``py`` numbers) is remembered where it is, so its remembered bearing and
        distance are the ones just computed."""
        bearing, dist = self._relative(pose, px, py)
        seen = (np.abs(bearing) <= self.params.half_fov) & (dist <= self.params.camera_range)
        known, mx, my = self._memory[name]
        moves = isinstance(px, np.ndarray)
        if moves:
            mx[idx] = np.where(seen, px, mx[idx])
            my[idx] = np.where(seen, py, my[idx])
        was_known = known[idx]
        known[idx] = was_known | seen
        remembered = was_known & ~seen  # out of view: from memory, if ever seen
        unknown = ~(seen | was_known)
        if moves and remembered.any():
            at = np.flatnonzero(remembered)
            sub = (pose[0][at], pose[1][at], pose[2][at])
            bearing[at], dist[at] = self._relative(sub, mx[idx[at]], my[idx[at]])
        noise = self.params.sensor_noise
        if noise > 0.0:
            who = np.flatnonzero(seen)
            z = np.array([self._rngs[k].standard_normal(2) for k in idx[who].tolist()])
            z = z.reshape(-1, 2)
            bearing[who] += 2.0 * noise * z[:, 0]
            dist[who] *= 1.0 + noise * z[:, 1]
        bearing[unknown], dist[unknown] = 0.0, UNKNOWN_DISTANCE
        return [seen, bearing, dist]

    def _percepts(
        self, idx: np.ndarray, docked: np.ndarray | None = None, pose: _Pose | None = None
    ) -> np.ndarray:
        """The percepts of agents ``idx`` into ``columns[slot, k]`` in :data:`LAYOUT`; those of
        the other agents stay as they were (their world is frozen). ``pose``: the agents'
        (x, y, heading, box x, box y) where the caller holds them, else read."""
        self._rows = {}
        if pose is None:
            pose = self.x[idx], self.y[idx], self.heading[idx], self.bx[idx], self.by[idx]
        x, y, heading, bx, by = pose
        if docked is None:
            docked = _within(x - arena.DOCK_CENTRE[0], y - arena.DOCK_CENTRE[1], arena.DOCK_RADIUS)
        robot = (x, y, heading)
        gx, gy = arena.GOAL_CENTRE
        values = [
            *self._observe(idx, robot, "box", bx, by),
            *self._observe(idx, robot, "goal", gx, gy),
            _within(bx - gx, by - gy, arena.GOAL_RADIUS),
            *self._observe(idx, robot, "dock", *arena.DOCK_CENTRE),
            docked, self.battery[idx], x, y, heading,
            _first_max(np.abs(x), np.abs(y)) > arena.HALF_SIZE,
            x, y, heading, bx, by,
        ]  # fmt: skip
        every = len(idx) == self._columns.shape[1]
        for slot, v in enumerate(values):
            if every:
                self._columns[slot] = v
            else:
                self._columns[slot, idx] = v
        return self._columns

    def row(self, k: int) -> PerceptVector:
        """Agent k's percepts as the single world's list (flags as booleans)."""
        got = self._rows.get(k)
        if got is None:
            values: list[float | bool] = self._columns[:, k].tolist()
            for slot in FLAGS:
                values[slot] = bool(values[slot])
            got = self._rows[k] = PerceptVector(LAYOUT, values)
        return got

    def rows(self) -> list[list[float | bool]]:
        """Every agent's percepts as :meth:`row` lists them, in one conversion."""
        values = self._columns.T.astype(object)
        flags = list(FLAGS)
        values[:, flags] = self._columns[flags].T != 0.0
        out: list[list[float | bool]] = values.tolist()
        return out


def _build(
    primitives: Mapping[str, Primitive], params: ArenaParams | None = None
) -> BatchKinematicWorld:
    return BatchKinematicWorld(primitives, params)


BATCH_KINEMATIC = BatchWorldKind("kinematic", _build)
