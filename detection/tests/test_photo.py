"""The photograph detector (frames of 8 MP and more) on drawn frames: soft striped glows
of different sizes, touching, cut into bars, cut by the frame's edge, beside steady
lights, and with the sensor's rows along either image axis."""

import math

import numpy as np
import pytest

from detection.camera import Camera
from detection.detectors import get_detector
from detection.detectors.photo import PhotoDetector
from detection.lights import NodeLight
from detection.pipeline import process_frame

W, H = 4096, 3072  # 12.6 MP: a photograph (blob hands it to the photo detector)
ROW_US = 20.0


def draw(nodes, size=(H, W), steady=(), panels=(), seed=0):
    """A dark frame with soft disks (a flat top, a Gaussian fall-off past ``r``) blinking
    as square waves along the rows (``(cx, cy, r, hz, duty)``), steady disks
    (``(cx, cy, r)``) and steady panels (``(x0, y0, x1, y1)``)."""
    rng = np.random.default_rng(seed)
    frame = rng.normal(4.0, 1.5, size).astype(np.float32)
    for cx, cy, r, hz, duty in list(nodes) + [(*s, 0.0, 1.0) for s in steady]:
        reach = int(1.6 * r)
        y0, y1 = max(0, int(cy) - reach), min(size[0], int(cy) + reach)
        x0, x1 = max(0, int(cx) - reach), min(size[1], int(cx) + reach)
        ys, xs = np.mgrid[y0:y1, x0:x1]
        d = np.hypot(xs - cx, ys - cy)
        glow = np.where(d <= r, 1.0, np.exp(-(((d - r) / (0.15 * r)) ** 2)))
        if hz:
            phase = (ys * ROW_US * 1e-6 * hz) % 1.0
            glow = glow * (phase < duty)
        frame[y0:y1, x0:x1] += 220.0 * glow
    for x0, y0, x1, y1 in panels:
        frame[y0:y1, x0:x1] += 180.0
    return np.clip(frame, 0, 255).astype(np.uint8)


def found(dets, cx, cy, tol):
    return [d for d in dets if math.hypot(d.cx - cx, d.cy - cy) <= tol]


def test_nodes_three_times_apart_in_size_are_all_found_where_they_are():
    nodes = [(800, 900, 40, 3000, 0.5), (2200, 1500, 120, 2500, 0.5), (3300, 2400, 70, 4000, 0.4)]
    dets = PhotoDetector().detect(draw(nodes))
    assert len(dets) == 3
    for cx, cy, r, *_ in nodes:
        (d,) = found(dets, cx, cy, 0.1 * r + 4)
        assert 0.7 * r < d.radius < 1.4 * r


def test_touching_nodes_are_two_detections():
    # Side by side (across the stripes) and stacked (along the readout axis), rims touching.
    nodes = [(1000, 1000, 100, 3000, 0.5), (1201, 1000, 100, 2500, 0.5)]
    nodes += [(3000, 800, 90, 3500, 0.5), (3000, 800 + 2 * 90 + 1, 90, 2000, 0.5)]
    dets = PhotoDetector().detect(draw(nodes))
    assert len(dets) == 4
    for cx, cy, r, *_ in nodes:
        assert len(found(dets, cx, cy, 0.25 * r)) == 1


def test_a_node_cut_into_bars_by_long_dark_stripes_is_one_detection():
    # 300 Hz at 20 µs rows: a 167-row period, 70 % dark: bars 50 rows tall, 117 apart.
    dets = PhotoDetector().detect(draw([(2000, 1500, 200, 300, 0.3)]))
    assert len(dets) == 1
    assert math.hypot(dets[0].cx - 2000, dets[0].cy - 1500) < 40


def test_a_node_cut_by_the_frame_edge_is_found_near_its_centre():
    dets = PhotoDetector().detect(draw([(40, 1500, 120, 3000, 0.5), (2000, 1500, 120, 2500, 0.5)]))
    assert len(dets) == 2
    (edge,) = found(dets, 40, 1500, 0.4 * 120)
    assert edge.extra["cut"]


def test_steady_lights_are_dropped_and_the_blinking_one_kept():
    frame = draw([(3000, 1500, 100, 3000, 0.5)], steady=[(1000, 1000, 100)], panels=[(600, 2200, 1400, 2500)])
    dets = PhotoDetector().detect(frame)
    assert len(dets) == 1 and found(dets, 3000, 1500, 15)


def test_the_default_detector_hands_a_photograph_to_the_photo_detector():
    dets = get_detector().detect(draw([(2000, 1500, 100, 3000, 0.5)]))
    assert len(dets) == 1 and dets[0].extra["method"] == "photo"


def test_a_portrait_frame_is_read_across_its_columns():
    # The same scene with the sensor's rows as the image's columns (a portrait photo).
    nodes = [(1000, 1200, 100, 2000, 0.5), (2400, 2000, 100, 3500, 0.5)]
    portrait = np.ascontiguousarray(draw(nodes).T)
    lights = [NodeLight("a", 0.0, 0.0, "pwm", 2000.0, 0.5), NodeLight("b", 1.0, 0.0, "pwm", 3500.0, 0.5)]
    right = process_frame(portrait, Camera(row_time_us=ROW_US, readout_axis="x"), lights)
    assert len(right.detections) == 2
    for (cx, cy, *_), name in zip(nodes, "ab", strict=True):
        (d,) = found(right.detections, cy, cx, 15)  # transposed: x and y swap
        assert d.node == name
        assert abs(d.fingerprint.frequency_hz / (2000.0 if name == "a" else 3500.0) - 1) < 0.02
    # Read along the wrong axis the profile runs along the stripes: no stripes, no node.
    wrong = process_frame(portrait, Camera(row_time_us=ROW_US, readout_axis="y"), lights)
    assert wrong.detections == []


@pytest.mark.parametrize("hz", [2000.0, 2500.0, 3000.0, 3500.0, 4000.0])
def test_frequencies_are_read_within_1_percent_and_named(hz):
    lights = [NodeLight(f"n{f:.0f}", 0.0, 0.0, "pwm", f, 0.5) for f in (2000.0, 2500.0, 3000.0, 3500.0, 4000.0)]
    result = process_frame(draw([(2000, 1500, 90, hz, 0.5)]), Camera(row_time_us=ROW_US), lights)
    (d,) = result.detections
    assert abs(d.fingerprint.frequency_hz / hz - 1) < 0.01
    assert d.node == f"n{hz:.0f}"
