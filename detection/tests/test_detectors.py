from types import SimpleNamespace

import numpy as np
import pytest

from detection.camera import Pose
from detection.detectors import available, blob, get_detector
from detection.detectors.base import make_detection
from detection.detectors.blob import BlobDetector
from detection.detectors.circles import Fit, fit_circle, fit_circle_of_radius, fit_circles
from detection.lights import NodeLight
from detection.render.frame import Optics
from detection.tests import frames
from detection.tests.numpy_reference import _solve_symmetric3


def best_iou(dets, box):
    return max((frames.iou(d.bbox, box) for d in dets), default=0.0)


def test_the_registry_offers_ours_first_and_the_thesis_pipeline():
    assert available()[0] == "blob"
    assert "cht" in available()


def test_an_unknown_detector_name_lists_the_choices():
    with pytest.raises(KeyError, match="blob"):
        get_detector("yolo")


@pytest.mark.parametrize("name", ["blob", "cht"])
def test_both_detectors_find_three_whole_nodes(name):
    image, objects, _ = frames.render(
        [frames.node_source(n) for n in frames.THREE_NODES], level=600.0, cam=frames.camera(exposure_us=3000.0)
    )
    dets = get_detector(name).detect(image)
    assert len(dets) == 3
    for o in objects:
        assert best_iou(dets, o["bbox"]) > 0.75


def test_blob_puts_the_centre_within_a_quarter_pixel():
    image, objects, _ = frames.render(
        [frames.node_source(n) for n in frames.THREE_NODES], level=600.0, cam=frames.camera(exposure_us=3000.0)
    )
    dets = get_detector("blob").detect(image)
    for o in objects:
        d = min(dets, key=lambda d: np.hypot(d.cx - o["center"][0], d.cy - o["center"][1]))
        assert np.hypot(d.cx - o["center"][0], d.cy - o["center"][1]) < 0.25
        assert abs(d.radius - o["radius"]) < 0.6


def test_blob_recovers_the_whole_circle_of_a_node_cut_by_the_edge():
    node = NodeLight("A", 0.0, 0.0, "pwm", 1000.0, 0.5)
    image, obj = frames.render_node(node, pose=Pose(0.62, 0.0, 0.0), level=600.0, cam=frames.camera(exposure_us=3000.0))
    (det,) = get_detector("blob").detect(image)
    assert det.cx < 10 and abs(det.cx - obj["center"][0]) < 1.0 and abs(det.radius - obj["radius"]) < 1.0
    assert det.bbox[0] == 0.0 and frames.iou(det.bbox, obj["bbox"]) > 0.8


def test_blob_joins_the_stripes_of_a_node_crossed_by_wide_dark_stripes():
    # 600 Hz at 40 % duty, 30 µs rows: 22-row bright and 33-row dark stripes
    # across a 50-row node, so its light falls into separate bands.
    node = NodeLight("A", 0.0, 0.0, "pwm", 600.0, 0.4)
    image, obj = frames.render_node(node, phase=0.55, level=400.0, cam=frames.camera(exposure_us=50.0))
    dets = get_detector("blob").detect(image)
    assert len(dets) == 1
    assert frames.iou(dets[0].bbox, obj["bbox"]) > 0.7


def assert_both_found(a: NodeLight, b: NodeLight, halo: float, level: float, radius_m=frames.RADIUS_M, **camera):
    """Two nodes rendered with a glow of ``halo`` that joins them: both are detected."""
    optics = Optics(halo_fraction=halo, halo_sigma_rel=0.6, jpeg_quality=None, background_dn=10.0)
    image, objects, _ = frames.render(
        [frames.node_source(a, radius_m=radius_m), frames.node_source(b, radius_m=radius_m)],
        level=level,
        optics=optics,
        cam=frames.camera(**camera),
    )
    dets = get_detector("blob").detect(image)
    assert len(dets) == 2
    for o in objects:
        assert best_iou(dets, o["bbox"]) > 0.6


