"""Action patterns (APs): each yields one action per tick; this module builds a task's.

Every kind is declared once, in its own file, and found through the registry
(:mod:`ethobt.dsl.registry`): the built-in ``repeat``, ``rules`` and ``policy`` in
:mod:`ethobt.engine.kinds`, ``rnnpb`` in the rnnpb plug-in, and any a user installs. An AP that
``reduces`` internal states is consummatory (Sec. 2.3 of the ASM paper).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping, Sequence
from pathlib import Path

from ethobt.base.errors import EthobtError
from ethobt.dsl.expr.compiler import Expression, compile_expression
from ethobt.dsl.registry import ActionPattern, BuildContext
from ethobt.dsl.spec import StateFeature, Task, pattern_kind
from ethobt.dsl.world import PerceptLayout, Percepts, PerceptVector


class KnownStates(PerceptVector):
    """Percepts whose encodings a batch already made: ``states[key][column]`` is what the
    :class:`StateEncoder` whose ``key`` that is gives for them (a lane of batched experiments,
    ethobt/learning/batch_states.py), so :meth:`StateEncoder.encode` reads it instead of
    evaluating its features again.

    ``values`` is the list of percepts, or a function that makes it: a lane hands every
    hooked agent its percepts each tick, and most hooks read only the encoded state, so the
    list is made on the first read of a percept.
    """

    __slots__ = ("states", "column", "_source")

    def __init__(
        self,
        layout: PerceptLayout,
        values: list[float | bool] | Callable[[], list[float | bool]],
        states: Mapping[Hashable, Sequence[str]],
        column: int,
    ) -> None:
        if isinstance(values, list):
            if len(values) != len(layout.names):
                raise ValueError(f"{len(values)} percept values for a layout of {len(layout)}")
            self._list, self._source = values, None
        else:
            self._list, self._source = None, values
        self.layout, self._array = layout, None
        self.states = states
        self.column = column

    @property
    def data(self) -> list[float | bool]:  # type: ignore[override]
        return self.as_list()

    def as_list(self) -> list[float | bool]:
        values = self._list
        if values is None:
            assert self._source is not None
            values = self._list = self._source()
            self._source = None
        return values


class StateEncoder:
    """Named discretiser: each feature's bin index, joined as ``"i,j,..."`` (e.g. Fig. 11)."""

    def __init__(self, name: str, features: Sequence[StateFeature]):
        self.name = name
        self._features = [(compile_expression(f.value), tuple(f.bins)) for f in features]
        #: what the encoding depends on: encoders with equal keys encode alike (a string, whose
        #: hash Python keeps: ``encode`` looks it up every tick in a lane)
        self.key: Hashable = repr(tuple((f.value, tuple(f.bins)) for f in features))

    @property
    def features(self) -> list[tuple[Expression, tuple[float, ...]]]:
        """Each feature's compiled expression and bin edges."""
        return self._features

    @property
    def shape(self) -> tuple[int, ...]:
        """Number of bins per feature (edges + 1)."""
        return tuple(len(bins) + 1 for _, bins in self._features)

    def indices(self, percepts: Percepts) -> tuple[int, ...]:
        out = []
        for expr, bins in self._features:
            x = expr(percepts)
            out.append(sum(1 for edge in bins if x >= edge))
        return tuple(out)

    def encode(self, percepts: Percepts) -> str:
        if isinstance(percepts, KnownStates):
            known = percepts.states.get(self.key)
            if known is not None:
                return known[percepts.column]
        return ",".join(map(str, self.indices(percepts)))


class PatternNotAvailable(EthobtError, RuntimeError):
    """An action-pattern kind whose implementation cannot be loaded here."""


def build_patterns(
    task: Task, encoders: Mapping[str, StateEncoder], base_dir: Path
) -> dict[str, ActionPattern]:
    """Compile every AP of a validated task (names already checked by checks.check_references)."""
    ctx = BuildContext(task.primitive_table(), encoders, base_dir)
    aps = task.action_patterns
    return {name: pattern_kind(ap).build(name, ap, ctx) for name, ap in aps.items()}
