"""What the evaluator computes and hands on: a compiled SBM, and one tick's :class:`Evaluation`.

Kept apart from :mod:`ethobt.engine.evaluation` so that the generated function of
:mod:`ethobt.engine.unrolled` and the evaluator both read them without importing each other.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ethobt.engine.motivation import DbmGraph
from ethobt.engine.named import Names, SbmView, Selection, sbm_views, selection

#: One SBM's values: a list, or an array where numpy computed them (see :class:`Evaluation`).
Values = list[float] | np.ndarray


@dataclass(frozen=True)
class CompiledSbm:
    name: str
    graph: DbmGraph
    dbm_names: tuple[str, ...]
    dbm_aps: tuple[str, ...]
    pf: tuple[int, ...]  # signal index of each DBM's PF
    releaser: tuple[int, ...]  # signal index of each DBM's releaser
    perception: tuple[int, ...]  # signal indices summed in eq. (5)
    drives: tuple[str, ...]
    effect_gain: float
    goal: int | None
    terminal: bool
    explore: str | None


class Evaluation:
    """Values of eqs. (1)-(5) for one set of percepts and the selection of eq. (4).

    ``signals`` (every PF and releaser, by signal index), ``dbm_values`` (V of eq. (1),
    per SBM) and ``dbm_passed`` (V̂ of eq. (2), per SBM) are lists of floats. Where
    numpy computed them they are kept as arrays and converted on first access, so a
    tick that only acts on the selection builds no per-DBM lists. The same values by name
    (``sbms``, ``selected``, ``pfs``; :mod:`ethobt.engine.named`) are built on first access too.
    """

    __slots__ = ("_signals", "sbm_values", "_v", "_vh", "_lists", "sbm", "dbm", "_names")

    def __init__(
        self,
        signals: Values,
        sbm_values: list[float],
        dbm_values: list[Values],
        dbm_passed: list[Values],
        sbm: int,
        dbm: int | None,
        names: Names | None = None,
    ):
        self._names = names
        self._signals = signals
        self.sbm_values = sbm_values
        self._v, self._vh = dbm_values, dbm_passed
        self._lists: tuple[list[list[float]], list[list[float]]] | None = None
        self.sbm = sbm
        self.dbm = dbm

    @property
    def signals(self) -> list[float]:
        values = self._signals
        if isinstance(values, np.ndarray):
            values = self._signals = values.tolist()
        return values

    @property
    def dbm_values(self) -> list[list[float]]:
        return self._as_lists()[0]

    @property
    def dbm_passed(self) -> list[list[float]]:
        return self._as_lists()[1]

    def signal_total(self) -> float:
        """The sum of every signal (non-finite if one is: the tick loop's finite check)."""
        values = self._signals
        return float(values.sum()) if isinstance(values, np.ndarray) else sum(values)

    def signal(self, index: int) -> float:
        """One signal's value, without building the list of all of them."""
        return float(self._signals[index])

    def _as_lists(self) -> tuple[list[list[float]], list[list[float]]]:
        lists = self._lists
        if lists is None:
            lists = self._lists = (
                [x.tolist() if isinstance(x, np.ndarray) else x for x in self._v],
                [x.tolist() if isinstance(x, np.ndarray) else x for x in self._vh],
            )
        return lists

    def _named(self) -> Names:
        if self._names is None:
            raise ValueError("this Evaluation was made without names (use Evaluator.evaluate)")
        return self._names

    @property
    def sbms(self) -> dict[str, SbmView]:
        """Every SBM's value (eq. (5)) and its DBMs' V and V̂ (eqs. (1)-(2)), by name."""
        names = self._named()
        return sbm_views(
            names, self.sbm_values, self.dbm_values, self.dbm_passed, self.sbm, self.dbm
        )

    @property
    def selected(self) -> Selection:
        """The selected SBM's and DBM's names (eq. (4))."""
        return selection(self._named(), self.sbm, self.dbm)

    @property
    def pfs(self) -> dict[str, float]:
        """Every perception filter's and releaser's value, by name."""
        return dict(zip(self._named().signals, self.signals, strict=True))

    def _fields(self) -> tuple[object, ...]:
        return (self.signals, self.sbm_values, self.dbm_values, self.dbm_passed, self.sbm, self.dbm)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Evaluation) and self._fields() == other._fields()

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        names = ("signals", "sbm_values", "dbm_values", "dbm_passed", "sbm", "dbm")
        shown = ", ".join(f"{n}={v!r}" for n, v in zip(names, self._fields(), strict=True))
        return f"Evaluation({shown})"
