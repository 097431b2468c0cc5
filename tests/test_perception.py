"""Camera perception and the grid Bayes filter (Sec. 5.3 of the ASM paper) on synthetic data."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.colors import rgb_to_hsv as mpl_rgb_to_hsv

from ethobt.dsl.world import UNKNOWN_DISTANCE
from ethobt.sims.perception import (
    OBJECT_COLOURS,
    OBJECT_RGBA,
    AreaCalibration,
    CameraModel,
    Detection,
    FilterParams,
    GridFilter,
    LogicalSensors,
    detect,
    find_blob,
    rgb_to_hsv,
    segment,
)

CAMERA = CameraModel()  # 160 x 120, 30 deg half field of view
CALIBRATION = {name: AreaCalibration((10.0, 1000.0), (2.0, 0.2)) for name in OBJECT_COLOURS}
HALF_FOV = CAMERA.half_fov
RANGES = {name: (0.2, 2.5) for name in OBJECT_COLOURS}


def image_with(name: str, centre_col: float, width: int = 10, height: int = 8) -> np.ndarray:
    """A grey 160x120 frame with one rectangle of an object's colour centred on a column."""
    img = np.full((CAMERA.height, CAMERA.width, 3), 200, dtype=np.uint8)
    rgb = (np.array(OBJECT_RGBA[name][:3]) * 255).astype(np.uint8)
    lo = int(round(centre_col - width / 2))
    img[60 : 60 + height, lo : lo + width] = rgb
    return img


def column_for(bearing: float) -> float:
    """The image column whose centre line looks along ``bearing`` (pinhole model)."""
    half = CAMERA.width / 2
    return half - math.tan(math.radians(bearing)) / math.tan(math.radians(HALF_FOV)) * half


def test_hsv_matches_matplotlib() -> None:
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (20, 30, 3), dtype=np.uint8)
    h, s, v = rgb_to_hsv(img)
    ref = mpl_rgb_to_hsv(img / 255.0)
    assert np.allclose(h, ref[..., 0] * 360.0, atol=1e-6)
    assert np.allclose(s, ref[..., 1]) and np.allclose(v, ref[..., 2])


def test_segmentation_separates_the_object_colours_and_ignores_grey() -> None:
    img = np.full((4, 6, 3), 128, dtype=np.uint8)  # grey
    img[0, 0] = (230, 25, 25)  # red box, hue ~0
    img[0, 1] = (230, 25, 60)  # red box seen with a hue just below 360
    img[1, 0] = (25, 200, 25)  # goal green
    img[2, 0] = (25, 50, 230)  # dock blue
    img[3, 0] = (20, 20, 20)  # the black edge line
    hsv = rgb_to_hsv(img)
    masks = {name: segment(hsv, colour) for name, colour in OBJECT_COLOURS.items()}
    assert [tuple(map(tuple, np.argwhere(m))) for m in masks.values()] == [
        ((0, 0), (0, 1)),
        ((1, 0),),
        ((2, 0),),
    ]


@pytest.mark.parametrize("bearing", [-25.0, -12.0, 0.0, 7.5, 20.0])
@pytest.mark.parametrize("pan", [0.0, 15.0])
def test_centroid_maps_to_bearing_through_the_field_of_view_and_pan(
    bearing: float, pan: float
) -> None:
    found = detect(image_with("box", column_for(bearing)), CAMERA, CALIBRATION, pan=pan)
    assert found["goal"] is None and found["dock"] is None
    box = found["box"]
    assert box is not None and box.blob is not None
    assert box.bearing == pytest.approx(bearing + pan, abs=0.5)  # half a pixel is ~0.4 deg
    assert box.blob.area == 80 and not box.blob.touches_side


def test_blob_cut_by_the_image_side_is_flagged() -> None:
    blob = find_blob(segment(rgb_to_hsv(image_with("goal", 5.0)), OBJECT_COLOURS["goal"]))
    assert blob is not None and blob.touches_side
    assert find_blob(np.zeros((120, 160), dtype=bool)) is None


def test_area_calibration_interpolates_and_extrapolates_in_log_log() -> None:
    areas = np.array([50.0, 200.0, 800.0, 3200.0])
    cal = AreaCalibration.fit(areas, 10.0 / np.sqrt(areas), bins=4)  # ideal d ~ area^-1/2
    assert cal.distance(200.0) == pytest.approx(10.0 / math.sqrt(200.0))
    assert cal.distance(400.0) == pytest.approx(0.5, rel=1e-9)  # between table entries
    assert cal.distance(12800.0) == pytest.approx(10.0 / math.sqrt(12800.0))  # beyond the end
    assert cal.distance(20.0) > cal.distance(50.0) > cal.distance(3200.0)


def test_area_calibration_never_lets_distance_grow_with_area() -> None:
    cal = AreaCalibration.fit([100, 200, 300, 400], [1.0, 0.8, 0.9, 0.5], bins=4)
    assert list(cal.dists) == [1.0, 0.8, 0.8, 0.5]


