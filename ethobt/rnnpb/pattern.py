"""The ``rnnpb`` action-pattern kind: an imitated movement replayed on a joint world.

``{rnnpb: {model: models/arm.npz, pb: [x1, x2]}}`` uses a PB directly;
``{rnnpb: {model: ..., demo: demos/A1.csv}}`` recognises the demonstration's PB once, at
construction (eq. 10 of the RNNPB paper). Each step blends the sensed joints with the
network's previous output (eq. 11, a = ``blend``) and returns the next joint targets.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ethobt.base.errors import InvalidInput
from ethobt.rnnpb.model_io import ModelFileError, load_demos, load_model
from ethobt.rnnpb.network import Array
from ethobt.rnnpb.training import Generator, recognize


def joint_percepts(percepts: Mapping[str, float | bool], n_io: int) -> Array:
    """The sensed normalised joints ``arm.q0 .. arm.q{n-1}``."""
    missing = [f"arm.q{i}" for i in range(n_io) if f"arm.q{i}" not in percepts]
    if missing:
        raise InvalidInput(f"rnnpb action pattern needs percepts {', '.join(missing)}")
    return np.array([float(percepts[f"arm.q{i}"]) for i in range(n_io)])


class RnnpbActionPattern:
    """Generates a learned movement step by step with the robot in the loop (eq. 11)."""

    def __init__(
        self,
        model: Path,
        pb: Sequence[float] | None = None,
        demo: Path | None = None,
        blend: float = 0.7,
    ) -> None:
        if (pb is None) == (demo is None):
            raise InvalidInput("an rnnpb action pattern needs exactly one of pb or demo")
        try:
            self.model = load_model(Path(model))
        except ModelFileError as exc:
            raise InvalidInput(str(exc)) from None
        sizes = self.model.sizes
        if demo is not None:
            try:
                _, seqs = load_demos(Path(demo))
            except ModelFileError as exc:
                raise InvalidInput(str(exc)) from None
            if seqs.shape[2] != sizes.n_io:
                raise InvalidInput(f"{demo}: {seqs.shape[2]} joints, the model has {sizes.n_io}")
            x, _ = recognize(self.model.params, sizes, np.swapaxes(seqs[:1], 0, 1))
            values = x[0, 0]
        else:
            values = np.asarray(pb, dtype=float)
            if values.shape != (sizes.n_pb,) or not np.all((values > 0) & (values < 1)):
                got = list(pb or [])
                raise InvalidInput(f"pb must be {sizes.n_pb} values in (0, 1), got {got}")
        self.pb = np.asarray(values, dtype=float)
        self.blend = blend
        self.length = self.model.timing.length
        self._gen = Generator(self.model.params, sizes, self.pb, blend)
        self._started = False

    def again(self) -> RnnpbActionPattern:
        """The same movement with a generator of its own: no model load, no recognition."""
        twin = copy.copy(self)
        twin._gen = Generator(self.model.params, self.model.sizes, self.pb, self.blend)
        twin._started = False
        return twin

    def reset(self) -> None:
        """Start the movement again; the first step reads the initial posture from the percepts."""
        self._started = False

    def step(self, percepts: Mapping[str, float | bool]) -> np.ndarray:
        """The next normalised joint targets (n_io,) from the sensed joints (eq. 11)."""
        sensed = joint_percepts(percepts, self.model.sizes.n_io)
        if not self._started:
            self._gen.reset(sensed)
            self._started = True
        return self._gen.step(sensed)

    @property
    def finished(self) -> bool:
        """True once the learned trajectory's L - 1 steps have been generated."""
        return self._started and self._gen.steps >= self.length - 1
