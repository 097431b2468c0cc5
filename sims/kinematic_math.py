"""The kinematic arena's two functions with rounding of their own, for one arena and for N.

The single arena (:mod:`ethobt.sims.kinematic`) calls them on floats and the batch
(:mod:`ethobt.sims.kinematic_batch`) on arrays, and both give the same bits, on every
machine, because each is built from IEEE operations alone (``+ - * /``, ``sqrt``, exact
scalings by powers of two), which numpy and Python round alike:

- :func:`hypot` is CPython's ``math.hypot`` of two numbers (``vector_norm`` in
  ``Modules/mathmodule.c``: lossless scaling, Dekker squaring, compensated sum, one
  differential correction of the root), so the single arena keeps ``math.hypot``;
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
from collections.abc import Sequence
from typing import TypeVar, overload

import numpy as np

F = TypeVar("F", float, np.ndarray)

_SPLIT = 134217729.0  # 2**27 + 1: Veltkamp-Dekker splitting
# Cephes atan.c: atan(x) = x + x**3 P(x**2) / Q(x**2) on |x| <= 0.66, Q monic
_P = (-8.750608600031904122785e-1, -1.615753718733365076637e1, -7.500855792314704667340e1,
      -1.228866684490136173410e2, -6.485021904942025371773e1)  # fmt: skip
_Q = (2.485846490142306297962e1, 1.650270098316988542046e2, 4.328810604912902668951e2,
      4.853903996359136964868e2, 1.945506571482613964425e2)  # fmt: skip
_MOREBITS = 6.123233995736765886130e-17  # pi/2 - float(pi/2)
_PIO2, _PIO4, _PI = math.pi / 2, math.pi / 4, math.pi
_PI_LO = 1.2246467991473532e-16  # pi - float(pi)


def _square(v: np.ndarray, hi: np.ndarray, lo: np.ndarray, work: Sequence[np.ndarray]) -> None:
    """``v * v`` exactly, as ``hi + lo`` (Dekker's product; ``vh * vl`` is taken once for the
    two equal cross terms), written into ``hi`` and ``lo``; ``work`` holds two scratch rows.
    In place (``out=``): fresh temporaries for each of its dozen steps cost more than the
    arithmetic on a batch's arrays."""
    vh, vl = work
    np.multiply(v, v, out=hi)
    np.multiply(v, _SPLIT, out=vh)  # c = SPLIT * v
    np.subtract(vh, v, out=vl)  # c - v
    np.subtract(vh, vl, out=vh)  # vh = c - (c - v)
    np.subtract(v, vh, out=vl)  # vl = v - vh
    np.multiply(vh, vh, out=lo)
    np.subtract(lo, hi, out=lo)
    np.multiply(vh, vl, out=vh)  # the cross term
    np.add(lo, vh, out=lo)
    np.add(lo, vh, out=lo)
    np.multiply(vl, vl, out=vl)
    np.add(lo, vl, out=lo)  # ((vh * vh - hi) + cross + cross) + vl * vl


def _norm(ax: np.ndarray, ay: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """CPython's ``vector_norm`` of ``(ax, ay)``, ``0.5 <= max(ax, ay) * scale < 1`` (``ax`` and
    ``ay`` are used up as scratch). Its ``csum = 1.0`` and ``frac = 0.0`` starts are folded in:
    they change at most the sign of a zero ``frac``, which meets ``csum - 1.0 >= 0.25`` or ends
    as ``h + 0.0``, the same bits. The steps, as the comments name them, are
    ``first = 1 + hi1; csum = first + hi2; frac1 = lo1 + lo2; frac2 = ((1 - first) + hi1) +
    ((first - csum) + hi2); h = sqrt(csum - 1 + (frac1 + frac2))``, then one correction."""
    hi1, lo1, hi2, lo2, csum, h, *work = np.empty((8, len(ax)))
    np.multiply(ax, scale, out=ax)
    np.multiply(ay, scale, out=ay)
    _square(ax, hi1, lo1, work)
    _square(ay, hi2, lo2, work)
    first, frac2 = ax, ay
    np.add(hi1, 1.0, out=first)
    np.add(first, hi2, out=csum)
    frac1 = np.add(lo1, lo2, out=lo1)
    np.subtract(1.0, first, out=frac2)
    np.add(frac2, hi1, out=frac2)  # (1 - first) + hi1
    np.subtract(first, csum, out=hi1)
    np.add(hi1, hi2, out=hi1)  # (first - csum) + hi2
    np.add(frac2, hi1, out=frac2)
    np.subtract(csum, 1.0, out=hi1)
    np.add(frac1, frac2, out=hi2)
    np.sqrt(np.add(hi1, hi2, out=hi1), out=h)
    _square(h, hi2, lo2, work)  # h * h as hi2 + lo2
    total = np.subtract(csum, hi2, out=first)
    np.subtract(csum, total, out=hi1)
    np.subtract(hi1, hi2, out=hi1)
    np.add(frac2, hi1, out=frac2)  # frac2 += (csum - total) - hi
    np.subtract(frac1, lo2, out=frac1)  # frac1 -= lo
    x = np.subtract(total, 1.0, out=total)
    np.add(x, np.add(frac1, frac2, out=frac1), out=x)  # total - 1 + (frac1 + frac2)
    np.divide(x, np.multiply(h, 2.0, out=hi1), out=x)
    np.add(h, x, out=h)  # the differential correction
    out: np.ndarray = h / scale
    return out


@overload
def hypot(x: float, y: float) -> float: ...
@overload
def hypot(x: np.ndarray, y: np.ndarray) -> np.ndarray: ...
def hypot(x: F, y: F) -> F:
    """``math.hypot(x, y)``, bit for bit; on arrays element by element."""
    if isinstance(x, float):
        return math.hypot(x, y)
    with np.errstate(all="ignore"):
        out, normal = _hypot_array(x, y)
    if not normal.all():
        odd = np.flatnonzero(~normal)
        out[odd] = [math.hypot(a, b) for a, b in zip(x[odd].tolist(), y[odd].tolist(), strict=True)]
    return out


def _hypot_array(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`hypot` of arrays, and where it holds (elsewhere :func:`math.hypot` is taken)."""
    ax, ay = np.abs(x), np.abs(y)
    top = np.maximum(ax, ay)
    # frexp(top)'s exponent e from the biased exponent E = e + 1022; scale = 2**-e has the
    # biased exponent 2045 - E, normal for 1 <= E <= 2044 (else: zero, subnormal, huge, inf, NaN)
    biased = top.view(np.int64) >> 52
    normal = (biased >= 1) & (biased <= 2044)
    scale = ((2045 - biased) << 52).view(np.float64)
    return _norm(ax, ay, scale), normal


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
