"""The ``rules`` action-pattern kind: the first rule whose ``if`` holds gives the primitive."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from pydantic import Field

from ethobt.dsl.expr.compiler import Expression, compile_expression
from ethobt.dsl.registry import Action, BuildContext, PatternKind
from ethobt.dsl.spec import Expr, PatternSpec, PrimitiveName, Strict
from ethobt.dsl.world import Percepts


class RuleSpec(Strict):
    """One rule of a ``rules`` action pattern: the first matching rule wins."""

    condition: Expr | None = Field(None, alias="if")
    do: PrimitiveName


class RulesPattern(PatternSpec):
    """``rules``: the first rule whose ``if`` holds (or that has none) gives the primitive."""

    rules: list[RuleSpec] = Field(min_length=1)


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


def _build(name: str, ap: RulesPattern, ctx: BuildContext) -> RulesAP:
    rules = tuple(
        (None if r.condition is None else compile_expression(r.condition), r.do) for r in ap.rules
    )
    return RulesAP(name, rules, dict(ap.reduces))


RULES = PatternKind(
    "rules",
    "the first rule whose `if` holds gives the primitive (no `if`: always)",
    RulesPattern,
    _build,
    examples={
        RulesPattern: 'steer: {rules: [{if: "target.bearing > 5", do: MOVE_FL}, {do: MOVE_F}]}',
        RuleSpec: '- {if: "target.bearing > 5", do: MOVE_FL}',
    },
    notes={
        "RulesPattern.rules": "the rules, first match wins",
        "RuleSpec.if": "condition; the rule applies when it is positive (no `if`: always)",
        "RuleSpec.do": "the primitive",
    },
)