def test_blob_parts_two_nodes_joined_by_their_halos():
    a = NodeLight("A", -0.028, 0.0, "pwm", 1000.0, 0.5)
    b = NodeLight("B", 0.085, 0.0, "pwm", 2000.0, 0.5)
    assert_both_found(a, b, halo=0.15, level=700.0, exposure_us=3000.0)


@pytest.mark.parametrize(("centres_m", "halo"), [(0.113, 0.3), (0.13, 0.5)])
def test_blob_parts_two_nodes_side_by_side_in_one_glow(centres_m, halo):
    # Their glow joins them into one band, as wide as both, whose ends look straight
    # beside the pair's joint circle; only their outline (two arcs) tells.
    a = NodeLight("A", -centres_m / 2, 0.0, "pwm", 1000.0, 0.5)
    b = NodeLight("B", centres_m / 2, 0.0, "pwm", 2000.0, 0.5)
    assert_both_found(a, b, halo=halo, level=700.0, exposure_us=3000.0)


@pytest.mark.parametrize("level", [900.0, 2000.0])
def test_blob_parts_two_small_nodes_joined_on_a_diagonal(level):
    # Radius 9 px, 12 px apart: beside their joint circle their sides look straight,
    # as a panel's do, but they are small enough to be split whatever their shape.
    a = NodeLight("A", 0.0, 0.0, "sin", 1312.0, 0.5)
    b = NodeLight("B", 0.022, 0.055, "pwm", 996.0, 0.5)
    assert_both_found(a, b, halo=0.1, level=level, radius_m=0.018, exposure_us=256.0, row_time_us=25.0)


def test_blob_parts_two_stacked_nodes_joined_by_their_glow():
    # Radius 12 px, 15 px apart, one above the other: joined they cover some 1 500 px,
    # still small enough to be split whatever their outline looks like.
    a = NodeLight("A", 0.0, 0.0, "pwm", 787.0, 0.8)
    b = NodeLight("B", 0.02, 0.074, "pwm", 1015.0, 0.3)
    assert_both_found(a, b, halo=0.1, level=1800.0, radius_m=0.024, exposure_us=2000.0, row_time_us=25.0)


def test_blob_is_not_fooled_by_a_panel_a_tube_or_a_soft_reflection():
    sources = [
        frames.node_source(frames.THREE_NODES[0]),
        frames.panel(0.25, -0.1, 0.1, 0.06, angle=0.4),
        frames.panel(0.05, 0.22, 0.12, 0.015, angle=0.0),
        frames.reflection(-0.05, 0.05),
    ]
    image, (obj,), _ = frames.render(sources, level=500.0, cam=frames.camera(exposure_us=2000.0))
    dets = get_detector("blob").detect(image)
    assert len(dets) == 1
    assert frames.iou(dets[0].bbox, obj["bbox"]) > 0.75


def test_blob_finds_nothing_in_an_empty_noisy_ceiling():
    image, _, _ = frames.render([], optics=Optics(read_noise_dn=4.0, background_dn=40.0, jpeg_quality=60))
    assert get_detector("blob").detect(image) == []


def test_detectors_accept_colour_and_grey_frames_alike():
    image, _, _ = frames.render([frames.node_source(frames.THREE_NODES[1])], level=500.0)
    grey = image[:, :, 1].copy()
    det = get_detector("blob")
    assert len(det.detect(image)) == len(det.detect(grey)) == 1


def test_the_circle_fit_shrugs_off_outliers():
    rng = np.random.default_rng(0)
    t = rng.uniform(0, 2 * np.pi, 80)
    xs, ys = 50 + 20 * np.cos(t) + rng.normal(0, 0.2, 80), 40 + 20 * np.sin(t) + rng.normal(0, 0.2, 80)
    xs[:8] += 9.0  # a tenth of the points on something else
    fit = fit_circle(xs, ys)
    assert abs(fit.cx - 50) < 0.3 and abs(fit.cy - 40) < 0.3 and abs(fit.r - 20) < 0.3
    assert 0.85 < fit.inliers < 0.95


