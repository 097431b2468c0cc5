"""The encoded states (e.g. Fig. 11's) of every agent of a lane tick, made at once.

A learner's trial (:class:`~ethobt.learning.episodes.PolicyTrial`) and a policy being
checked (:class:`~ethobt.engine.kinds.policy.PolicyAP`) encode the percepts of their agent
every tick; in a lane they are hundreds of agents of one task. :class:`BatchStates`
evaluates each of the task's state encoders for all of them in one numpy pass per feature
(:class:`~ethobt.engine.batch_expr.BatchExpression`, bitwise the closure's value), counts
the bin edges each value reaches as :meth:`StateEncoder.indices` does (``x >= edge``; NaN
reaches none), and names the state from a table made once. The lane hands each agent's
hooks :class:`~ethobt.engine.patterns.KnownStates`, so ``encode`` returns these strings,
which equal the single encoding (tests/test_batched_experiments.py).

An encoder with more than :data:`MAX_STATES` states, or whose features raise for some agent
this tick (a zero divisor), is left to the hooks, which encode, and raise, per agent as the
single loop does.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Hashable, Mapping

import numpy as np

from ethobt.dsl.world import PerceptLayout, PerceptVector
from ethobt.engine.batch_expr import BatchExpression
from ethobt.engine.patterns import StateEncoder

#: Encoders with more states than this are not batched (their name table would be large).
MAX_STATES = 1 << 16


class BatchStates:
    """Every agent's state string per encoder key, for a tick's percept columns."""

    def __init__(self, encoders: Mapping[str, StateEncoder], layout: PerceptLayout) -> None:
        self._encoders = []
        for encoder in encoders.values():
            shape = encoder.shape
            if math.prod(shape) > MAX_STATES:
                continue
            features = [
                (BatchExpression(expr, layout), np.asarray(bins, dtype=np.float64)[:, None])
                for expr, bins in encoder.features
            ]
            names = [",".join(map(str, i)) for i in itertools.product(*map(range, shape))]
            self._encoders.append((encoder.key, features, shape, names))

    def __call__(
        self, columns: np.ndarray, rows: Callable[[int], PerceptVector]
    ) -> dict[Hashable, list[str]]:
        """``{key: [state of column j, ...]}`` for the encoders that could be batched."""
        out: dict[Hashable, list[str]] = {}
        for key, features, shape, names in self._encoders:
            try:
                bins = [(expr(columns, rows) >= edges).sum(axis=0) for expr, edges in features]
            except Exception:  # noqa: BLE001 - the hooks encode (and raise) agent by agent
                continue
            codes = np.ravel_multi_index(bins, shape).tolist()
            out[key] = [names[c] for c in codes]
        return out