def seen(robot: tuple[float, float, float], obj: tuple[float, float]) -> Detection | None:
    """An ideal camera at the robot centre: the object's bearing and distance when in view."""
    dx, dy = obj[0] - robot[0], obj[1] - robot[1]
    bearing = (math.degrees(math.atan2(dy, dx)) - robot[2] + 180.0) % 360.0 - 180.0
    if abs(bearing) > HALF_FOV:
        return None
    return Detection(bearing, math.hypot(dx, dy), None)


def test_detection_concentrates_the_belief_at_the_object() -> None:
    f = GridFilter()
    robot, box = (0.0, -0.5, 90.0), (0.2, 0.3)
    for _ in range(3):
        f.update(robot, 0.0, seen(robot, box), HALF_FOV, (0.2, 2.5))
    x, y = f.estimate()
    assert math.dist((x, y), box) < 0.03
    assert f.confidence() > 0.5 and f.ever_seen


def test_negative_information_moves_mass_out_of_the_viewed_cells() -> None:
    f = GridFilter(FilterParams(p_detect=0.9))
    robot = (0.0, 0.0, 0.0)
    fwd, left, rng, bearing = f._relative(robot)
    viewed = (np.abs(bearing) < HALF_FOV - f.params.fov_margin) & (rng > 0.2) & (rng < 2.5)
    before = f.belief[viewed].sum()
    f.update(robot, 0.0, None, HALF_FOV, (0.2, 2.5))
    after = f.belief[viewed].sum()
    # Bayes: P'(viewed) = 0.1 P / (0.1 P + (1 - P))
    assert after == pytest.approx(0.1 * before / (0.1 * before + 1 - before))
    assert not f.ever_seen
    # panned 90 deg to the left, the same miss empties the cells on the left instead,
    # and the cells straight ahead gain by normalisation
    g = GridFilter()
    left_cells = (np.abs(bearing - 90.0) < HALF_FOV - 3.0) & (rng > 0.2) & (rng < 2.5)
    left_before = g.belief[left_cells].sum()
    g.update(robot, 90.0, None, HALF_FOV, (0.2, 2.5))
    assert g.belief[left_cells].sum() == pytest.approx(0.1 * left_before / (1 - 0.9 * left_before))
    assert g.belief[viewed].sum() == pytest.approx(before / (1 - 0.9 * left_before))


def test_filter_tracks_a_box_that_leaves_the_view_while_the_robot_turns_away_and_back() -> None:
    sensors = LogicalSensors()
    box = (0.3, 0.4)
    robot = (0.0, -0.4, 90.0)
    errors = []
    for turn in [0.0] * 3 + [-5.0] * 36 + [5.0] * 36:  # away to the right by 180 deg and back
        robot = (robot[0], robot[1], robot[2] + turn)
        sensors.predict(robot, reach=0.2)
        detections = {"box": seen(robot, box), "goal": None, "dock": None}
        sensors.update(robot, 0.0, detections, HALF_FOV, RANGES)
        p = sensors.percepts(robot, detections)
        true_bearing = math.degrees(math.atan2(box[1] - robot[1], box[0] - robot[0])) - robot[2]
        true_bearing = (true_bearing + 180.0) % 360.0 - 180.0
        assert p["box.seen"] == (detections["box"] is not None)
        est = sensors.filters["box"].estimate()
        errors.append(math.dist(est, box))
        assert abs(p["box.bearing"] - true_bearing) < 3.0
        assert p["box.dist"] == pytest.approx(math.dist(robot[:2], box), abs=0.03)
    assert max(errors) < 0.03  # the mode stays within 3 cm while out of sight
    assert sensors.filters["goal"].ever_seen is False


def test_never_seen_objects_report_unknown_distance() -> None:
    sensors = LogicalSensors()
    none = dict.fromkeys(OBJECT_COLOURS)
    sensors.update((0.0, 0.0, 0.0), 0.0, none, HALF_FOV, RANGES)
    p = sensors.percepts((0.0, 0.0, 0.0), none)
    assert p["goal.dist"] == UNKNOWN_DISTANCE and p["goal.bearing"] == 0.0
    assert p["goal.seen"] is False and 0.0 < p["goal.confidence"] < 0.1


def test_box_belief_cannot_overlap_the_robot_and_is_pushed_ahead() -> None:
    f = GridFilter(movable=True)
    robot = (0.0, 0.0, 0.0)
    for _ in range(3):
        f.update(robot, 0.0, Detection(0.0, 0.25, None), HALF_FOV, (0.2, 2.5))
    robot = (0.1, 0.0, 0.0)  # drove 10 cm into the box
    f.predict(robot, reach=0.2)
    x, y = f.estimate()
    assert x == pytest.approx(0.3, abs=0.02) and y == pytest.approx(0.0, abs=0.02)
    static = GridFilter()
    static.update((0.0, 0.0, 0.0), 0.0, Detection(0.0, 0.25, None), HALF_FOV, (0.2, 2.5))
    static.predict(robot, reach=0.2)
    assert static.estimate()[0] == pytest.approx(0.25, abs=0.02)  # the goal does not move
