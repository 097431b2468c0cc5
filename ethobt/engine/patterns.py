"""Action patterns (APs): each yields one primitive action per tick.

The built-in kinds, registered in :mod:`ethobt.dsl.registry`: ``repeat`` (a cyclic sequence),
``rules`` (first matching ``if`` wins), ``policy`` (state encoder + table, e.g. learned by
SPRL) and ``rnnpb`` (an imitated movement, RNNPB paper eqs. (1)-(2) and (11)). An AP that
``reduces`` internal states is consummatory (Sec. 2.3 of the ASM paper).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ethobt.base.errors import EthobtError
from ethobt.dsl.expr.compiler import Expression, compile_expression
from ethobt.dsl.registry import (
    Action,
    ActionPattern,
    BuildContext,
    Encoder,
    Loc,
    PatternKind,
    Reference,
)
from ethobt.dsl.spec import (
    PolicyPattern,
    RepeatPattern,
    RulesPattern,
    StateFeature,
    Task,
    pattern_kind,
)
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


@dataclass
class RepeatAP:
    name: str
    sequence: tuple[str, ...]
    reduces: Mapping[str, float] = field(default_factory=dict)
    _next: int = 0

    def reset(self) -> None:
        self._next = 0

    def step(self, percepts: Percepts) -> Action:
        prim = self.sequence[self._next]
        self._next = (self._next + 1) % len(self.sequence)
        return prim


@dataclass
class RulesAP:
    name: str
    rules: tuple[tuple[Expression | None, str], ...]
    reduces: Mapping[str, float] = field(default_factory=dict)

    def reset(self) -> None:
        pass

    def step(self, percepts: Percepts) -> Action:
        for condition, prim in self.rules:
            if condition is None or condition(percepts) > 0.0:
                return prim
        return None


@dataclass
class PolicyAP:
    """A table from encoded state to primitive, e.g. learned by SPRL.

    A state the table lacks (one no trial visited) takes, with ``unseen="nearest"``, the
    action of the nearest state in the table: least L1 distance between bin indices, ties to
    the action most of the nearest states take, then to table order (docs/learning.md).
    """

    name: str
    encoder: Encoder
    table: Mapping[str, str]
    default: str | None
    reduces: Mapping[str, float] = field(default_factory=dict)
    unseen: str = "nearest"
    _resolved: dict[str, str | None] = field(default_factory=dict, repr=False)

    def reset(self) -> None:
        pass

    def step(self, percepts: Percepts) -> Action:
        state = self.encoder.encode(percepts)
        action = self.table.get(state)
        if action is not None:
            return action
        if state not in self._resolved:
            self._resolved[state] = self._nearest(state)
        return self._resolved[state]

    def _nearest(self, state: str) -> str | None:
        if self.unseen != "nearest" or not self.table:
            return self.default
        here = [int(i) for i in state.split(",")]
        best: list[str] = []
        least = None
        for key, action in self.table.items():
            d = sum(abs(int(i) - j) for i, j in zip(key.split(","), here, strict=False))
            if least is None or d < least:
                least, best = d, [action]
            elif d == least:
                best.append(action)
        return max(best, key=lambda a: (best.count(a), -best.index(a)))


class PatternNotAvailable(EthobtError, RuntimeError):
    """An action-pattern kind whose implementation cannot be loaded here."""


def _repeat(name: str, ap: RepeatPattern, ctx: BuildContext) -> ActionPattern:
    return RepeatAP(name, tuple(ap.repeat), dict(ap.reduces))


def _rules(name: str, ap: RulesPattern, ctx: BuildContext) -> ActionPattern:
    rules = tuple(
        (None if r.condition is None else compile_expression(r.condition), r.do) for r in ap.rules
    )
    return RulesAP(name, rules, dict(ap.reduces))


def _policy(name: str, ap: PolicyPattern, ctx: BuildContext) -> ActionPattern:
    pol = ap.policy
    return PolicyAP(
        name, ctx.encoders[pol.state], dict(pol.table), pol.default, dict(ap.reduces), pol.unseen
    )


def _repeat_refs(ap: RepeatPattern) -> Iterator[Reference]:
    for j, prim in enumerate(ap.repeat):
        yield Reference(("repeat", j), prim, "primitive")


def _rules_refs(ap: RulesPattern) -> Iterator[Reference]:
    for j, rule in enumerate(ap.rules):
        yield Reference(("rules", j, "do"), rule.do, "primitive")


def _rules_expressions(ap: RulesPattern) -> Iterator[tuple[Loc, str | float | bool]]:
    for j, rule in enumerate(ap.rules):
        if rule.condition is not None:
            yield ("rules", j, "if"), rule.condition


def _policy_refs(ap: PolicyPattern) -> Iterator[Reference]:
    pol = ap.policy
    yield Reference(("policy", "state"), pol.state, "state encoder")
    if pol.default is not None:
        yield Reference(("policy", "default"), pol.default, "primitive")
    for key, prim in pol.table.items():
        yield Reference(("policy", "table", key), prim, "primitive")


#: The built-in kinds, registered as a plug-in's are: ``ethobt.patterns`` entry points
#: (pyproject.toml). The ``rnnpb`` kind is the rnnpb plug-in's (:mod:`ethobt.rnnpb.kind`).
REPEAT = PatternKind(
    "repeat", "a cyclic sequence of primitives", RepeatPattern, _repeat, _repeat_refs
)
RULES = PatternKind(
    "rules",
    "the first rule whose `if` holds gives the primitive (no `if`: always)",
    RulesPattern,
    _rules,
    _rules_refs,
    _rules_expressions,
)
POLICY = PatternKind(
    "policy",
    "a table from a state encoder's state to a primitive (e.g. learned by SPRL)",
    PolicyPattern,
    _policy,
    _policy_refs,
)


def build_patterns(
    task: Task, encoders: Mapping[str, StateEncoder], base_dir: Path
) -> dict[str, ActionPattern]:
    """Compile every AP of a validated task (names already checked by checks.check_references)."""
    ctx = BuildContext(task.primitive_table(), encoders, base_dir)
    aps = task.action_patterns
    return {name: pattern_kind(ap).build(name, ap, ctx) for name, ap in aps.items()}
