"""The World protocol the interpreter drives, and what a world kind declares about episodes.

ethobt never imports a simulator: a user drives a real robot by writing one class
that satisfies :class:`World`. Everything else about a world (its percepts with units, named
starts, parameters with ranges, terminal conditions, scene) its kind declares in
:mod:`ethobt.dsl.registry` (the built-in ones: ``sims/backends.py``); the core reads only that
declaration and never names a percept, start or parameter of its own. A world hands
over its percepts as a plain mapping, or, on the fast path, as a :class:`PerceptVector`:
numbers in the fixed slots of a :class:`PerceptLayout`, which the compiled task binds to once
(docs/performance.md).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

#: A flat mapping of dotted percept names to numbers or flags.
Percepts = Mapping[str, float | bool]


class PerceptLayout:
    """The slots of a world's percept vectors: each percept name's index, fixed once.

    A world makes one layout and hands every tick's percepts over in it; the compiled
    task looks the slots of the percepts it reads up once per layout
    (:meth:`slots`), so a tick reads by index instead of by name.
    """

    __slots__ = ("names", "index")

    def __init__(self, names: Iterable[str]):
        self.names: tuple[str, ...] = tuple(names)
        self.index: dict[str, int] = {name: i for i, name in enumerate(self.names)}
        if len(self.index) != len(self.names):
            raise ValueError("a percept layout names each percept once")

    def slots(self, names: Iterable[str]) -> tuple[int, ...]:
        """The slot of each name; ``KeyError(name)`` for the first one the layout lacks."""
        index = self.index
        return tuple(index[name] for name in names)

    def __len__(self) -> int:
        return len(self.names)

    def __repr__(self) -> str:
        return f"PerceptLayout({len(self.names)} percepts)"


class PerceptVector(Mapping[str, float | bool]):
    """One tick's percepts as numbers in the slots of a :class:`PerceptLayout`.

    ``data`` is a float64 array or a list of numbers (booleans allowed) in layout order.
    The interpreter reads the slots it bound to (:mod:`ethobt.engine.evaluation`); everything
    else (action patterns, drives, observers) reads it as the usual read-only mapping, so
    a world needs no second interface. The vector must not change once handed over.
    """

    __slots__ = ("layout", "data", "_list", "_array")

    def __init__(self, layout: PerceptLayout, data: Sequence[float | bool] | np.ndarray):
        if len(data) != len(layout.names):
            raise ValueError(f"{len(data)} percept values for a layout of {len(layout.names)}")
        self.layout = layout
        self.data = data
        self._list: list[float | bool] | None = data if isinstance(data, list) else None
        self._array: np.ndarray | None = None

    def as_list(self) -> list[float | bool]:
        """The values as a Python list (made once)."""
        if self._list is None:
            self._list = np.asarray(self.data).tolist()
        return self._list

    def as_array(self) -> np.ndarray:
        """The values as a float64 array (made once; booleans become 1.0/0.0)."""
        if self._array is None:
            self._array = np.asarray(self.data, dtype=np.float64)
        return self._array

    def __getitem__(self, name: str) -> float | bool:
        values = self._list
        if values is None:
            values = self.as_list()
        return values[self.layout.index[name]]

    def get(self, name: str, default: float | bool | None = None) -> float | bool | None:  # type: ignore[override]
        slot = self.layout.index.get(name)
        return default if slot is None else self.as_list()[slot]

    def __contains__(self, name: object) -> bool:
        return name in self.layout.index

    def __iter__(self) -> Iterator[str]:
        return iter(self.layout.names)

    def __len__(self) -> int:
        return len(self.layout.names)

    def __repr__(self) -> str:
        return f"PerceptVector({dict(self)!r})"


#: The percepts of a robot's pose that a world's scene names (``pose``): x, y (metres) and
#: heading (degrees), so that plots and the monitor draw a path without knowing the world.
PoseKeys = tuple[str, str, str]


def scene_pose(scene: Mapping[str, object] | None) -> PoseKeys | None:
    """The pose percepts a scene names (``pose: [x, y, heading]``), None if it names none."""
    pose = (scene or {}).get("pose")
    if not isinstance(pose, list | tuple) or len(pose) != 3:
        return None
    return str(pose[0]), str(pose[1]), str(pose[2])


def pose_xy(values: Mapping[str, object], pose: PoseKeys | None) -> tuple[float, float]:
    """(x, y) of the pose in ``values``; (0, 0) where they are not reported."""
    if pose is None:
        return 0.0, 0.0
    return _number(values.get(pose[0])), _number(values.get(pose[1]))


def _number(value: object) -> float:
    return float(value) if isinstance(value, int | float) and value else 0.0


#: Distance reported for an object that has never been seen (metres): "far away".
UNKNOWN_DISTANCE = 10.0


def wrap_degrees(angle: float) -> float:
    """An angle in degrees wrapped into (-180, 180]."""
    a = math.fmod(angle + 180.0, 360.0)
    return (a + 360.0 if a <= 0.0 else a) - 180.0


@dataclass(frozen=True)
class Primitive:
    """One primitive action of Table 2 of the ASM paper: forward motion and heading change."""

    forward: float  # millimetres, negative = backwards
    turn: float  # degrees, positive = counter-clockwise (to the left)


#: Table 2 of the ASM paper: the ten primitive actions.
TABLE2_PRIMITIVES: Mapping[str, Primitive] = {
    "TURN_L": Primitive(0, 5),
    "TURN_R": Primitive(0, -5),
    "MOVE_FL": Primitive(20, 5),
    "MOVE_FFL": Primitive(40, 5),
    "MOVE_F": Primitive(40, 0),
    "MOVE_FFR": Primitive(40, -5),
    "MOVE_FR": Primitive(20, -5),
    "BACK": Primitive(-40, 0),
    "BACK_L": Primitive(-20, 5),
    "BACK_R": Primitive(-20, -5),
}


@dataclass(frozen=True)
class Terminal:
    """A flag percept that ends an episode when it is true (gymnasium's ``terminated``).

    A world kind lists its terminals (:class:`ethobt.dsl.registry.WorldKind`); the run then
    ends with ``success``, ``reason`` and ``message`` as given. A terminal SBM's goal ends a run
    the same way (with success, reason ``goal``); the step limit truncates it instead
    (gymnasium's ``truncated``: reason ``max_steps``, the episode could have gone on).
    """

    percept: str
    success: bool
    reason: str
    message: str


@runtime_checkable
class World(Protocol):
    """What the interpreter needs from a robot, simulated or real.

    Seeding: ``reset(seed=s, start=n)`` draws every random number of the episode (start pose,
    motion and sensor noise) from ``s`` alone, so the same seed and start give the same
    percepts, bit for bit, on every reset and every machine with the same libraries.
    ``seed=None`` goes on with the seed given last (at construction, else 0); ``start=None``
    takes the kind's ``default_start`` or one the world draws from its seed.

    Ending: the world only reports percepts. Its kind's :class:`Terminal` percepts end an
    episode (``terminated``); the interpreter's step limit truncates it (``truncated``).
    """

    primitives: Mapping[str, Primitive]

    def reset(self, seed: int | None = None, start: str | None = None) -> Percepts:
        """Start an episode from seed ``seed`` (optionally at a named start configuration)."""
        ...

    def act(self, primitive: str) -> Percepts:
        """Execute one primitive action and return the new percepts."""
        ...

    def close(self) -> None:
        """Release simulator or hardware resources."""
        ...


@runtime_checkable
class JointWorld(World, Protocol):
    """A world with joints commanded directly (arms), used by ``rnnpb`` action patterns."""

    def act_joints(self, targets: Sequence[float]) -> Percepts:
        """Move the joints towards normalised targets in [0, 1] for one control step."""
        ...