def test_batched_circle_fits_match_one_by_one_fits():
    rng = np.random.default_rng(1)
    groups, xs, ys = [], [], []
    for k, (cx, cy, r) in enumerate([(10, 10, 5), (100, 50, 30), (40, 80, 12)]):
        t = rng.uniform(0, np.pi, 40)  # half circles: Gauss–Newton has work to do
        xs.append(cx + r * np.cos(t) + rng.normal(0, 0.3, 40))
        ys.append(cy + r * np.sin(t) + rng.normal(0, 0.3, 40))
        groups.append(np.full(40, k))
    batch = fit_circles(np.concatenate(xs), np.concatenate(ys), np.concatenate(groups), 3)
    for k in range(3):
        one = fit_circle(xs[k], ys[k])
        assert np.allclose([batch[k].cx, batch[k].cy, batch[k].r], [one.cx, one.cy, one.r])


def test_the_circle_fit_sorts_points_given_out_of_group_order():
    rng = np.random.default_rng(2)
    t = rng.uniform(0, 2 * np.pi, 120)
    group = np.arange(120) % 2  # two circles, their points interleaved
    xs = np.where(group == 0, 30, 90) + 12 * np.cos(t)
    ys = 40 + 12 * np.sin(t)
    fits = fit_circles(xs, ys, group, 2)
    assert [round(f.cx) for f in fits] == [30, 90]
    assert all(abs(f.r - 12) < 1e-6 for f in fits)


def test_a_circle_of_known_radius_is_fitted_from_a_short_arc():
    # An arc of 60° (a band's side): its own radius is loose, its centre at a known radius is not.
    rng = np.random.default_rng(5)
    t = np.linspace(-0.5, 0.5, 12)
    xs, ys = 5.0 + 10.0 * np.cos(t) + rng.normal(0, 0.05, t.size), 7.0 + 10.0 * np.sin(t)
    fit = fit_circle_of_radius(xs, ys, 10.0, 6.0, 6.0)
    assert fit.r == 10.0 and fit.inliers == 1.0 and fit.rms < 0.1
    assert abs(fit.cx - 5.0) < 0.1 and abs(fit.cy - 7.0) < 0.1


def test_the_symmetric_solver_agrees_with_lapack_and_flags_singular_systems():
    rng = np.random.default_rng(3)
    m = rng.normal(size=(5, 3, 3))
    m = m @ m.transpose(0, 2, 1)
    m[4] = 0.0  # singular
    v = rng.normal(size=(5, 3))
    a, b, c, d, e, f = m[:, 0, 0], m[:, 0, 1], m[:, 0, 2], m[:, 1, 1], m[:, 1, 2], m[:, 2, 2]
    x, y, z, regular = _solve_symmetric3(a, b, c, d, e, f, v[:, 0], v[:, 1], v[:, 2])
    assert regular.tolist() == [True, True, True, True, False]
    expected = np.linalg.solve(m[:4], v[:4, :, None])[:, :, 0]
    assert np.allclose(np.stack([x, y, z], axis=1)[:4], expected)


def test_blob_reads_the_rim_blur_where_rows_cross_the_rim_squarely():
    # A small node: rows near its top and bottom cross the rim at a slant, which
    # stretches the blur they see. Smoothed by the detector's σ 0.9 px kernel, the
    # 1.2 px optics give a 1.5 px rim.
    node = NodeLight("A", 0.0, 0.0, "pwm", 1000.0, 0.5)
    optics = Optics(psf_sigma_px=1.2, halo_fraction=0.01, jpeg_quality=None, background_dn=10.0, read_noise_dn=2.0)
    image, obj = frames.render_node(
        node, radius_m=0.02, level=150.0, optics=optics, cam=frames.camera(exposure_us=3000.0)
    )
    (det,) = get_detector("blob").detect(image)
    assert obj["radius"] == pytest.approx(10.0, abs=0.5)
    assert abs(det.extra["edge_sigma"] - 1.5) < 0.3


