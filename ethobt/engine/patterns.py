"""Action patterns (APs): each yields one action per tick; this module builds a task's.

Every kind is declared once, in its own file, and found through the registry
(:mod:`ethobt.dsl.registry`): the built-in ``repeat``, ``rules`` and ``policy`` in
:mod:`ethobt.engine.kinds`, ``rnnpb`` in the rnnpb plug-in, and any a user installs. An AP that
``reduces`` internal states is consummatory (Sec. 2.3 of the ASM paper).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from ethobt.base.errors import EthobtError
from ethobt.dsl.expr.compiler import compile_expression
from ethobt.dsl.registry import ActionPattern, BuildContext
from ethobt.dsl.spec import StateFeature, Task, pattern_kind
from ethobt.dsl.world import Percepts


class StateEncoder:
    """Named discretiser: each feature's bin index, joined as ``"i,j,..."`` (e.g. Fig. 11)."""

    def __init__(self, name: str, features: Sequence[StateFeature]):
        self.name = name
        self._features = [(compile_expression(f.value), tuple(f.bins)) for f in features]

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
