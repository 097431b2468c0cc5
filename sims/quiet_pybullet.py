"""pybullet calls without the build banner its C library prints on standard output.

``ethobt run --world bullet --quiet`` should print one line, but pybullet's
``connect`` and ``resetSimulation`` write "pybullet build time: ..." straight to
file descriptor 1; :func:`quietly` runs them with it pointed at the null device.
"""

from __future__ import annotations

import ctypes
import os
import sys
from collections.abc import Callable
from typing import Any


def quietly(call: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """``call(*args, **kwargs)`` with the C library's standard output discarded."""
    sys.stdout.flush()
    saved = os.dup(1)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        result = call(*args, **kwargs)
        ctypes.CDLL(None).fflush(None)  # C stdio may still hold the banner in its buffer
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(null)
    return result
