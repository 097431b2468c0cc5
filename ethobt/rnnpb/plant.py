"""A NAO-like arm for the paper protocol: actuator lag, a servo's first-order response and
joint-sensor noise, vectorised over any batch of arms (networks x movements).

Sec. IV-C of the RNNPB paper names the "unexpected factors" of the real robot (sensory
noise, incomplete actuator responses) without figures; the figures chosen here are in
docs/reproduction-rnnpb.md (*The paper protocol*). The plant records the arm3
demonstrations (the reference movement played on the arm and read back through its
sensors) and closes the loop of eq. (11) when a network drives it.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.floating]


@dataclass(frozen=True)
class NaoLike:
    """Figures of the simulated NAO arm, per control step of the movement (about 50 ms).

    ``lag``: steps before a commanded target reaches the servo; ``gain``: fraction of the
    remaining distance the servo covers per step; ``noise``: standard deviation of the
    sensed joints (normalised, 0.004 is about 1 degree of the shoulder pitch's 239)."""

    lag: int = 1
    gain: float = 0.6
    noise: float = 0.004

    def __post_init__(self) -> None:
        if self.lag < 0 or not 0.0 < self.gain <= 1.0 or self.noise < 0.0:
            raise ValueError(f"need lag >= 0, 0 < gain <= 1, noise >= 0: {self}")


class Plant:
    """The joints of a batch of NAO-like arms (G, ..., n_io), normalised and clipped to
    [0, 1]; arm group g draws its sensor noise from ``rngs[g]`` (one per network, so a
    network's noise does not depend on the other networks in the batch)."""

    def __init__(
        self, figures: NaoLike, q0: Array, rngs: Sequence[np.random.Generator]
    ) -> None:
        self.figures = figures
        self.q = np.array(q0, dtype=float)
        if self.q.shape[0] != len(rngs):
            raise ValueError(f"{len(rngs)} generators for {self.q.shape[0]} arm groups")
        self.rngs = rngs
        self._pending: deque[Array] = deque([self.q.copy()] * figures.lag)

    def step(self, target: Array) -> None:
        """Command ``target``; the servo moves towards the target commanded ``lag`` steps ago."""
        self._pending.append(np.clip(np.asarray(target, dtype=float), 0.0, 1.0))
        applied = self._pending.popleft()
        self.q += self.figures.gain * (applied - self.q)

    def sense(self) -> Array:
        """The joint sensors: the true posture plus Gaussian noise, clipped to [0, 1]."""
        shape = self.q.shape[1:]
        noise = [rng.normal(0.0, self.figures.noise, shape) for rng in self.rngs]
        noisy = self.q + np.stack(noise)
        clipped: Array = np.clip(noisy, 0.0, 1.0)
        return clipped


def demonstrate(references: Array, figures: NaoLike, seed: int) -> Array:
    """Demonstrations (S, L, n_io): each reference played on the arm and read back."""
    seqs = np.swapaxes(np.asarray(references, dtype=float), 0, 1)  # (L, S, n_io)
    plant = Plant(figures, seqs[0][None], [np.random.default_rng([seed, 11])])
    sensed = [plant.sense()[0]]
    for target in seqs[1:]:
        plant.step(target[None])
        sensed.append(plant.sense()[0])
    return np.swapaxes(np.stack(sensed), 0, 1)
