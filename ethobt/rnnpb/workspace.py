"""Memory of the RNNPB training loop: reusable trajectory buffers and cache-sized chunks.

The forward and backward passes of :mod:`ethobt.rnnpb.network` write (L, K, S, ...)
trajectories every iteration; a :class:`Workspace` keeps them between iterations, and
:func:`chunks` splits the K networks so that a chunk's weights stay in a core's L2 cache.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import DTypeLike, NDArray


class Workspace:
    """Reusable big buffers of the training loop: an ensemble keeps its (L, K, S, ...)
    trajectories here instead of allocating them every iteration."""

    def __init__(self) -> None:
        self._buffers: dict[str, NDArray[np.floating]] = {}

    def get(self, name: str, shape: tuple[int, ...], dtype: DTypeLike) -> NDArray[np.floating]:
        """An uninitialised array of this shape, the same one on every call."""
        buf = self._buffers.get(name)
        if buf is None or buf.shape != shape or buf.dtype != np.dtype(dtype):
            buf = np.empty(shape, dtype=dtype)
            self._buffers[name] = buf
        return buf


def buffer(
    work: Workspace | None, name: str, shape: tuple[int, ...], dtype: DTypeLike
) -> NDArray[np.floating]:
    """The workspace's buffer ``name``, or a fresh uninitialised array without a workspace."""
    return np.empty(shape, dtype=dtype) if work is None else work.get(name, shape, dtype)


#: The step loops run over chunks of networks whose weights fit this many bytes, so that a
#: chunk's weights stay in the 2 MiB L2 cache of this machine's cores (measured: the K = 100
#: forward step loop takes 5.5 ms in two chunks of 50, 8.5 ms in one).
CHUNK_BYTES = 1 << 20


def chunks(k: int, bytes_per_network: int) -> list[slice]:
    """Near-equal slices of the K axis with at most about CHUNK_BYTES of weights each."""
    n = min(k, max(1, -(-k * bytes_per_network // CHUNK_BYTES)))
    bounds = [round(i * k / n) for i in range(n + 1)]
    return [slice(lo, hi) for lo, hi in zip(bounds[:-1], bounds[1:], strict=True)]
