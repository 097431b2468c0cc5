"""Calibration of blob area -> distance for the pybullet camera (Sec. 5.3 of the ASM paper).

The paper maps a segmented blob's area to the object's distance. We measure that
map from rendered frames: ``python -m ethobt.sims.calibration`` places the robot at known
distances and bearings from each object and rewrites ``sims/calibration.json``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ethobt.base.fileio import write_atomic
from ethobt.sims import arena
from ethobt.sims.bullet import BulletWorld
from ethobt.sims.bullet_scene import MAST_X
from ethobt.sims.perception import CALIBRATION_PATH, AreaCalibration, Detection, detect, wrap_deg

CALIBRATION_RANGES: Mapping[str, tuple[float, float]] = {
    "box": (0.22, 1.8),
    "goal": (0.45, 2.2),
    "dock": (0.45, 2.2),
}


#: Direction (deg) from the camera to each object when calibrating: the box is seen from
#: any side, the goal from the arena's centre line, the dock from the arena's middle.
APPROACH: Mapping[str, float] = {"box": 90.0, "goal": 90.0, "dock": -135.0}


def view_object(
    world: BulletWorld, name: str, dist: float, bearing: float, yaw: float = 0.0
) -> tuple[Detection | None, float, float]:
    """Place the robot so that object ``name`` is ``dist`` m / ``bearing`` deg from the camera.

    The box stands at the origin turned by ``yaw`` deg (or out of sight when another
    object is viewed). Returns the detection in one rendered frame and the true bearing
    and distance from the rendered camera pose. Used for calibration and tests.
    """
    centre = {"box": (0.0, 0.0), "goal": arena.GOAL_CENTRE, "dock": arena.DOCK_CENTRE}[name]
    approach = math.radians(APPROACH[name])
    heading = APPROACH[name] - bearing
    h = math.radians(heading)
    x = centre[0] - dist * math.cos(approach) - MAST_X * math.cos(h)
    y = centre[1] - dist * math.sin(approach) - MAST_X * math.sin(h)
    world.place((x, y, heading), centre if name == "box" else (5.0, 5.0), yaw)
    pos = world.camera_position()
    dx, dy = centre[0] - pos[0], centre[1] - pos[1]
    true_bearing = float(wrap_deg(math.degrees(math.atan2(dy, dx)) - heading))
    found = detect(world.render_camera(), world.camera, world.calibration, 0.0)[name]
    return found, true_bearing, math.hypot(dx, dy)


def calibrate(n: int = 120, seed: int = 0, path: Path = CALIBRATION_PATH) -> dict[str, object]:
    """Measure and save every object's area -> distance table from rendered frames.

    ``python -m ethobt.sims.calibration`` rewrites ``sims/calibration.json``; frames whose blob is
    cut by the image side are left out (their area says little).
    """
    rng = np.random.default_rng(seed)
    world = BulletWorld(camera=False)
    result: dict[str, object] = {}
    for name, (lo, hi) in CALIBRATION_RANGES.items():
        areas, dists = [], []
        for d in np.geomspace(lo, hi, n):
            bearing = rng.uniform(-0.6, 0.6) * world.camera.half_fov
            found, _, true_dist = view_object(world, name, float(d), bearing, rng.uniform(0, 90))
            if found is not None and found.blob is not None and not found.blob.touches_side:
                areas.append(found.blob.area)
                dists.append(true_dist)
        fit = AreaCalibration.fit(areas, dists)
        table = {
            "areas": [round(a, 2) for a in fit.areas],
            "dists": [round(d, 4) for d in fit.dists],
        }
        result[name] = {**table, "samples": len(areas)}
    world.close()
    write_atomic(path, json.dumps(result, indent=2) + "\n")
    return result


if __name__ == "__main__":
    print(json.dumps(calibrate(), indent=2))
