"""pybullet calls without the build banner its C library prints.

``ethobt run --world bullet --quiet`` should print one line, but pybullet's
``connect`` and ``resetSimulation`` write "pybullet build time: ..." straight to
the process's standard streams; :func:`quietly` runs them with file descriptors
1 and 2 pointed at the null device.
"""

from __future__ import annotations

import ctypes
import importlib
import os
import sys
from collections.abc import Callable
from types import ModuleType
from typing import ParamSpec, TypeVar

P = ParamSpec("P")
R = TypeVar("R")


def quietly(call: Callable[P, R], *args: P.args, **kwargs: P.kwargs) -> R:
    """``call(*args, **kwargs)`` with the C library's standard output and error discarded."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        result = call(*args, **kwargs)
        ctypes.CDLL(None).fflush(None)  # C stdio may still hold the banner in its buffer
    finally:
        for fd, copy in enumerate(saved, start=1):
            os.dup2(copy, fd)
            os.close(copy)
        os.close(null)
    return result


#: pybullet itself, imported quietly (the banner may come at import time too).
pb: ModuleType = quietly(importlib.import_module, "pybullet")