# The cases below were misses or false alarms of the hard preset; each test checks the
# detector with and without the part that handles it, so it cannot pass by chance.
WITHOUT_THESE_PARTS = {"clipped_cut": None, "min_fill_striped": 0.33, "bands_of_node_size": False}


def test_blob_finds_a_far_overexposed_node_by_its_outline_near_full_scale():
    # Twenty-four times full scale with a wide halo and column blooming: its half
    # height lies out in the glow, which is no circle.
    node = NodeLight("A", 0.0, 0.0, "pwm", 900.0, 0.8)
    optics = Optics(halo_fraction=0.1, halo_sigma_rel=0.5, bloom=0.3, jpeg_quality=None, background_dn=8.0)
    image, obj = frames.render_node(
        node, radius_m=0.03, level=6000.0, optics=optics, cam=frames.camera(row_time_us=28.0, exposure_us=160.0)
    )
    assert best_iou(BlobDetector().detect(image), obj["bbox"]) > 0.5
    assert best_iou(BlobDetector(**WITHOUT_THESE_PARTS).detect(image), obj["bbox"]) < 0.5


@pytest.mark.parametrize(("phase", "psf"), [(0.3, 0.8), (0.1, 1.1)])
def test_blob_finds_a_striped_node_far_over_full_scale_by_its_clipped_rows(phase, psf, monkeypatch):
    # A 20 % pulse ten times over full scale: its stripes clip, and the rows between
    # them are lit only by their blur, as wide as the stripes' chords, not their own.
    node = NodeLight("A", 0.0, 0.0, "pwm", 3000.0, 0.2)
    optics = Optics(psf_sigma_px=psf, halo_fraction=0.03, bloom=0.3, jpeg_quality=None, background_dn=30.0)
    image, obj = frames.render_node(
        node,
        radius_m=0.02,
        phase=phase,
        level=2500.0,
        optics=optics,
        cam=frames.camera(row_time_us=40.0, exposure_us=60.0),
    )
    assert best_iou(BlobDetector().detect(image), obj["bbox"]) > 0.7
    monkeypatch.setattr(BlobDetector, "_verdict_on_clipped_rows", lambda self, frame, c: None)
    monkeypatch.setattr(BlobDetector, "_verdict_unbloomed", lambda self, frame, c: None)  # a looser fit of it
    assert best_iou(BlobDetector().detect(image), obj["bbox"]) < 0.5


@pytest.mark.parametrize(
    ("radius_m", "level", "frequency", "exposure_us", "row_time_us", "phase", "psf", "bloom", "halo", "duty"),
    [
        (0.02, 2958.6, 1190.3, 226.26, 30.519, 0.465, 0.767, 0.583, 0.1, 0.7),
        (0.018, 2417.64, 885.769, 133.045, 38.557, 0.538, 0.615, 0.255, 0.141, 0.5),
    ],
)
def test_blob_finds_a_node_whose_blooming_stretched_it_along_the_columns(
    radius_m, level, frequency, exposure_us, row_time_us, phase, psf, bloom, halo, duty, monkeypatch
):
    # A pulse ten times over full scale with blooming: the charge spilling along the
    # columns fills its short dips and lifts the rows above and below the disk, so its
    # outline is the disk swept up and down, no circle.
    node = NodeLight("A", 0.0, 0.0, "pwm", frequency, duty)
    optics = Optics(
        psf_sigma_px=psf, halo_fraction=halo, halo_sigma_rel=0.5, bloom=bloom, jpeg_quality=None, background_dn=20.0
    )
    image, obj = frames.render_node(
        node,
        radius_m=radius_m,
        phase=phase,
        level=level,
        optics=optics,
        cam=frames.camera(row_time_us=row_time_us, exposure_us=exposure_us),
    )
    assert best_iou(BlobDetector().detect(image), obj["bbox"]) > 0.55  # its half height lies out in the tail
    monkeypatch.setattr(BlobDetector, "_verdict_unbloomed", lambda self, frame, c: None)
    assert best_iou(BlobDetector().detect(image), obj["bbox"]) < 0.5


