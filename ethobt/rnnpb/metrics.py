"""Error measures of Sec. V-A of the RNNPB paper: E_start, E_end, E_goal (eq. 12), E_shape (eq. 13).

All functions take the time axis first and broadcast over any trailing batch axes, so
``(L, K, S, n_io)`` generated trajectories against ``(L, S, n_io)`` references give
``(K, S)`` errors in one call.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ethobt.rnnpb.references import Timing

Array = NDArray[np.floating]

#: The paper's success threshold on E_goal (Sec. V-A).
GOAL_THRESHOLD = 0.05


@dataclass(frozen=True)
class Errors:
    """Eqs. (12)-(13) for each generated sequence (arrays of the batch shape)."""

    e_start: Array
    e_end: Array
    e_shape: Array

    @property
    def e_goal(self) -> Array:
        """Eq. (12): E_goal = (E_start + E_end) / 2."""
        return 0.5 * (self.e_start + self.e_end)


def _align(ref: Array, gen: Array) -> Array:
    """References (L, S, io) broadcast against generated (L, K, S, io)."""
    if ref.ndim == gen.ndim - 1 and ref.ndim >= 3:
        return ref[:, None]
    return ref


def errors(ref: Array, gen: Array, timing: Timing) -> Errors:
    """Eq. (12) at the mid-points t_start, t_end and eq. (13) averaged over T_trans."""
    if ref.shape[0] != timing.length or gen.shape[0] != timing.length:
        raise ValueError(
            f"sequences have {ref.shape[0]} and {gen.shape[0]} steps, timing needs {timing.length}"
        )
    r = _align(np.asarray(ref), np.asarray(gen))
    dist = np.linalg.norm(r - gen, axis=-1)  # (L, ...)
    return Errors(
        e_start=dist[timing.t_start],
        e_end=dist[timing.t_end],
        e_shape=dist[timing.trans].mean(axis=0),
    )


def successful(e_goal: Array, threshold: float = GOAL_THRESHOLD) -> NDArray[np.bool_]:
    """A network (rows) succeeds when E_goal < threshold for every one of its actions (last axis).

    The paper's failed networks "generated desired motor behaviors well except for one or two
    actions", so its counts (36/100, 31/100) are compared with this per-action criterion.
    """
    reached: NDArray[np.bool_] = np.all(np.asarray(e_goal) < threshold, axis=-1)
    return reached


def successful_mean(e_goal: Array, threshold: float = GOAL_THRESHOLD) -> NDArray[np.bool_]:
    """The looser reading: the mean E_goal over a network's actions is below threshold."""
    reached: NDArray[np.bool_] = np.asarray(e_goal).mean(axis=-1) < threshold
    return reached


def first_below(curve: Array, iterations: Array, threshold: float) -> Array:
    """Per row of ``curve`` (..., T), the first iteration whose value is below threshold.

    NaN where it never falls below; used for the developmental order (goal before means).
    """
    below = np.asarray(curve) < threshold
    idx = np.argmax(below, axis=-1)
    it = np.asarray(iterations, dtype=float)[idx]
    return np.where(below.any(axis=-1), it, np.nan)
