"""The compiled step kernel: the RNNPB step loops of eqs. (1)-(2) and (5)-(8) in C.

``network.forward`` and ``network.backward`` run their per-step loops either in numpy
(``kernel="numpy"``, the reference, bitwise reproducible across machines with the same
numpy) or here (``kernel="compiled"``). The compiled loops keep each network's weights in
the L1 cache for all its steps, fuse product, bias and nonlinearity, and replace ``np.tanh``
by a rational approximation (:data:`RATIONAL_TANH_P`, :data:`RATIONAL_TANH_Q`, max abs
error 3.3e-7 in float32): the same equations with float32 rounding that differs from numpy's
in the last bits. The module is built by ``pip install`` where a C compiler exists and is
skipped where none does (setup.py, ``optional=True``); :func:`available` tells which.
Choices and measurements: docs/reproduction-rnnpb.md, "The compiled step kernel".
"""

from __future__ import annotations

import ctypes
import importlib.util
from functools import cache

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.floating]

#: The step loops a training run may use.
KERNELS = ("numpy", "compiled")

#: tanh(x) ~ x P(x^2) / Q(x^2) on [-9, 9] (clamped outside; tanh(9) rounds to 1 in float32):
#: our weighted least-squares fit (Sanathanan-Koerner iteration) on relative error, in
#: increasing powers of x^2, also written out in _stepkernel.c.
RATIONAL_TANH_P = (
    0.9999999832248366,
    0.133924257300069,
    0.003509125958462494,
    2.0831808718114846e-05,
    1.3663212783399104e-08,
)
RATIONAL_TANH_Q = (
    1.0,
    0.4672574437838305,
    0.025928489216891493,
    0.0003307772182938515,
    7.902856911726208e-07,
)

#: Weight columns are padded with zeros to a multiple of this (two AVX vectors of floats).
BLOCK = 16


def rational_tanh(x: Array) -> Array:
    """The kernel's tanh approximation in numpy, for tests and documentation."""
    x = np.clip(x, -9.0, 9.0)
    z = x * x
    p = np.polyval(RATIONAL_TANH_P[::-1], z)
    q = np.polyval(RATIONAL_TANH_Q[::-1], z)
    out: Array = np.clip(x * p / q, -1.0, 1.0)
    return out


class KernelUnavailable(RuntimeError):
    """The compiled kernel was asked for but not built (no C compiler at install time)."""


@cache
def _library() -> ctypes.CDLL | None:
    spec = importlib.util.find_spec("ethobt.rnnpb._stepkernel")
    if spec is None or spec.origin is None:
        return None
    lib = ctypes.CDLL(spec.origin)
    ints = [ctypes.c_int] * 8
    lib.rnnpb_forward.argtypes = [*ints, *[ctypes.c_void_p] * 7]
    lib.rnnpb_backward.argtypes = [*ints, *[ctypes.c_void_p] * 7]
    lib.rnnpb_forward.restype = lib.rnnpb_backward.restype = None
    lib.rnnpb_allow_simd.argtypes = [ctypes.c_int]
    lib.rnnpb_simd.restype = ctypes.c_int
    return lib


def available() -> bool:
    """Whether ``pip install`` built the compiled kernel on this machine."""
    return _library() is not None


def check(kernel: str) -> None:
    """Raise ValueError for an unknown kernel and KernelUnavailable for a missing one."""
    if kernel not in KERNELS:
        raise ValueError(f"unknown kernel {kernel!r}; choose one of {', '.join(KERNELS)}")
    if kernel == "compiled" and not available():
        raise KernelUnavailable(
            "the compiled RNNPB kernel is not built here (no C compiler when ethobt was "
            "installed); install a C compiler and reinstall, or use --kernel numpy"
        )


def simd(allow: bool | None = None) -> bool:
    """Whether the AVX2 + FMA copy of the loops runs (else the generic C copy); ``allow``
    False forbids it, e.g. to compare the two (tests/test_rnnpb_kernel.py)."""
    lib = _lib()
    if allow is not None:
        lib.rnnpb_allow_simd(int(allow))
    return bool(lib.rnnpb_simd())


def _lib() -> ctypes.CDLL:
    check("compiled")
    lib = _library()
    assert lib is not None
    return lib


def padded(a: Array) -> Array:
    """``a`` with its last axis padded by zero columns to a multiple of :data:`BLOCK`."""
    n = a.shape[-1]
    out = np.zeros((*a.shape[:-1], -(-n // BLOCK) * BLOCK), dtype=np.float32)
    out[..., :n] = a
    return out


def _ptr(a: Array) -> int:
    if not (a.dtype == np.float32 and a.flags.c_contiguous):
        raise ValueError("the compiled kernel takes C-contiguous float32 arrays")
    return int(a.ctypes.data)


def forward_steps(
    w_in: Array,
    bias_h: Array,
    w_out: Array,
    bias_o: Array,
    t_out: Array,
    t_hid: Array,
    io: int,
    t_in: Array | None = None,
) -> None:
    """Steps 1..L-1 of eqs. (1)-(2) in place, as ``network.forward``'s numpy loop does.

    w_in (K, n_out, H) and w_out (K, H, n_out) are the quarter weights, bias_h (K, S, H)
    and bias_o (K, S, n_out) the folded biases; t_out (L, K, S, n_out) holds step 0.
    With t_in the joint inputs are forced (its joint columns are already filled)."""
    length, k, n_seq, n_out = t_out.shape
    hidden = t_hid.shape[-1]
    wi, bh, wo, bo = padded(w_in), padded(bias_h), padded(w_out), padded(bias_o)
    _lib().rnnpb_forward(
        *(k, length, n_seq, n_out, hidden, io, wo.shape[-1], wi.shape[-1]),
        *(_ptr(wi), _ptr(bh), _ptr(wo), _ptr(bo), _ptr(t_out), _ptr(t_hid)),
        None if t_in is None else _ptr(t_in),
    )


def backward_steps(
    back_in: Array,
    back_out: Array,
    err: Array,
    t_out: Array,
    t_hid: Array,
    d_out: Array,
    d_hid: Array,
) -> None:
    """The deltas of eqs. (5)-(8) into d_out (L-1, K, S, n_out) and d_hid (L-1, K, S, H),
    as ``network.backward``'s numpy loop computes them (negated, with the 1/4 folded in).

    back_in (K, H, n_out) and back_out (K, n_out, H) are the quarter weights, err
    (L-1, K, S, n_io) the injected output errors, t_out and t_hid the forward pass."""
    length, k, n_seq, n_out = t_out.shape
    hidden, io = t_hid.shape[-1], err.shape[-1]
    bi, bo = padded(back_in), padded(back_out)
    _lib().rnnpb_backward(
        *(k, length, n_seq, n_out, hidden, io, bi.shape[-1], bo.shape[-1]),
        *(_ptr(bi), _ptr(bo), _ptr(err), _ptr(t_out), _ptr(t_hid), _ptr(d_out), _ptr(d_hid)),
    )