@pytest.mark.parametrize(("duty", "phase"), [(0.2, 0.225), (0.3, 0.25)])
def test_blob_finds_a_node_that_shows_one_stripe_across_its_cap(duty, phase):
    # 300 Hz read at 40 µs rows: 83 rows a period over a 60-row disk, so one stripe
    # lights only the disk's lower cap (with its blur, under a third of the disk).
    node = NodeLight("A", 0.0, 0.0, "pwm", 300.0, duty)
    optics = Optics(halo_fraction=0.05, halo_sigma_rel=0.5, jpeg_quality=None, background_dn=15.0, read_noise_dn=1.5)
    image, obj = frames.render_node(
        node,
        radius_m=0.06,
        phase=phase,
        level=150.0,
        optics=optics,
        cam=frames.camera(row_time_us=40.0, exposure_us=200.0),
    )
    assert best_iou(BlobDetector().detect(image), obj["bbox"]) > 0.85
    assert best_iou(BlobDetector(min_fill=0.33).detect(image), obj["bbox"]) < 0.5


@pytest.mark.parametrize(("duty", "phase"), [(0.2, 0.7), (0.25, 0.4)])
def test_blob_finds_a_node_that_shows_only_thin_bright_stripes(duty, phase):
    # A 30 µs exposure of a 20 % pulse at 1200 Hz: a few thin stripes down a 100-px disk.
    node = NodeLight("A", 0.0, 0.0, "pwm", 1200.0, duty)
    image, obj = frames.render_node(
        node, radius_m=0.1, phase=phase, level=300.0, cam=frames.camera(row_time_us=20.0, exposure_us=30.0)
    )
    (det,) = BlobDetector().detect(image)
    assert frames.iou(det.bbox, obj["bbox"]) > 0.8
    assert best_iou(BlobDetector(**WITHOUT_THESE_PARTS).detect(image), obj["bbox"]) < 0.5


@pytest.mark.parametrize(("level", "phase"), [(400.0, 0.0), (500.0, 0.225)])
def test_blob_finds_a_small_nodes_one_stripe_on_the_circle_of_the_frames_node_size(level, phase, monkeypatch):
    # One stripe eight rows high across a node of radius 8 px: its sides bend too
    # little to fix its own radius (10-20 % short), but they lie on the circle of the
    # radius the frame's two whole nodes share.
    a = NodeLight("A", 0.0, 0.0, "pwm", 942.0, 0.3)
    b, c = NodeLight("B", 0.2, 0.1, "sin", 762.0, 0.5), NodeLight("C", -0.2, -0.1, "pwm", 1779.0, 0.4)
    sources = [frames.node_source(a, radius_m=0.016, phase=phase)]
    sources += [frames.node_source(b, radius_m=0.016), frames.node_source(c, radius_m=0.016)]
    optics = Optics(psf_sigma_px=1.0, halo_fraction=0.03, bloom=0.3, jpeg_quality=None, background_dn=15.0)
    image, objects, _ = frames.render(
        sources, level=level, optics=optics, cam=frames.camera(row_time_us=34.3, exposure_us=473.0)
    )
    dets = BlobDetector().detect(image)
    assert len(dets) == 3 and all(best_iou(dets, o["bbox"]) > 0.8 for o in objects)
    monkeypatch.setattr(blob, "fit_circle_of_radius", lambda xs, ys, r, cx, cy: None)
    assert best_iou(BlobDetector().detect(image), objects[0]["bbox"]) < 0.5


def test_blob_keeps_one_of_two_overlapping_circles():
    # Two stripe groups of one node, each fitted on its own: their disks overlap,
    # which two nodes' never do; the better one stays.
    frame = SimpleNamespace(w=640, h=480)
    a = make_detection(264.2, 175.4, 7.75, 0.48, 640, 480, points=16)
    b = make_detection(264.2, 169.1, 7.05, 0.43, 640, 480, points=12)
    far = make_detection(420.0, 375.0, 8.0, 0.36, 640, 480, points=40)
    kept = BlobDetector(same_size_nodes=False)._suppress(frame, [b, far, a])
    assert kept == [a, far]


