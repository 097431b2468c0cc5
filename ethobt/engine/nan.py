"""Naming the value that became NaN in a tick, once the tick loop's cheap check fired.

The loop adds up the tick's percepts, internal states and SBM values (eq. (5)) and tests the
one sum with ``math.isnan``: NaN anywhere makes the sum NaN, so a healthy tick pays one sum.
Only when it fires does :func:`nan_error` look for the culprit, in the order a value flows:
percepts, internal states, perception filters and releasers, SBM values.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from ethobt.base.errors import NonFiniteValue
from ethobt.dsl.world import Percepts
from ethobt.engine.values import Evaluation


def _nan(value: object) -> bool:
    return isinstance(value, float | int) and math.isnan(value)


def nan_error(
    tick: int,
    percepts: Percepts,
    levels: Mapping[str, float],
    ev: Evaluation,
    signal_names: Sequence[str],
    sbm_names: Sequence[str],
) -> NonFiniteValue:
    """The error naming the first NaN of this tick (percept, drive, PF/releaser or SBM)."""
    for name, value in percepts.items():
        if _nan(value):
            return NonFiniteValue(f"percept '{name}'", tick, float(value))
    for name, value in levels.items():
        if _nan(value):
            return NonFiniteValue(f"internal state '{name}'", tick, float(value))
    for name, value in zip(signal_names, ev.signals, strict=False):
        if _nan(value):
            return NonFiniteValue(f"expression '{name}'", tick, float(value))
    for name, value in zip(sbm_names, ev.sbm_values, strict=False):
        if _nan(value):
            return NonFiniteValue(f"value of SBM '{name}' (eq. (5))", tick, float(value))
    return NonFiniteValue("a value of the tick", tick, math.nan)
