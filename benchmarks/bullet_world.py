"""The pybullet world's speed (camera on and off) and its raw camera error.

    python benchmarks/bullet_world.py

Speed: 200 primitives cycling through Table 2 after ``reset(start="left")``,
median of 3. Camera error: one rendered frame per pose, ``view_object``
placing the robot so the object is at the given distance and bearing from the
camera; "cut" frames are those whose blob touches the image side.
"""

from __future__ import annotations

import itertools
import time

import numpy as np

from ethobt.dsl.world import TABLE2_PRIMITIVES
from ethobt.sims.bullet import BulletWorld
from ethobt.sims.calibration import view_object

GRID = {
    "box": ([0.25, 0.4, 0.6, 0.9, 1.3, 1.8], [0.0, 30.0]),
    "goal": ([0.5, 0.8, 1.2, 1.6, 2.0], [0.0]),
    "dock": ([0.5, 0.8, 1.2, 1.6, 2.0], [0.0]),
}
BEARINGS = [-20.0, -10.0, 0.0, 10.0, 20.0]


def speed(camera: bool, n: int = 200) -> float:
    world, rates = BulletWorld(camera=camera), []
    names = list(TABLE2_PRIMITIVES)
    for _ in range(3):
        world.reset(start="left")
        t0 = time.perf_counter()
        for i in range(n):
            world.act(names[i % len(names)])
        rates.append(n / (time.perf_counter() - t0))
    world.close()
    return sorted(rates)[1]


def camera_errors() -> None:
    world = BulletWorld(camera=False)
    for name, (dists, yaws) in GRID.items():
        errors: dict[bool, list[tuple[float, float]]] = {True: [], False: []}
        for d, b, yaw in itertools.product(dists, BEARINGS, yaws):
            found, true_bearing, true_dist = view_object(world, name, d, b, yaw)
            if found is None or found.blob is None:
                continue
            errors[found.blob.touches_side].append(
                (abs(found.bearing - true_bearing), abs(found.dist - true_dist) / true_dist)
            )
        for cut, rows in errors.items():
            if rows:
                a = np.array(rows)
                print(
                    f"{name:5s} {'cut' if cut else 'whole':5s} n={len(a):3d}  bearing error "
                    f"mean {a[:, 0].mean():.2f} max {a[:, 0].max():.2f} deg, distance error "
                    f"mean {a[:, 1].mean():.1%} max {a[:, 1].max():.1%}"
                )
    world.close()


def main() -> None:
    for camera in (True, False):
        print(f"camera {'on ' if camera else 'off'}: {speed(camera):.0f} primitives/s")
    camera_errors()


if __name__ == "__main__":
    main()
