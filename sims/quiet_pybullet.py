"""pybullet without the build banner its C library prints on standard output.

``ethobt run --world bullet --quiet`` should print one line, but pybullet's
first ``connect`` writes "pybullet build time: ..." straight to file descriptor
1; :func:`connect` runs it with that descriptor pointed at the null device.
"""

from __future__ import annotations

import ctypes
import os
import sys

import pybullet as pb


def connect(mode: int) -> int:
    """``pybullet.connect(mode)`` with its banner silenced; returns the client id."""
    sys.stdout.flush()
    saved = os.dup(1)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        client = int(pb.connect(mode))
        ctypes.CDLL(None).fflush(None)  # C stdio may still hold the banner in its buffer
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(null)
    return client
