"""The World protocol the interpreter drives.

ethobt never imports a simulator: a user drives a real robot by writing one class
that satisfies :class:`World`. Which percepts a world reports (names, units) its backend
declares in :mod:`ethobt.registry` (the built-in ones: ``sims/backends.py``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

#: A flat mapping of dotted percept names to numbers or flags.
Percepts = Mapping[str, float | bool]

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


@runtime_checkable
class World(Protocol):
    """What the interpreter needs from a robot, simulated or real."""

    primitives: Mapping[str, Primitive]

    def reset(self, seed: int | None = None, start: str | None = None) -> Percepts:
        """Start an episode (optionally from a named start configuration)."""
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
