"""N kinematic arenas stepped together: :class:`~ethobt.sims.kinematic.KinematicWorld` in numpy.

Agent k's arena is bitwise the single world made with agent k's seed and start
(tests/test_batch.py): the arithmetic is the same IEEE operations element by element, the
builtins ``min``/``max`` keep their first-argument rule, and the functions numpy may round
differently from ``math`` (``atan2``, ``hypot``, ``sin``, ``cos``) are ``math``'s own,
called per element. Noise (``motion_noise``, ``sensor_noise``) comes from one
``numpy.random.default_rng(seed)`` per agent, drawn in the single world's order (motion,
then box, goal and dock when seen), so each agent's stream is its single world's; without
noise no generator is made. See docs/scaling.md.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from ethobt.base.errors import InvalidInput
from ethobt.dsl.world import TABLE2_PRIMITIVES, UNKNOWN_DISTANCE, PerceptVector, Primitive
from ethobt.engine.batch_run import BatchWorldKind
from ethobt.sims import arena
from ethobt.sims.kinematic import LAYOUT
from ethobt.sims.params import ArenaParams, resolve

#: the slots that hold flags (booleans in the single world's percept lists)
FLAGS = tuple(LAYOUT.index[n] for n in ("box.seen", "goal.seen", "box_in_goal", "dock.seen",
                                         "docked", "out_of_arena"))  # fmt: skip
_OBJECTS = ("box", "goal", "dock")


def _each(fn: Callable[..., float], *args: np.ndarray) -> np.ndarray:
    """``fn`` (a ``math`` function) element by element."""
    return np.array(list(map(fn, *(a.tolist() for a in args))), dtype=float)


def _wrap(angle: np.ndarray) -> np.ndarray:
    """:func:`~ethobt.dsl.world.wrap_degrees` element by element (``fmod`` is exact)."""
    a = np.fmod(angle + 180.0, 360.0)
    out: np.ndarray = np.where(a <= 0.0, a + 360.0, a) - 180.0
    return out


def _first_max(a: np.ndarray | float, b: np.ndarray) -> np.ndarray:
    return np.where(b > a, b, a)  # max(a, b)


def _first_min(a: np.ndarray | float, b: np.ndarray) -> np.ndarray:
    return np.where(b < a, b, a)  # min(a, b)


def _pushed(
    x: np.ndarray, y: np.ndarray, bx: np.ndarray, by: np.ndarray, where: np.ndarray | bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``sims.kinematic.pushed`` per agent (where ``where``): (touching, new x, new y)."""
    dx, dy = bx - x, by - y
    dist = _each(math.hypot, dx, dy)
    reach = arena.ROBOT_RADIUS + arena.BOX_HALF
    contact = (dist < reach) & (dist != 0.0) & where
    safe = np.where(contact, dist, 1.0)
    push = reach - dist
    limit = arena.HALF_SIZE - arena.BOX_HALF
    nbx = _first_min(limit, _first_max(-limit, bx + dx / safe * push))
    nby = _first_min(limit, _first_max(-limit, by + dy / safe * push))
    return contact, np.where(contact, nbx, bx), np.where(contact, nby, by)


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
        configs = []
        for start in starts:
            name = start or arena.DEFAULT_START
            if name not in arena.STARTS:
                known = ", ".join(arena.STARTS)
                raise InvalidInput(f"unknown start configuration '{name}' (known: {known})")
            configs.append(arena.STARTS[name])
        if self.params.motion_noise > 0.0 or self.params.sensor_noise > 0.0:
            if not self._rngs:
                self._rngs = [np.random.default_rng(0) for _ in range(len(self.x))]
            for k, seed in zip(agents.tolist(), seeds, strict=True):
                self._rngs[k] = np.random.default_rng(seed)
        self.x[agents] = [c.robot[0] for c in configs]
        self.y[agents] = [c.robot[1] for c in configs]
        self.heading[agents] = [c.robot[2] for c in configs]
        self.bx[agents] = [c.box[0] for c in configs]
        self.by[agents] = [c.box[1] for c in configs]
        self.battery[agents] = [c.battery for c in configs]
        self.steps[agents] = 0
        for seen_once, _, _ in self._memory.values():
            seen_once[agents] = False
        chosen = np.zeros(len(self.x), dtype=bool)
        chosen[agents] = True
        return self._percepts(chosen)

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
        self._move(idx, forward, turn)
        self.steps[idx] += 1
        x, y = self.x[idx], self.y[idx]
        docked = _each(math.hypot, x - arena.DOCK_CENTRE[0], y - arena.DOCK_CENTRE[1])
        p = self.params
        level = _first_max(0.0, self.battery[idx] - p.battery_drain * (0.5 + self._moved[prim]))
        charged = _first_min(1.0, level + p.charge_rate)
        self.battery[idx] = np.where(docked <= arena.DOCK_RADIUS, charged, level)
        return self._percepts(acting)

    def close(self) -> None:
        pass

    def _move(self, idx: np.ndarray, forward: np.ndarray, turn: np.ndarray) -> None:
        x, y, heading = self.x[idx], self.y[idx], self.heading[idx]
        mid = np.radians(heading + turn / 2.0)  # x * (pi / 180), as math.radians
        x = x + forward * _each(math.cos, mid)
        y = y + forward * _each(math.sin, mid)
        heading = _wrap(heading + turn)
        known, mx, my = self._memory["box"]  # the remembered box follows a push too
        _, mx[idx], my[idx] = _pushed(x, y, mx[idx], my[idx], known[idx])
        contact, nbx, nby = _pushed(x, y, self.bx[idx], self.by[idx], True)
        reach = arena.ROBOT_RADIUS + arena.BOX_HALF
        dx2, dy2 = nbx - x, nby - y
        dist2 = _each(math.hypot, dx2, dy2)
        back_out = contact & (dist2 > 0.0) & (dist2 < reach)
        safe2 = np.where(back_out, dist2, 1.0)
        back = reach - dist2
        self.x[idx] = np.where(back_out, x - dx2 / safe2 * back, x)
        self.y[idx] = np.where(back_out, y - dy2 / safe2 * back, y)
        self.heading[idx] = heading
        self.bx[idx], self.by[idx] = nbx, nby

    def _relative(self, idx: np.ndarray, px: np.ndarray, py: np.ndarray) -> tuple[np.ndarray, ...]:
        dx, dy = px - self.x[idx], py - self.y[idx]
        angle = np.degrees(_each(math.atan2, dy, dx))  # x * (180 / pi), as math.degrees
        return _wrap(angle - self.heading[idx]), _each(math.hypot, dx, dy)

    def _observe(
        self, idx: np.ndarray, name: str, px: np.ndarray, py: np.ndarray
    ) -> list[np.ndarray]:
        bearing, dist = self._relative(idx, px, py)
        seen = (np.abs(bearing) <= self.params.half_fov) & (dist <= self.params.camera_range)
        known, mx, my = self._memory[name]
        mx[idx] = np.where(seen, px, mx[idx])
        my[idx] = np.where(seen, py, my[idx])
        known[idx] |= seen
        noise = self.params.sensor_noise
        if noise > 0.0:
            who = np.flatnonzero(seen)
            z = np.array([self._rngs[k].standard_normal(2) for k in idx[who].tolist()])
            z = z.reshape(-1, 2)
            bearing[who] += 2.0 * noise * z[:, 0]
            dist[who] *= 1.0 + noise * z[:, 1]
        remembered = known[idx] & ~seen  # out of view: from memory, if ever seen
        bearing[~seen], dist[~seen] = 0.0, UNKNOWN_DISTANCE
        if remembered.any():
            at = idx[remembered]
            bearing[remembered], dist[remembered] = self._relative(at, mx[at], my[at])
        return [seen, bearing, dist]

    def _percepts(self, acting: np.ndarray) -> np.ndarray:
        """Every agent's percepts, ``columns[slot, k]`` in :data:`LAYOUT`; those of agents that
        do not act are the same as before (their world is frozen)."""
        idx = np.flatnonzero(acting)
        self._rows = {}
        x, y, heading = self.x[idx], self.y[idx], self.heading[idx]
        bx, by = self.bx[idx], self.by[idx]
        m = len(idx)
        gx, gy = np.full(m, arena.GOAL_CENTRE[0]), np.full(m, arena.GOAL_CENTRE[1])
        dxc, dyc = np.full(m, arena.DOCK_CENTRE[0]), np.full(m, arena.DOCK_CENTRE[1])
        in_goal = _each(math.hypot, bx - arena.GOAL_CENTRE[0], by - arena.GOAL_CENTRE[1])
        docked = _each(math.hypot, x - arena.DOCK_CENTRE[0], y - arena.DOCK_CENTRE[1])
        ax, ay = np.abs(x), np.abs(y)
        values = [
            *self._observe(idx, "box", bx, by),
            *self._observe(idx, "goal", gx, gy),
            in_goal <= arena.GOAL_RADIUS,
            *self._observe(idx, "dock", dxc, dyc),
            docked <= arena.DOCK_RADIUS, self.battery[idx], x, y, heading,
            _first_max(ax, ay) > arena.HALF_SIZE,
            x, y, heading, bx, by,
        ]  # fmt: skip
        for slot, v in enumerate(values):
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


def _build(
    primitives: Mapping[str, Primitive], params: ArenaParams | None = None
) -> BatchKinematicWorld:
    return BatchKinematicWorld(primitives, params)


BATCH_KINEMATIC = BatchWorldKind("kinematic", _build)
