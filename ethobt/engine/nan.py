"""Naming the value that became NaN or infinite in a tick, once the tick loop's cheap check fired.

The loop adds up the tick's internal states (drives), PF and releaser values and SBM values
(eqs. (1)-(5)) and tests the one sum with ``math.isfinite``, and the sum of the percepts with
``math.isnan``: NaN or an infinity anywhere makes its sum non-finite (``inf - inf`` too, e.g.
two ``hypot`` overflows of opposite sign), so a healthy tick pays two sums. Only when one fires
does :func:`nan_error` look for the culprit, in the order a value flows: percepts (NaN only: a
world may report an infinite distance), internal states, perception filters and releasers, SBM
values. A sum that overflowed although every value is finite is no error (None).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from ethobt.base.errors import NonFiniteValue
from ethobt.dsl.world import Percepts, PerceptVector
from ethobt.engine.values import Evaluation


def percept_total(percepts: Percepts) -> float:
    """The sum of the percepts (NaN if one is), read from a vector's list where there is one:
    a mapping's ``values()`` costs a lookup per percept (about 10 us a tick for 21)."""
    values = percepts.as_list() if isinstance(percepts, PerceptVector) else percepts.values()
    return sum(values)


def _nan(value: object) -> bool:
    return isinstance(value, float | int) and math.isnan(value)


def _bad(value: object) -> bool:
    return isinstance(value, float | int) and not math.isfinite(value)


def nan_error(
    tick: int,
    percepts: Percepts,
    levels: Mapping[str, float],
    ev: Evaluation,
    signal_names: Sequence[str],
    sbm_names: Sequence[str],
) -> NonFiniteValue | None:
    """The error naming the first non-finite value of this tick (a NaN percept, a drive, a
    PF/releaser or an SBM value), or None when there is none (a finite sum overflowed)."""
    for name, value in percepts.items():
        if _nan(value):
            return NonFiniteValue(f"percept '{name}'", tick, float(value))
    for name, value in levels.items():
        if _bad(value):
            return NonFiniteValue(f"internal state '{name}'", tick, float(value))
    for name, value in zip(signal_names, ev.signals, strict=False):
        if _bad(value):
            return NonFiniteValue(f"expression '{name}'", tick, float(value))
    for name, value in zip(sbm_names, ev.sbm_values, strict=False):
        if _bad(value):
            return NonFiniteValue(f"value of SBM '{name}' (eq. (5))", tick, float(value))
    return None
