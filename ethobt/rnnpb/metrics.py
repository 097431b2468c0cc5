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


#: Thresholds of the developmental-order sensitivity curve (one threshold for goal and shape).
ORDER_THRESHOLDS = (0.01, 0.02, 0.03, 0.04, 0.05, 0.075, 0.1)


def developmental_order(
    e_goal: Array, e_shape: Array, iterations: Array, threshold: float
) -> dict[str, float | int | None]:
    """Goal before means with ONE threshold for both: per network, the first evaluation at
    which its mean E_goal (eq. 12) and its mean E_shape (eq. 13) over the actions fall below
    ``threshold``; curves are (T, K, S). A criterion never met counts as met after the last
    evaluation, so a network that only reaches the goal learned the goal first.
    """
    goal_it = first_below(np.asarray(e_goal).mean(axis=2).T, iterations, threshold)
    shape_it = first_below(np.asarray(e_shape).mean(axis=2).T, iterations, threshold)
    goal, shape = np.nan_to_num(goal_it, nan=np.inf), np.nan_to_num(shape_it, nan=np.inf)
    reached = np.isfinite(goal) | np.isfinite(shape)
    n = int(goal.size)
    goal_first = int((goal < shape).sum())
    return {
        "threshold": threshold,
        "networks": n,
        "reaching_either": int(reached.sum()),
        "reaching_both": int((np.isfinite(goal) & np.isfinite(shape)).sum()),
        "goal_first": goal_first,
        "same_evaluation": int(((goal == shape) & reached).sum()),
        "shape_first": int((shape < goal).sum()),
        "goal_first_share": goal_first / n if n else 0.0,
        "median_goal_iteration": _median(goal_it),
        "median_shape_iteration": _median(shape_it),
    }


def order_sensitivity(
    e_goal: Array,
    e_shape: Array,
    iterations: Array,
    thresholds: tuple[float, ...] = ORDER_THRESHOLDS,
) -> list[dict[str, float | int | None]]:
    """:func:`developmental_order` at each threshold: the sensitivity curve."""
    return [developmental_order(e_goal, e_shape, iterations, t) for t in thresholds]


def _median(values: Array) -> float | None:
    """Median of the finite values (None when there are none, so JSON stays valid)."""
    finite = values[np.isfinite(values)]
    return float(np.median(finite)) if finite.size else None


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a success count out of n (as fractions)."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, float(centre - half)), min(1.0, float(centre + half)))
