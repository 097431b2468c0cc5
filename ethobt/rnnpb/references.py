"""The reference movements of Sec. IV of the RNNPB paper (pure numpy, normalised joints).

Every movement has three phases (Fig. 4): wait at the initial posture for T_start steps,
move to goal A or B in T_trans steps, wait at the goal for T_end steps. Paths are built in
normalised joint space as the straight line from the initial posture to the goal plus an
offset along a fixed normal: a half-sine bump for the curved types 1 and 3 and a sinusoid
of period T_means and amplitude alpha for the hopping type 2 (Figs. 6-7). Case 1 is biased
(types 1 and 3 bend to the same side with different amplitudes), case 2 unbiased (opposite
sides, same amplitude). ``arm3`` is the NAO-like variant with A1, A2, B1, B2 (Sec. IV-C).
The numbers the paper leaves open are chosen here and listed in docs/reproduction-rnnpb.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ethobt.base import arm_geometry as geometry
from ethobt.base.arm_geometry import ArmGeometry
from ethobt.rnnpb.network import Sizes

Array = NDArray[np.floating]


@dataclass(frozen=True)
class Timing:
    """The three phases of Fig. 4; t_start and t_end are their mid-points (Sec. IV-A)."""

    t_start_len: int = 10
    t_trans_len: int = 30
    t_end_len: int = 10

    def __post_init__(self) -> None:
        if min(self.t_start_len, self.t_trans_len, self.t_end_len) < 1:
            raise ValueError(f"every phase needs at least one step: {self}")

    @property
    def length(self) -> int:
        """L = T_start + T_trans + T_end."""
        return self.t_start_len + self.t_trans_len + self.t_end_len

    @property
    def t_start(self) -> int:
        """Index of the mid-point of T_start."""
        return self.t_start_len // 2

    @property
    def t_end(self) -> int:
        """Index of the mid-point of T_end."""
        return self.t_start_len + self.t_trans_len + self.t_end_len // 2

    @property
    def trans(self) -> slice:
        """Indices of the transition phase T_trans."""
        return slice(self.t_start_len, self.t_start_len + self.t_trans_len)


@dataclass(frozen=True)
class Robot(ArmGeometry):
    """An arm's geometry (``ethobt.base.arm_geometry``) with the network sizes that learn it."""

    sizes: Sizes


ARM2 = Robot(**vars(geometry.ARM2), sizes=Sizes(n_io=2, n_hidden=60, n_context=40, n_pb=2))
ARM3 = Robot(**vars(geometry.ARM3), sizes=Sizes(n_io=3, n_hidden=40, n_context=30, n_pb=2))

ROBOTS = {r.name: r for r in (ARM2, ARM3)}


@dataclass(frozen=True)
class Style:
    """A movement style: half-sine bump of ``bend`` or hopping of amplitude ``hop``."""

    bend: float = 0.0
    hop: float = 0.0


#: Hopping period T_means (steps) and amplitude alpha of type 2.
T_MEANS = 10
ALPHA = 0.05

#: Styles per case: types 1-3 (case 1 biased, case 2 unbiased); arm3 has A1 direct, A2 hopping.
CASE_STYLES: dict[int, dict[str, Style]] = {
    1: {"1": Style(bend=0.10), "2": Style(hop=ALPHA), "3": Style(bend=0.20)},
    2: {"1": Style(bend=0.15), "2": Style(hop=ALPHA), "3": Style(bend=-0.15)},
}
ARM3_STYLES = {"1": Style(), "2": Style(hop=2 * ALPHA)}


@dataclass(frozen=True)
class ReferenceSet:
    """Named reference sequences (S, L, n_io) with their timing and robot."""

    names: tuple[str, ...]
    sequences: Array
    timing: Timing
    robot: Robot


def movement(robot: Robot, goal: str, style: Style, timing: Timing) -> Array:
    """One reference movement (L, n_io): wait, move along the styled path, wait."""
    init = np.asarray(robot.init)
    target = np.asarray(robot.goals[goal])
    direction = target - init
    axis = np.asarray(robot.normal_axis, dtype=float)
    normal = axis - direction * (axis @ direction) / (direction @ direction)
    normal /= np.linalg.norm(normal)
    phase = np.arange(1, timing.t_trans_len + 1) / timing.t_trans_len
    offset = style.bend * np.sin(np.pi * phase)
    offset += style.hop * np.sin(2.0 * np.pi * phase * timing.t_trans_len / T_MEANS)
    path = init + phase[:, None] * direction + offset[:, None] * normal
    start = np.repeat(init[None], timing.t_start_len, axis=0)
    end = np.repeat(target[None], timing.t_end_len, axis=0)
    return np.concatenate([start, path, end])


def references(case: int = 1, robot: str = "arm2", timing: Timing | None = None) -> ReferenceSet:
    """The six movements A1..B3 of case 1 or 2 (Fig. 7), or A1, A2, B1, B2 for ``arm3``."""
    if robot not in ROBOTS:
        raise ValueError(f"unknown robot {robot!r}; choose one of {sorted(ROBOTS)}")
    if robot == "arm2" and case not in CASE_STYLES:
        raise ValueError(f"unknown case {case}; choose 1 or 2")
    rob = ROBOTS[robot]
    timing = timing or Timing()
    styles = CASE_STYLES[case] if robot == "arm2" else ARM3_STYLES
    names = tuple(f"{g}{t}" for g in rob.goals for t in styles)
    seqs = np.stack([movement(rob, n[0], styles[n[1:]], timing) for n in names])
    return ReferenceSet(names, seqs, timing, rob)

