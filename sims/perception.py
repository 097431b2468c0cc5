"""Camera perception and Bayes-filter logical sensors (Sec. 5.3 of the ASM paper).

Pure numpy, usable without pybullet. The paper's pipeline: HSV segmentation of the
CCD image, the blob's centre of gravity mapped to a relative angle, its area mapped
to a distance, and a grid-based Bayesian filter per object that keeps estimating
where out-of-sight objects are (the "logical sensors"). The filter is the discrete
(histogram) Bayes filter of Probabilistic Robotics, Table 4.1.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import numpy.typing as npt

from ethobt.dsl.world import UNKNOWN_DISTANCE
from ethobt.sims import arena

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

#: Where ``python -m ethobt.sims.calibration`` writes the calibration in a checkout; reading goes
#: through :mod:`importlib.resources`, so an installed ``sims`` finds its own copy.
CALIBRATION_PATH = Path(__file__).with_name("calibration.json")


@dataclass(frozen=True)
class ColourRange:
    """An HSV box: hue interval in degrees (wraps through 0 when ``hue_lo > hue_hi``)."""

    hue_lo: float
    hue_hi: float
    sat_min: float = 0.5
    val_min: float = 0.25


#: Object colours: RGBA used to paint the bodies, and the HSV range that segments them.
OBJECT_RGBA: Mapping[str, tuple[float, float, float, float]] = {
    "box": (0.9, 0.1, 0.1, 1.0),
    "goal": (0.1, 0.8, 0.1, 1.0),
    "dock": (0.1, 0.2, 0.9, 1.0),
}
OBJECT_COLOURS: Mapping[str, ColourRange] = {
    "box": ColourRange(340.0, 20.0),
    "goal": ColourRange(90.0, 150.0),
    "dock": ColourRange(210.0, 250.0),
}

#: Horizontal extent of each object from its centre (m): the box's half diagonal, the
#: radii of the goal zone and dock pad (``ethobt.sims.arena``).
OBJECT_RADIUS: Mapping[str, float] = {
    "box": arena.BOX_HALF * math.sqrt(2.0),
    "goal": arena.GOAL_RADIUS,
    "dock": arena.DOCK_RADIUS,
}


def rgb_to_hsv(rgb: npt.NDArray[np.uint8]) -> tuple[FloatArray, FloatArray, FloatArray]:
    """HSV of an HxWx3(+) uint8 image: hue in degrees [0, 360), saturation and value in [0, 1]."""
    c = rgb[..., :3].astype(np.float64) / 255.0
    r, g, b = c[..., 0], c[..., 1], c[..., 2]
    v = c.max(axis=-1)
    delta = v - c.min(axis=-1)
    s = np.where(v > 0, delta / np.where(v > 0, v, 1.0), 0.0)
    safe = np.where(delta > 0, delta, 1.0)
    h = np.where(
        v == r, ((g - b) / safe) % 6.0, np.where(v == g, (b - r) / safe + 2.0, (r - g) / safe + 4.0)
    )
    return np.where(delta > 0, h * 60.0, 0.0), s, v


def segment(hsv: tuple[FloatArray, FloatArray, FloatArray], colour: ColourRange) -> BoolArray:
    """Pixels of one object colour: inside the hue interval, saturated and bright enough."""
    h, s, v = hsv
    if colour.hue_lo <= colour.hue_hi:
        in_hue = (h >= colour.hue_lo) & (h <= colour.hue_hi)
    else:
        in_hue = (h >= colour.hue_lo) | (h <= colour.hue_hi)
    return in_hue & (s >= colour.sat_min) & (v >= colour.val_min)


@dataclass(frozen=True)
class Blob:
    """A segmented object: centre of gravity (pixel coordinates) and area (pixels)."""

    cx: float
    cy: float
    area: int
    touches_side: bool  # cut by the left or right image border: area underestimates size


def find_blob(mask: BoolArray, min_area: int = 6) -> Blob | None:
    """The centre of gravity and area of all pixels in ``mask`` (one object per colour)."""
    rows, cols = np.nonzero(mask)
    if rows.size < min_area:
        return None
    width = mask.shape[1]
    touches = bool(cols.min() == 0 or cols.max() == width - 1)
    # +0.5: pixel i covers [i, i + 1), so its centre is at i + 0.5
    return Blob(float(cols.mean()) + 0.5, float(rows.mean()) + 0.5, int(rows.size), touches)


@dataclass(frozen=True)
class CameraModel:
    """A pinhole camera: image size and horizontal half field of view (degrees)."""

    width: int = 160
    height: int = 120
    half_fov: float = 30.0

    @property
    def vertical_fov(self) -> float:
        """Full vertical field of view in degrees (what pybullet's projection matrix takes)."""
        t = math.tan(math.radians(self.half_fov)) * self.height / self.width
        return 2.0 * math.degrees(math.atan(t))

    def bearing(self, cx: float, pan: float = 0.0) -> float:
        """Centre of gravity -> relative angle (deg, left positive), including the pan angle."""
        half = self.width / 2.0
        offset = (half - cx) / half * math.tan(math.radians(self.half_fov))
        return pan + math.degrees(math.atan(offset))


@dataclass(frozen=True)
class AreaCalibration:
    """Blob area -> distance: a measured table, interpolated linearly in log-log space.

    A table rather than the ideal ``dist ~ area ** -0.5``: close objects are cut by the
    image's lower edge and flat floor patches shrink faster than ``1 / dist**2``.
    """

    areas: tuple[float, ...]  # increasing
    dists: tuple[float, ...]  # the distance at each area (decreasing)

    def distance(self, area: float) -> float:
        """Interpolated distance; beyond the table, extrapolated with the end segments' slope."""
        la, ld = np.log(self.areas), np.log(self.dists)
        x = math.log(max(area, 1.0))
        k = 0 if x < la[0] else len(la) - 2 if x > la[-1] else None
        if k is None:
            return float(np.exp(np.interp(x, la, ld)))
        slope = (ld[k + 1] - ld[k]) / (la[k + 1] - la[k])
        return float(math.exp(ld[k] + slope * (x - la[k])))

    @classmethod
    def fit(cls, areas: npt.ArrayLike, dists: npt.ArrayLike, bins: int = 12) -> AreaCalibration:
        """Median log area and log distance of ``bins`` groups of samples sorted by area."""
        order = np.argsort(np.asarray(areas, dtype=float))
        la = np.log(np.asarray(areas, dtype=float)[order])
        ld = np.log(np.asarray(dists, dtype=float)[order])
        groups = np.array_split(np.arange(la.size), bins)
        ta = np.exp([np.median(la[g]) for g in groups])
        td = np.exp([np.median(ld[g]) for g in groups])
        td = np.minimum.accumulate(td)  # distance must not grow with area
        return cls(tuple(float(a) for a in ta), tuple(float(d) for d in td))


def load_calibration(path: Path | None = None) -> dict[str, AreaCalibration]:
    """The per-object area calibration (measured by ``ethobt.sims.calibration.calibrate``): the
    package's own ``calibration.json`` unless ``path`` is given."""
    source = resources.files("ethobt.sims").joinpath("calibration.json") if path is None else path
    data = json.loads(source.read_text(encoding="utf-8"))
    return {
        name: AreaCalibration(tuple(data[name]["areas"]), tuple(data[name]["dists"]))
        for name in OBJECT_COLOURS
    }


@dataclass(frozen=True)
class Detection:
    """One object seen: bearing (deg, from the robot heading) and distance (m) from the camera.

    ``blob`` is the segmented image region, or None for a geometric (camera-less) detection.
    """

    bearing: float
    dist: float
    blob: Blob | None


def detect(
    rgb: npt.NDArray[np.uint8],
    camera: CameraModel,
    calibration: Mapping[str, AreaCalibration],
    pan: float = 0.0,
) -> dict[str, Detection | None]:
    """Segment every known object colour and map centroid -> bearing, area -> distance."""
    hsv = rgb_to_hsv(rgb)
    found: dict[str, Detection | None] = {}
    for name, colour in OBJECT_COLOURS.items():
        blob = find_blob(segment(hsv, colour))
        if blob is None:
            found[name] = None
        else:
            dist = calibration[name].distance(blob.area)
            found[name] = Detection(camera.bearing(blob.cx, pan), dist, blob)
    return found


def wrap_deg(a: FloatArray | float) -> FloatArray:
    """Angles wrapped into [-180, 180)."""
    wrapped: FloatArray = (np.asarray(a, dtype=float) + 180.0) % 360.0 - 180.0
    return wrapped


Pose = tuple[float, float, float]  # x, y (m), heading (deg)


@dataclass(frozen=True)
class FilterParams:
    """Noise model of the histogram filter; defaults match the measured camera errors."""

    cell: float = 0.02  # grid resolution (m)
    half_size: float = 1.0  # the grid covers [-half_size, half_size]^2
    sigma_bearing: float = 3.0  # deg
    sigma_log_dist: float = 0.15  # relative distance error of the area calibration
    p_detect: float = 0.9  # P(seen | object in the field of view)
    p_clutter: float = 1e-3  # likelihood floor: a detection may be spurious
    fov_margin: float = 3.0  # a miss counts only this far (deg) inside the image edges
    diffusion: float = 0.004  # m of random drift per step (odometry error, unmodelled motion)


class GridFilter:
    """Histogram Bayes filter over one object's position in the odometry frame.

    Probabilistic Robotics Table 4.1: ``predict`` moves probability mass with the
    motion model (diffusion; a movable object is pushed out of the robot's footprint),
    ``update`` multiplies by the detection likelihood -- a bearing/distance Gaussian
    when seen, and ``1 - p_detect`` over the visible cells when not seen (negative
    information) -- and normalises.
    """

    def __init__(
        self, params: FilterParams = FilterParams(), movable: bool = False, radius: float = 0.1
    ) -> None:
        self.params = params
        self.movable = movable
        self.radius = radius  # the object's horizontal extent from its centre (m)
        n = int(round(2 * params.half_size / params.cell))
        centres = -params.half_size + params.cell * (np.arange(n) + 0.5)
        self.xs, self.ys = np.meshgrid(centres, centres)  # belief[iy, ix]
        self.belief = np.full((n, n), 1.0 / (n * n))
        self.ever_seen = False

    def reset(self) -> None:
        self.belief.fill(1.0 / self.belief.size)
        self.ever_seen = False

    def _relative(self, pose: Pose) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Each cell in the frame of ``pose``: forward, left (m), range (m), bearing (deg)."""
        dx, dy = self.xs - pose[0], self.ys - pose[1]
        c, s = math.cos(math.radians(pose[2])), math.sin(math.radians(pose[2]))
        fwd, left = c * dx + s * dy, -s * dx + c * dy
        return fwd, left, np.hypot(fwd, left), np.degrees(np.arctan2(left, fwd))

    def predict(self, pose: Pose, reach: float) -> None:
        """Motion update after one primitive that brought the robot to the odometry ``pose``.

        A movable object cannot overlap the robot: belief mass closer than ``reach`` to
        the robot centre is pushed radially out to ``reach`` (the contact model of the
        kinematic world). Then every belief diffuses by ``diffusion``.
        """
        if self.movable:
            _, _, rng, _ = self._relative(pose)
            inside = rng < reach
            if inside.any():
                dx, dy = self.xs[inside] - pose[0], self.ys[inside] - pose[1]
                scale = reach / np.maximum(rng[inside], 1e-6)
                self._move_mass(inside, pose[0] + dx * scale, pose[1] + dy * scale)
        self._diffuse()

    def _move_mass(self, cells: BoolArray, nx: FloatArray, ny: FloatArray) -> None:
        """Move the probability mass of ``cells`` to the points (``nx``, ``ny``)."""
        p, n = self.params, self.belief.shape[0]
        ix = np.clip(((nx + p.half_size) / p.cell).astype(int), 0, n - 1)
        iy = np.clip(((ny + p.half_size) / p.cell).astype(int), 0, n - 1)
        mass = self.belief[cells]
        self.belief[cells] = 0.0
        np.add.at(self.belief, (iy, ix), mass)

    def _diffuse(self) -> None:
        """Separable 3-tap Gaussian blur with standard deviation ``diffusion``."""
        w = min(0.25, 0.5 * (self.params.diffusion / self.params.cell) ** 2)
        for axis in (0, 1):
            b = self.belief
            pad = np.concatenate([b.take([0], axis), b, b.take([-1], axis)], axis=axis)
            n = b.shape[axis]
            lo, mid, hi = (pad.take(range(k, k + n), axis) for k in range(3))
            self.belief = w * lo + (1.0 - 2.0 * w) * mid + w * hi
        self.belief /= self.belief.sum()

    def update(
        self,
        camera_pose: Pose,
        pan: float,
        detection: Detection | None,
        half_fov: float,
        visible_range: tuple[float, float],
    ) -> None:
        """Measurement update from the camera at ``camera_pose`` (robot heading) panned by ``pan``.

        Bearings of detections are relative to the robot heading (pan included), like
        the cells' bearings; the field of view is centred on the pan angle.
        """
        p = self.params
        _, _, rng, bearing = self._relative(camera_pose)
        lo, hi = visible_range
        in_range = (rng > lo) & (rng < hi)
        if detection is None:
            off_axis = np.abs(wrap_deg(bearing - pan))
            visible = (off_axis < half_fov - p.fov_margin) & in_range
            likelihood = np.where(visible, 1.0 - p.p_detect, 1.0)
        else:
            self.ever_seen = True
            db = wrap_deg(bearing - detection.bearing) / p.sigma_bearing
            dd = (np.log(np.maximum(rng, 1e-3)) - math.log(detection.dist)) / p.sigma_log_dist
            if detection.blob is not None and detection.blob.touches_side:
                # Cut by the image border: the centroid of the visible part lies inside
                # the true centre by up to the object's angular size, and the area says
                # only that the object is no further than its distance.
                outward = db * p.sigma_bearing * (1.0 if detection.bearing > pan else -1.0)
                size = 1.5 * np.degrees(np.arctan(self.radius / np.maximum(rng, 1e-3)))
                slack = np.clip(outward, 0.0, size)
                db = (outward - slack) / p.sigma_bearing
                dd = np.maximum(dd, 0.0)
            gauss = np.exp(-0.5 * (db**2 + dd**2))
            likelihood = p.p_detect * np.where(in_range, gauss, 0.0) + p.p_clutter
        posterior = self.belief * likelihood
        total = posterior.sum()
        self.belief = posterior / total if total > 1e-300 else likelihood / likelihood.sum()

    def estimate(self) -> tuple[float, float]:
        """Belief mode refined to sub-cell precision by the mean of its 5x5 neighbourhood."""
        n = self.belief.shape[0]
        iy, ix = np.unravel_index(int(np.argmax(self.belief)), self.belief.shape)
        sl = (slice(max(iy - 2, 0), min(iy + 3, n)), slice(max(ix - 2, 0), min(ix + 3, n)))
        w = self.belief[sl]
        return float((self.xs[sl] * w).sum() / w.sum()), float((self.ys[sl] * w).sum() / w.sum())

    def confidence(self, radius: float = 0.1) -> float:
        """Probability mass within ``radius`` metres of the estimate."""
        x, y = self.estimate()
        near = np.hypot(self.xs - x, self.ys - y) <= radius
        return float(self.belief[near].sum())


class LogicalSensors:
    """One grid filter per object: camera detections become percepts (docs/dsl-reference.md).

    Percepts per object: ``seen`` (detected in this frame), ``bearing``/``dist`` of the
    belief's estimate from the robot centre (``0``/``UNKNOWN_DISTANCE`` until first seen),
    and ``confidence`` (belief mass near the estimate).
    """

    def __init__(self, params: FilterParams = FilterParams()) -> None:
        self.filters = {
            name: GridFilter(params, movable=name == "box", radius=radius)
            for name, radius in OBJECT_RADIUS.items()
        }

    def reset(self) -> None:
        for f in self.filters.values():
            f.reset()

    def predict(self, pose: Pose, reach: float) -> None:
        for f in self.filters.values():
            f.predict(pose, reach)

    def update(
        self,
        camera_pose: Pose,
        pan: float,
        detections: Mapping[str, Detection | None],
        half_fov: float,
        visible_ranges: Mapping[str, tuple[float, float]],
    ) -> None:
        for name, f in self.filters.items():
            f.update(camera_pose, pan, detections[name], half_fov, visible_ranges[name])

    def percepts(
        self, robot_pose: Pose, detections: Mapping[str, Detection | None]
    ) -> dict[str, float | bool]:
        out: dict[str, float | bool] = {}
        for name, f in self.filters.items():
            out[f"{name}.seen"] = detections[name] is not None
            out[f"{name}.confidence"] = f.confidence()
            if f.ever_seen:
                x, y = f.estimate()
                dx, dy = x - robot_pose[0], y - robot_pose[1]
                out[f"{name}.bearing"] = float(
                    wrap_deg(math.degrees(math.atan2(dy, dx)) - robot_pose[2])
                )
                out[f"{name}.dist"] = math.hypot(dx, dy)
            else:
                out[f"{name}.bearing"], out[f"{name}.dist"] = 0.0, UNKNOWN_DISTANCE
        return out
