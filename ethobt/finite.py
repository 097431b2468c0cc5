"""Finite numbers: the DSL's checks (no NaN or infinity, world-parameter ranges) and, at run
time, naming the value that became NaN in a tick once the tick loop's cheap check fired.

The loop adds up the tick's percepts, internal states and SBM values (eq. (5)) and tests the
one sum with ``math.isnan``: NaN anywhere makes the sum NaN, so a healthy tick pays one sum.
Only when it fires does :func:`nan_error` look for the culprit, in the order a value flows:
percepts, internal states, perception filters and releasers, SBM values.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

from ethobt.errors import NonFiniteValue

if TYPE_CHECKING:
    from ethobt.evaluation import Evaluation
    from ethobt.world import Percepts

#: World parameters by name ending: the range their value must lie in (``>= 0`` or ``> 0``).
PARAM_RANGES = {"_noise": (">=", 0.0), "_drain": (">=", 0.0), "_rate": (">", 0.0)}


def finite_number(value: object) -> object:
    """Refuse NaN and infinity (a pydantic before-validator: it runs before a union type tries,
    and reports, each of its members)."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"must be a finite number, got {value}")
    return value


def check_param(name: str, value: float | bool | str) -> None:
    """A world parameter's range, by its name's ending (``motion_noise >= 0``, ...)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return
    for ending, (op, bound) in PARAM_RANGES.items():
        if name.endswith(ending) and not (value >= bound if op == ">=" else value > bound):
            raise ValueError(f"world parameter '{name}' must be {op} {bound:g}, got {value:g}")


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
