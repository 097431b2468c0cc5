"""The batched arena's ``hypot`` and ``atan2`` on arrays against their single-world bits.

``sims/kinematic_math.py``'s array ``hypot`` and ``atan2`` must give the bits of its float
``hypot`` and ``atan2`` (which the single world calls), element by element. Beside that it
counts how often, and by how many ulp, the arena's ``hypot`` differs from ``math.hypot`` on
arena-sized pairs (|x|, |y| < 3 m), for docs/scaling.md.
This draws N random pairs (a quarter arena-sized, a quarter over every exponent, some with
``|x| == |y|``, the rest as tests/test_batch.py draws them) plus every pair of 22 edge values
(zeros, subnormals, the largest floats, infinities, NaN) and counts the differences.

Run: ``python benchmarks/arena_math_bits.py [N]`` (default 10,000,000; about 20 s). Exit
status 1 if any pair differs.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from ethobt.sims.kinematic_math import atan2, hypot  # noqa: E402

EDGES = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 2.225073858507201e-308, 1.0,
         -1.0, 8.98846567431158e307, 1.7976931348623157e308, -1.7976931348623157e308,
         math.inf, -math.inf, math.nan, 0.66, 1e-200, 3.0, 4.0, 2.0**1022, 2.0**1023,
         2.0**-1022, 1e300]  # fmt: skip


def draws(rng: np.random.Generator, k: int) -> tuple[np.ndarray, np.ndarray]:
    """``k`` pairs (x, y) of the four kinds above."""
    x = rng.uniform(-1, 1, k) * 10.0 ** rng.uniform(-4, 1, k)
    y = rng.uniform(-1, 1, k) * 10.0 ** rng.uniform(-4, 1, k)
    q = k // 4
    x[:q], y[:q] = rng.uniform(-3, 3, q), rng.uniform(-3, 3, q)
    x[q : 2 * q] = rng.uniform(-1, 1, q) * 10.0 ** rng.uniform(-320, 308, q)
    y[q : 2 * q] = rng.uniform(-1, 1, q) * 10.0 ** rng.uniform(-320, 308, q)
    y[2 * q : 2 * q + q // 8] = -x[2 * q : 2 * q + q // 8]
    return x, y


def differences(x: np.ndarray, y: np.ndarray) -> tuple[int, int]:
    """How many pairs differ in ``hypot`` and in ``atan2`` (by bits)."""
    pairs = list(zip(x.tolist(), y.tolist(), strict=True))
    want_h = np.array([hypot(a, b) for a, b in pairs])
    want_a = np.array([atan2(b, a) for a, b in pairs])
    return (int(np.sum(hypot(x, y).view(np.int64) != want_h.view(np.int64))),
            int(np.sum(atan2(y, x).view(np.int64) != want_a.view(np.int64))))  # fmt: skip


def against_math(x: np.ndarray, y: np.ndarray) -> tuple[int, int]:
    """How many arena-sized pairs the arena's ``hypot`` gives other bits than ``math.hypot``
    for, and the most ulp it is off."""
    exact = np.array([math.hypot(a, b) for a, b in zip(x.tolist(), y.tolist(), strict=True)])
    ulps = np.abs(hypot(x, y).view(np.int64) - exact.view(np.int64))
    return int(np.count_nonzero(ulps)), int(ulps.max())


def main(argv: list[str]) -> int:
    n = int(argv[0]) if argv else 10_000_000
    rng = np.random.default_rng(11)
    start = time.perf_counter()
    edge = np.array([(a, b) for a in EDGES for b in EDGES]).T
    bad_h, bad_a = differences(edge[0], edge[1])
    off = worst = arena = 0
    for at in range(0, n, 1_000_000):
        x, y = draws(rng, min(1_000_000, n - at))
        h, a = differences(x, y)
        bad_h, bad_a = bad_h + h, bad_a + a
        q = len(x) // 4  # the arena-sized quarter
        k, most = against_math(x[:q], y[:q])
        off, worst, arena = off + k, max(worst, most), arena + q
    print(f"{n:,} random pairs and {edge.shape[1]} edge pairs: array hypot differs from float "
          f"hypot on {bad_h}, array atan2 from float atan2 on {bad_a}; on {arena:,} arena-sized "
          f"pairs hypot differs from math.hypot on {off:,} ({100 * off / arena:.1f} %), by at "
          f"most {worst} ulp ({time.perf_counter() - start:.0f} s)")  # fmt: skip
    return 1 if bad_h or bad_a else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