def test_blob_keeps_the_frames_node_size_and_drops_a_stripe_inside_a_node():
    frame = SimpleNamespace(w=640, h=480)
    nodes = [make_detection(100.0 + 150 * i, 200.0, 20.0 + 0.3 * i, 0.5, 640, 480, points=120) for i in range(3)]
    larger = make_detection(300.0, 400.0, 40.0, 0.9, 640, 480, points=200)  # a tube's end, twice the size
    stripe = make_detection(100.0, 185.0, 5.0, 0.95, 640, 480, points=30)  # inside the first node's disk
    found = [stripe, *nodes, larger]
    assert BlobDetector()._suppress(frame, list(found)) == nodes
    assert BlobDetector(same_size_nodes=False)._suppress(frame, list(found)) == [larger, *nodes]
    assert BlobDetector._node_size(frame, nodes) == pytest.approx(20.3)
    assert BlobDetector._node_size(frame, nodes[:1]) is None
    assert BlobDetector._node_size(frame, nodes[:1], single=True) == 20.0  # one whole outline, for bands


@pytest.mark.parametrize(
    ("half_long", "half_short", "angle", "level"), [(0.04, 0.02, 0.05, 900.0), (0.05, 0.025, 0.1, 900.0)]
)
def test_blob_refuses_a_small_panel_whose_rounded_corners_mimic_arcs(half_long, half_short, angle, level, monkeypatch):
    image, _, _ = frames.render(
        [frames.panel(0.1, 0.05, half_long, half_short, angle=angle)],
        level=level,
        cam=frames.camera(exposure_us=2000.0),
    )
    assert BlobDetector().detect(image) == []
    monkeypatch.setattr(blob, "BAR_TILT_DEG", 90.0)  # no test of the bar's tilt: the trimmed sides alone
    assert BlobDetector().detect(image) == []
    monkeypatch.setattr(blob, "STRAIGHT_TRIM", 0.0)  # the sides' straightness judged on all their rows
    assert len(BlobDetector().detect(image)) == 1


@pytest.mark.parametrize(("half_long", "angle"), [(0.04, 0.05), (0.05, 0.1), (0.06, -0.07)])
def test_blob_refuses_a_bar_turned_from_the_rows(half_long, angle, monkeypatch):
    # A node's stripes lie along the rows; a bar turned a few degrees has ends that are
    # no line in x of y, but its rim points all lie on its rectangle.
    image, _, _ = frames.render(
        [frames.panel(0.1, 0.05, half_long, 0.5 * half_long, angle=angle)],
        level=900.0,
        cam=frames.camera(exposure_us=2000.0),
    )
    monkeypatch.setattr(blob, "STRAIGHT_TRIM", 0.0)  # the straightness test alone would let it pass
    assert BlobDetector().detect(image) == []
    monkeypatch.setattr(blob, "BAR_TILT_DEG", 90.0)
    assert len(BlobDetector().detect(image)) == 1


def test_a_nodes_middle_stripe_on_a_turned_rectangle_is_no_bar():
    # Rim points of a hard frame's node (radius 17.4 px): one bright stripe across its
    # middle, the left ends of its two top rows missing. They lie on a rectangle
    # turned 3.5° (a 1 px bulge is within its tolerance), but on their circle closer.
    pts = [[48.2, 442.0], [48.5, 443.0], [15.11, 444.0], [48.72, 444.0], [14.89, 445.0], [48.91, 445.0]]
    pts += [[14.72, 446.0], [49.11, 446.0], [14.59, 447.0], [49.26, 447.0], [14.53, 448.0], [49.34, 448.0]]
    pts += [[14.55, 449.0], [49.32, 449.0], [14.62, 450.0], [49.27, 450.0], [14.68, 451.0], [49.22, 451.0]]
    pts += [[14.77, 452.0], [49.04, 452.0], [14.95, 453.0], [48.76, 453.0], [15.24, 454.0], [48.49, 454.0]]
    c = _rim_candidate(np.array(pts))
    detector = BlobDetector()
    assert detector._rectangle_tilt(c) >= blob.BAR_TILT_DEG
    assert not detector._tilted_bar(c, c.fit)


