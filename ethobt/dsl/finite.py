"""Finite numbers: the DSL's checks (no NaN or infinity, world-parameter ranges).

At run time, :mod:`ethobt.engine.nan` names the value that became NaN in a tick."""

from __future__ import annotations

import math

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
