"""Geometry of the RNNPB paper's arms, shared by the network's references and the arm worlds.

Normalised joint space (every joint 0-1): the virtual two-joint arm of Fig. 5 (Sec. IV-B,
joints 0-180 degrees) and the NAO right arm's shoulder pitch, shoulder roll and elbow roll
(Sec. IV-C). ``ethobt.rnnpb`` builds its reference movements on these and ``ethobt.sims.arm``
moves its worlds' joints between the same postures, so neither reaches into the other.
The postures are choices where the paper is silent (docs/reproduction-rnnpb.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

#: Link lengths of the virtual two-joint arm (Fig. 5), arbitrary units.
LINKS = (1.0, 0.8)
#: Joint range of the virtual arm: 0-180 degrees maps to 0-1.
JOINT_RANGE_DEG = 180.0


@dataclass(frozen=True)
class ArmGeometry:
    """One arm's initial posture and goals A, B in normalised joint space."""

    name: str
    init: tuple[float, ...]
    goals: dict[str, tuple[float, ...]]
    normal_axis: tuple[float, ...]  # movement offsets: this axis made orthogonal to the path

    @property
    def n_joints(self) -> int:
        """Number of joints (2 or 3)."""
        return len(self.init)


ARM2 = ArmGeometry(
    name="arm2",
    init=(0.25, 0.50),
    goals={"A": (0.70, 0.25), "B": (0.70, 0.80)},
    normal_axis=(0.0, 1.0),
)

ARM3 = ArmGeometry(
    name="arm3",
    init=(0.70, 0.60, 0.25),
    goals={"A": (0.35, 0.30, 0.55), "B": (0.35, 0.85, 0.75)},
    normal_axis=(1.0, 0.0, 0.0),
)


def forward_kinematics(
    q: NDArray[np.floating], links: tuple[float, float] = LINKS
) -> NDArray[np.floating]:
    """Joint positions of the virtual two-joint arm for normalised angles q (..., 2).

    Returns (..., 3, 2): shoulder, elbow and hand in the plane (Fig. 5).
    """
    theta = np.asarray(q, dtype=float) * np.deg2rad(JOINT_RANGE_DEG)
    a1 = theta[..., 0]
    a2 = a1 + theta[..., 1]
    elbow = np.stack([links[0] * np.cos(a1), links[0] * np.sin(a1)], axis=-1)
    hand = elbow + np.stack([links[1] * np.cos(a2), links[1] * np.sin(a2)], axis=-1)
    return np.stack([np.zeros_like(elbow), elbow, hand], axis=-2)