@pytest.mark.parametrize(("x", "angle", "half_long"), [(-0.68, 0.6, 0.05), (-0.675, 1.0, 0.05), (-0.655, 0.8, 0.03)])
def test_blob_refuses_a_small_panels_corner_the_frame_cuts(x, angle, half_long, monkeypatch):
    # A tilted panel's corner poking 6-10 px into the frame: its two straight sides fit
    # a circle of radius 6-9 px within the 0.75 px floor of the RMS, not within 5 % of r.
    image, _, _ = frames.render(
        [frames.panel(x, 0.05, half_long, 0.5 * half_long, angle=angle)],
        level=900.0,
        cam=frames.camera(exposure_us=2000.0),
    )
    assert BlobDetector().detect(image) == []
    monkeypatch.setattr(blob, "HALF_DISK_BLUR_PX", -1e9)  # no candidate counts as cut to its half
    assert len(BlobDetector().detect(image)) == 1


@pytest.mark.parametrize(("x", "level"), [(-0.645, 2000.0), (-0.64, 300.0), (-0.64, 2000.0), (-0.635, 600.0)])
def test_blob_finds_a_small_node_the_frame_cuts_to_its_half(x, level):
    # A node of radius 8 px, a quarter to two thirds of it in the frame: its arc holds
    # to its circle within 5 % of the radius, clipped or not.
    node = NodeLight("A", x, 0.05, "pwm", 2000.0, 0.5)
    image, obj = frames.render_node(node, radius_m=0.016, level=level, cam=frames.camera(exposure_us=2000.0))
    assert best_iou(BlobDetector().detect(image), obj["bbox"]) > 0.6


def _rim_candidate(points: np.ndarray) -> blob._Candidate:
    """A candidate whose rim points are ``points`` (rows' left and right ends)."""
    c = blob._Candidate([1], np.zeros((1, 1), np.int32), 0, 0, 0, 0, 1, 1)
    c.xs, c.ys = points[:, 0].copy(), points[:, 1].copy()
    c.fit = fit_circle(c.xs, c.ys)
    return c


def _row_ends(inside, y0: int, y1: int, x0: float, x1: float) -> np.ndarray:
    """Left and right ends of each row's run of ``inside`` (x, y -> bool), 0.05 px steps."""
    xs = np.arange(x0, x1, 0.05)
    ends = []
    for y in range(y0, y1):
        lit = xs[inside(xs, float(y))]
        if lit.size:
            ends += [(lit[0], y), (lit[-1], y)]
    return np.array(ends)


@pytest.mark.parametrize("angle", [0.0, 0.35, 0.8, 1.3])
def test_a_panel_at_any_angle_is_fixture_shaped_and_not_split(angle):
    c, s = np.cos(angle), np.sin(angle)

    def panel(x, y):
        u, v = (x - 100) * c + (y - 100) * s, -(x - 100) * s + (y - 100) * c
        return (np.abs(u) <= 45) & (np.abs(v) <= 14)

    assert BlobDetector()._fixture_shaped(_rim_candidate(_row_ends(panel, 40, 160, 40, 160)))


@pytest.mark.parametrize("gap", [0.0, 6.0, 20.0])
def test_nodes_joined_by_a_glow_are_not_fixture_shaped(gap):
    r = 20.0

    def two_disks(x, y):
        a = (x - 60) ** 2 + (y - 60) ** 2 <= r * r
        b = (x - 60 - 2 * r - gap) ** 2 + (y - 60) ** 2 <= r * r
        bridge = (x >= 60) & (x <= 60 + 2 * r + gap) & (np.abs(y - 60) <= 4)  # the glow between them
        return a | b | bridge

    assert not BlobDetector()._fixture_shaped(_rim_candidate(_row_ends(two_disks, 35, 86, 30, 150)))


