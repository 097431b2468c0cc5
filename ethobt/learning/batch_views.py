"""What a lane of batched experiments hands an agent's hooks, made only where they read it.

A lane (:mod:`ethobt.learning.batch_lane`) hands each hooked agent its percepts and, for
its observers, its evaluation every tick; most hooks read only the encoded state and one
signal, so the lists the single loop would build are made on first read, with the values
the single loop gives (tests/test_batched_experiments.py).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ethobt.engine.batch import BatchEvaluation
from ethobt.engine.batch_run import BatchWorld
from ethobt.engine.named import Names
from ethobt.engine.values import Evaluation


class TickRows:
    """One lane tick's percepts of its live agents: agent j's list is made when a hook
    first reads a percept, from the world's row while the tick lasts (:meth:`BatchWorld.row`,
    exactly what its hooks get), afterwards from the tick's columns (``cols``, a copy the
    world does not change), its booleans where the world's rows have them."""

    __slots__ = ("world", "cols", "live", "flags", "current")

    def __init__(
        self, world: BatchWorld, cols: np.ndarray, live: np.ndarray, flags: list[int]
    ) -> None:
        self.world, self.cols, self.live, self.flags = world, cols, live, flags
        self.current = True

    def values(self, j: int) -> list[float | bool]:
        if self.current:
            return self.world.row(int(self.live[j])).as_list()
        values: list[float | bool] = self.cols[:, j].tolist()
        for slot in self.flags:
            values[slot] = bool(values[slot])
        return values


class AgentEvaluation(Evaluation):
    """Agent j's :class:`Evaluation` of a lane tick, read from the batch's arrays only where
    an observer reads it (most read one signal): the same values as
    :meth:`~ethobt.engine.batch.BatchEvaluator.agent` gives."""

    __slots__ = ("_ev", "_j", "_bounds", "_sbm_values")

    def __init__(
        self, ev: BatchEvaluation, j: int, bounds: Sequence[tuple[int, int]], names: Names
    ) -> None:
        assert ev.signals is not None
        dbm = int(ev.dbm[j])
        self._ev, self._j, self._bounds = ev, j, bounds
        self._sbm_values: list[float] | None = None
        self._names, self._signals, self._lists = names, ev.signals[:, j], None
        self.sbm, self.dbm = int(ev.sbm[j]), None if dbm < 0 else dbm

    @property
    def sbm_values(self) -> list[float]:  # type: ignore[override]
        values = self._sbm_values
        if values is None:
            values = self._ev.sbm_values[:, self._j].tolist()
            self._sbm_values = values
        return values

    def _as_lists(self) -> tuple[list[list[float]], list[list[float]]]:
        lists = self._lists
        if lists is None:
            ev, j = self._ev, self._j
            assert ev.values is not None and ev.passed is not None
            lists = self._lists = (
                [ev.values[a:b, j].tolist() for a, b in self._bounds],
                [ev.passed[a:b, j].tolist() for a, b in self._bounds],
            )
        return lists
