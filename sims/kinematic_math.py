"""The kinematic arena's two functions with rounding of their own, for one arena and for N.

The single arena (:mod:`ethobt.sims.kinematic`) calls them on floats and the batch
(:mod:`ethobt.sims.kinematic_batch`) on arrays, and both give the same bits, on every
machine, because each is built from IEEE operations alone (``+ - * /`` and ``sqrt``), which
numpy and Python round alike:

- :func:`hypot` is ``sqrt(x * x + y * y)``: four correctly rounded IEEE operations, so
  floats and arrays give the same bits; ``math.hypot`` (CPython's ``vector_norm``) is
  correctly rounded in more cases, but numpy can mirror it only with about seventy
  operations per element (docs/scaling.md gives the measured differences and their
  effect on the shipped tasks);
- :func:`atan2` replaces ``math.atan2`` (the C library's), which numpy cannot mirror:
  ``np.arctan2`` rounds differently on 7 % of inputs here, and differently again on a
  machine without AVX-512. It is Cephes' ``atan`` on ``min/max`` in [0, 1] with the
  quadrant put back, within 2 ulp of ``math.atan2`` (docs/scaling.md gives the measured
  differences and their effect on the shipped tasks).

``sin``/``cos`` are not here: ``np.sin``/``np.cos`` gave ``math``'s bits on 10 million
inputs, and the batch's test checks every shipped task bit for bit.
"""

from __future__ import annotations

import math
from typing import TypeVar, overload

import numpy as np

F = TypeVar("F", float, np.ndarray)

# Cephes atan.c: atan(x) = x + x**3 P(x**2) / Q(x**2) on |x| <= 0.66, Q monic
_P = (-8.750608600031904122785e-1, -1.615753718733365076637e1, -7.500855792314704667340e1,
      -1.228866684490136173410e2, -6.485021904942025371773e1)  # fmt: skip
_Q = (2.485846490142306297962e1, 1.650270098316988542046e2, 4.328810604912902668951e2,
      4.853903996359136964868e2, 1.945506571482613964425e2)  # fmt: skip
_MOREBITS = 6.123233995736765886130e-17  # pi/2 - float(pi/2)
_PIO2, _PIO4, _PI = math.pi / 2, math.pi / 4, math.pi
_PI_LO = 1.2246467991473532e-16  # pi - float(pi)


@overload
def hypot(x: float, y: float) -> float: ...
@overload
def hypot(x: np.ndarray, y: np.ndarray) -> np.ndarray: ...
def hypot(x: F, y: F) -> F:
    """The length of ``(x, y)`` as ``sqrt(x * x + y * y)``, the same bits for floats and,
    element by element, for arrays; within 1 ulp of ``math.hypot`` for an arena's distances
    (it overflows where ``x * x`` does, from about 1.3e154, which no arena reaches)."""
    if isinstance(x, float):
        return math.sqrt(x * x + y * y)
    with np.errstate(all="ignore"):
        out: np.ndarray = np.sqrt(x * x + y * y)
    return out


def _rational(u: F) -> F:
    """Cephes' atan(u) for |u| <= 0.66: ``u + u * z P(z) / Q(z)``, ``z = u * u``."""
    z = u * u
    p = (((_P[0] * z + _P[1]) * z + _P[2]) * z + _P[3]) * z + _P[4]
    q = ((((z + _Q[0]) * z + _Q[1]) * z + _Q[2]) * z + _Q[3]) * z + _Q[4]
    return u * (z * p / q) + u  # type: ignore[no-any-return]


@overload
def atan2(y: float, x: float) -> float: ...
@overload
def atan2(y: np.ndarray, x: np.ndarray) -> np.ndarray: ...
def atan2(y: F, x: F) -> F:
    """The angle of ``(x, y)`` in radians, in [-pi, pi], within 2 ulp of ``math.atan2``;
    the same bits for floats and, element by element, for arrays."""
    if isinstance(x, float):
        if not (math.isfinite(x) and math.isfinite(y)):
            return math.atan2(y, x)
        if y == 0.0:  # +-0 or +-pi, exact
            return math.copysign(_PI if math.copysign(1.0, x) < 0.0 else 0.0, y)
        return _atan2_float(y, x)
    with np.errstate(all="ignore"):
        out: np.ndarray = _atan2_array(y, x)
    plain = np.isfinite(x) & np.isfinite(y) & (y != 0.0)
    if plain.all():
        return out
    zero = np.flatnonzero(y == 0.0)  # +-0 or +-pi, exact
    out[zero] = np.copysign(np.where(np.signbit(x[zero]), _PI, 0.0), y[zero])
    odd = np.flatnonzero(~(np.isfinite(x) & np.isfinite(y)))
    out[odd] = [math.atan2(a, b) for a, b in zip(y[odd].tolist(), x[odd].tolist(), strict=True)]
    return out


def _atan2_float(y: float, x: float) -> float:
    """:func:`atan2` of two floats, ``y`` not zero: atan of ``min / max`` in [0, 1] (reduced
    at 0.66 as Cephes does), then the octant and the quadrant put back."""
    ax, ay = abs(x), abs(y)
    steep = ay > ax
    t = ax / ay if steep else ay / ax
    if t > 0.66:
        a = _PIO4 + (_rational((t - 1.0) / (t + 1.0)) + 0.5 * _MOREBITS)
    else:
        a = 0.0 + _rational(t)
    if steep:
        a = (_PIO2 - a) + _MOREBITS
    if x < 0.0:
        a = (_PI - a) + _PI_LO
    return -a if y < 0.0 else a


def _atan2_array(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """:func:`_atan2_float` element by element for finite ``y != 0``: the same operations,
    branches as masks (one rational for both ranges of ``t``; ``0.0 + r`` is ``r`` for
    ``r >= +0``, and ``copysign`` is the sign flip of ``a >= 0``)."""
    ax, ay = np.abs(x), np.abs(y)
    t = np.minimum(ax, ay) / np.maximum(ax, ay)
    big = t > 0.66
    r = _rational_array(np.where(big, (t - 1.0) / (t + 1.0), t))
    a = np.where(big, _PIO4 + (r + 0.5 * _MOREBITS), r)
    a = np.where(ay > ax, (_PIO2 - a) + _MOREBITS, a)
    a = np.where(x < 0.0, (_PI - a) + _PI_LO, a)
    out: np.ndarray = np.copysign(a, y, out=a)
    return out


def _rational_array(u: np.ndarray) -> np.ndarray:
    """:func:`_rational` of an array, in place: a new array holds the result."""
    z = u * u
    p = np.multiply(z, _P[0])
    for c in _P[1:-1]:
        np.multiply(np.add(p, c, out=p), z, out=p)
    np.add(p, _P[-1], out=p)
    q = np.add(z, _Q[0])
    for c in _Q[1:]:
        np.multiply(q, z, out=q)
        np.add(q, c, out=q)
    np.multiply(p, z, out=p)
    np.divide(p, q, out=p)
    np.multiply(p, u, out=p)
    out: np.ndarray = np.add(p, u, out=p)  # u * (z * p / q) + u
    return out
