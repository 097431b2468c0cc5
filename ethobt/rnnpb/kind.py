"""The ``rnnpb`` action-pattern kind, registered through the ``ethobt.patterns`` entry point.

Light on purpose: the network and its model files load only when a task's pattern is built.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ethobt.dsl.registry import ActionPattern, BuildContext, PatternKind
from ethobt.dsl.spec import RnnpbPattern
from ethobt.engine.patterns import PatternNotAvailable


def _rnnpb(name: str, ap: RnnpbPattern, ctx: BuildContext) -> ActionPattern:
    try:
        from ethobt.rnnpb.pattern import RnnpbActionPattern
    except ImportError as err:
        raise PatternNotAvailable(
            f"action pattern '{name}': the rnnpb kind is not available ({err})"
        ) from None
    spec = ap.rnnpb
    generator: Any = RnnpbActionPattern(
        model=ctx.base_dir / spec.model,
        pb=spec.pb,
        demo=None if spec.demo is None else ctx.base_dir / spec.demo,
        blend=spec.blend,
    )
    generator.name = name
    generator.reduces = dict(ap.reduces)
    pattern: ActionPattern = generator
    return pattern


def _rnnpb_joints(ap: RnnpbPattern, base_dir: Path) -> int | None:
    """The model's joint count (its input/output size). The pattern is built, so that a bad
    model, demonstration or PB is an error of ``validate``, not of the run."""
    built: Any = _rnnpb("", ap, BuildContext({}, {}, base_dir))
    return int(built.model.sizes.n_io)


RNNPB = PatternKind(
    "rnnpb",
    "an imitated movement of an RNNPB network on a joint world (RNNPB paper eq. (11))",
    RnnpbPattern,
    _rnnpb,
    joints=_rnnpb_joints,
)
