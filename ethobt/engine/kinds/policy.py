"""The ``policy`` action-pattern kind: a table from encoded state to primitive, e.g. learned
by SPRL (Fig. 6 of the ASM paper)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

from pydantic import Field

from ethobt.dsl.registry import Action, BuildContext, Encoder, PatternKind
from ethobt.dsl.spec import EncoderName, PatternSpec, PrimitiveName, Strict
from ethobt.dsl.world import Percepts


class PolicySpec(Strict):
    """A learned or hand-written table from encoded state to primitive."""

    state: EncoderName = Field(description="name of a state encoder")
    table: dict[str, PrimitiveName] = Field(default_factory=dict)
    default: PrimitiveName | None = Field(None, description="primitive for states not in the table")
    unseen: Literal["nearest", "default"] = Field(
        "nearest",
        description="a state not in the table takes the action of the nearest state that is "
        "(L1 distance of bin indices), or 'default'",
    )


class PolicyPattern(PatternSpec):
    """``policy``: the table's primitive for the encoded state (e.g. learned by SPRL)."""

    policy: PolicySpec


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


def _build(name: str, ap: PolicyPattern, ctx: BuildContext) -> PolicyAP:
    pol = ap.policy
    return PolicyAP(
        name, ctx.encoders[pol.state], dict(pol.table), pol.default, dict(ap.reduces), pol.unseen
    )


POLICY = PatternKind(
    "policy",
    "a table from a state encoder's state to a primitive (e.g. learned by SPRL)",
    PolicyPattern,
    _build,
    examples={
        PolicyPattern: "learned: {policy: {state: fig11, default: MOVE_F}}",
        PolicySpec: 'policy: {state: fig11, table: {"0,1,2,0": MOVE_FFL}, default: TURN_L}',
    },
    notes={
        "PolicyPattern.policy": "the state encoder and table",
        "PolicySpec.table": "encoded state (`i,j,...` bin indices) -> primitive",
    },
)