def test_a_saturated_panel_gets_neither_a_second_look_nor_a_split(monkeypatch):
    # Square to the rows, so the shrunk frame's test for a tilted panel leaves it to the verdict.
    sources = [frames.node_source(frames.THREE_NODES[0]), frames.panel(0.2, -0.1, 0.12, 0.05, angle=0.0)]
    image, (obj,), _ = frames.render(sources, level=2000.0, cam=frames.camera(exposure_us=2000.0))
    looked = []
    monkeypatch.setattr(BlobDetector, "_verdict_near_the_top", lambda self, frame, c: looked.append(c) or None)
    monkeypatch.setattr(BlobDetector, "_split", lambda self, frame, c: looked.append(c) or [])
    refused = []
    verdict = BlobDetector._verdict

    def spy(self, frame, c, allow_straight=False):
        det = verdict(self, frame, c, allow_straight)
        if det is None and c.peak >= blob.CLIPPED_DN and c.x1 - c.x0 > 80:
            refused.append(c)
        return det

    monkeypatch.setattr(BlobDetector, "_verdict", spy)
    dets = get_detector("blob").detect(image)
    assert len(dets) == 1 and frames.iou(dets[0].bbox, obj["bbox"]) > 0.7
    assert refused, "the panel was measured and refused"
    assert not looked


def test_a_part_beyond_a_nodes_circle_is_never_merged_with_it(monkeypatch):
    def part(x0, y0, x1, y1, fit=None):
        c = blob._Candidate([1], np.zeros((1, 1), np.int32), 0, 0, x0, y0, x1, y1, 4)
        c.fit = fit
        return c

    node = part(80, 80, 120, 120, Fit(100.0, 100.0, 20.0, 0.3, 0.95, 60))
    stripe = part(84, 120, 116, 128)  # its lower stripe, inside its circle
    panel = part(70, 124, 200, 170)  # a panel below it, far beyond
    detector = BlobDetector()
    assert not detector._outside_circle(node, stripe) and not detector._outside_circle(stripe, node)
    assert detector._outside_circle(node, panel)
    assert not detector._outside_circle(panel, node)  # the panel is no circle to judge by
    measured = []
    monkeypatch.setattr(BlobDetector, "_measure", lambda self, frame, c: measured.append(c.labels))
    detector._group(None, [node, panel])
    assert measured == []


@pytest.mark.parametrize("angle", [0.3, 0.8, 1.2, 2.0])
def test_a_tilted_panel_is_told_on_the_shrunk_frame_and_never_measured(monkeypatch, angle):
    node = frames.THREE_NODES[0]
    sources = [frames.node_source(node), frames.panel(0.2, -0.1, 0.12, 0.04, angle=angle)]
    image, (obj,), _ = frames.render(sources, level=400.0, cam=frames.camera(exposure_us=150.0))  # striped node
    told = []
    tilted = BlobDetector._tilted_panels
    monkeypatch.setattr(
        BlobDetector,
        "_tilted_panels",
        lambda self, labels, stats, ids: told.append(
            [tuple(stats[i, :4] * 4) for i in tilted(self, labels, stats, ids)]
        )
        or tilted(self, labels, stats, ids),
    )
    widest = []
    measure = BlobDetector._measure_all
    monkeypatch.setattr(
        BlobDetector,
        "_measure_all",
        lambda self, frame, cands, cut=0.5: widest.extend(c.x1 - c.x0 for c in cands)
        or measure(self, frame, cands, cut),
    )
    dets = get_detector("blob").detect(image)
    assert len(dets) == 1 and frames.iou(dets[0].bbox, obj["bbox"]) > 0.7
    (panels,) = told
    assert len(panels) == 1  # the panel, not the node nor its stripes
    x, y, w, h = panels[0]
    assert not (x <= obj["center"][0] <= x + w and y <= obj["center"][1] <= y + h)
    assert max(widest) < 2.5 * obj["radius"] + 16  # no window as wide as the panel was read
