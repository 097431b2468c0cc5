"""Finite numbers: the DSL's check that no number is NaN or infinite.

At run time, :mod:`ethobt.engine.nan` names the value that became NaN in a tick."""

from __future__ import annotations

import math


def finite_number(value: object) -> object:
    """Refuse NaN and infinity (a pydantic before-validator: it runs before a union type tries,
    and reports, each of its members)."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"must be a finite number, got {value}")
    return value
