"""Intervals for the learning benchmarks: Wilson for rates, normal approximation for means."""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence

Z95 = 1.959964


def wilson(successes: int, runs: int) -> tuple[float, float]:
    """95 % Wilson score interval of a success rate."""
    if runs == 0:
        return 0.0, 1.0
    p = successes / runs
    centre = (p + Z95**2 / (2 * runs)) / (1 + Z95**2 / runs)
    half = Z95 * math.sqrt(p * (1 - p) / runs + Z95**2 / (4 * runs**2)) / (1 + Z95**2 / runs)
    return max(0.0, centre - half), min(1.0, centre + half)


def rate_text(successes: int, runs: int) -> str:
    low, high = wilson(successes, runs)
    return f"{successes}/{runs} = {successes / max(1, runs):.1%} (95 % CI {low:.1%}–{high:.1%})"


def mean_ci(values: Sequence[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95 % interval (normal approximation)."""
    mean = statistics.fmean(values)
    if len(values) < 2:
        return mean, math.inf
    return mean, Z95 * statistics.stdev(values) / math.sqrt(len(values))


def mean_text(values: Sequence[float], digits: int = 1) -> str:
    mean, half = mean_ci(values)
    return f"{mean:.{digits}f} ± {half:.{digits}f}"
