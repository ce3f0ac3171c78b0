"""The compiled kernels against the NumPy code they replaced (``numpy_reference``),
on random inputs and the edge cases the detector meets: empty and dim rows, a
node cut by the frame's edge, saturated rows, degenerate point sets."""

import math

import cv2
import numpy as np
import pytest

from detection import fingerprint_kernels as fk
from detection.detectors import kernels
from detection.detectors.base import LazyGray
from detection.detectors.blob import RIM_TAPS
from detection.fingerprint import (
    BLOOM_FIT_MIN_R2,
    HALO_FAR,
    HALO_NEAR,
    HALO_REACH,
    MIN_ROWS,
    REFINE_OFFSETS,
    SATURATED_DN,
    halo_profile,
    row_profile,
)
from detection.fingerprint_kernels import (
    colliding_harmonics,
    duty_and_squareness,
    explained_variance,
    harmonic_peak,
    levels_and_detrended,
    quadratic_basis,
    refine_frequency,
    stripe_levels,
    stripe_period,
)
from detection.tests import numpy_reference as ref


def _window(rng, h, w, cx, cy, r, level=120.0, background=30.0, saturate=False, stripes=False):
    """A node's smoothed window (float32): a soft-edged disk, optional stripes and clipping."""
    yy, xx = np.mgrid[0:h, 0:w]
    d = np.hypot(xx - cx, yy - cy) - r
    disk = 1.0 / (1.0 + np.exp(d / 0.8))
    if stripes:
        disk *= (np.sin(yy / 2.3) > -0.2).astype(float) * 0.9 + 0.1
    img = background + level * disk + rng.normal(0, 1.5, (h, w))
    if saturate:
        img = np.minimum(img, background + 0.6 * level)
    return img.astype(np.float32)


def _windows(rng, frame_w):
    """Windows of several candidates: plain, striped, saturated, cut by the frame's
    left and right edges, flat (no lit rows), with empty rows (below contrast)."""
    cases = [
        dict(x0=40, y0=30, h=30, w=32, cx=16, cy=15, r=10),
        dict(x0=100, y0=10, h=44, w=40, cx=20, cy=22, r=16, stripes=True),
        dict(x0=200, y0=60, h=26, w=26, cx=13, cy=13, r=9, saturate=True),
        dict(x0=0, y0=80, h=30, w=20, cx=4, cy=15, r=11),  # cut by the left edge
        dict(x0=frame_w - 18, y0=5, h=30, w=18, cx=14, cy=15, r=11),  # cut by the right edge
        dict(x0=300, y0=100, h=12, w=12, cx=6, cy=6, r=0.0, level=0.0),  # flat: nothing lit
        dict(x0=400, y0=120, h=40, w=30, cx=15, cy=10, r=8),  # lower rows empty
    ]
    flats, boxes = [], []
    for c in cases:
        win = _window(
            rng,
            c["h"],
            c["w"],
            c["cx"],
            c["cy"],
            c["r"],
            level=c.get("level", 120.0),
            saturate=c.get("saturate", False),
            stripes=c.get("stripes", False),
        )
        local = float(np.quantile(win, 0.1))
        flats.append(win.ravel())
        boxes.append((c["x0"], c["y0"], c["w"], c["h"], local))
    return flats, boxes


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_rim_points_match_the_numpy_reference(seed):
    rng = np.random.default_rng(seed)
    frame_w = 640
    flats, boxes = _windows(rng, frame_w)
    cut = (0.5, 0.5, 0.85, 0.7)[seed]
    want = ref.rim_points_reference(flats, boxes, 18.0, frame_w, 4, cut)
    box = np.ascontiguousarray(np.array([b[:4] for b in boxes], np.intp).T)  # as the detector passes them
    local = np.array([b[4] for b in boxes])
    got = kernels.rim_points(np.concatenate(flats), box[0], box[1], box[2], box[3], local, 18.0, frame_w, 4, cut)
    peaks, xs, ys, blur, group = got
    assert xs.size > 50
    np.testing.assert_array_equal(peaks, want[0])
    np.testing.assert_array_equal(group, want[4])
    np.testing.assert_array_equal(ys, want[2])
    np.testing.assert_allclose(xs, want[1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(blur, want[3], rtol=1e-6)
    # Nothing on the frame's border, nothing from the flat window (index 5).
    assert xs.min() > 0 and xs.max() < frame_w - 1
    assert 5 not in set(group.tolist())


def test_a_run_that_ends_against_the_candidates_mask_gives_no_rim_point():
    # One 12-px row: background 10, a lit run whose right end meets pixels the mask
    # set to the background exactly (where the coarse mask fell short of the light).
    local = 10.0
    row = np.array([10.5, 11.0, 40.0, 200.0, 200.0, 200.0, 200.0, 200.0, local, local, local, local], np.float32)
    box = [np.array([100], np.intp), np.array([50], np.intp), np.array([12], np.intp), np.array([1], np.intp)]
    _, xs, _, _, _ = kernels.rim_points(row, *box, np.array([local]), 18.0, 640, 4, 0.5)
    assert xs.tolist() == pytest.approx([102.406], abs=0.001)  # the left rim only
    row[8] = 10.25  # a real dark pixel there: the right end is a rim point again
    _, xs, _, _, _ = kernels.rim_points(row, *box, np.array([local]), 18.0, 640, 4, 0.5)
    assert len(xs) == 2


def test_rim_points_of_no_rows_are_empty():
    empty = np.empty(0, np.intp)
    peaks, xs, ys, blur, group = kernels.rim_points(
        np.empty(0, np.float32), empty, empty, empty, empty, np.empty(0), 18.0, 640, 4, 0.5
    )
    assert peaks.size == xs.size == ys.size == blur.size == group.size == 0


def _random_labels(seed):
    """A random label image and the labels of one candidate in it, at scale ``k``
    (with k = 1 the label image is a split's sub-image, placed inside the frame)."""
    rng = np.random.default_rng(seed)
    k = [1, 2, 4][seed % 3]
    labels_img = rng.integers(0, 4, (30, 40)).astype(np.int32)
    labels = np.array([1, 3] if seed % 2 else [2], np.int32)
    ox, oy = (8, 4) if k == 1 else (0, 0)
    return rng, k, labels_img, labels, ox, oy


@pytest.mark.parametrize("seed", range(6))
def test_window_mask_and_background_match_the_numpy_reference(seed):
    rng, k, labels_img, labels, ox, oy = _random_labels(seed)
    x0, y0 = int(rng.integers(0, 20)) * 1 + 3, int(rng.integers(0, 12)) + 1
    hh, ww = int(rng.integers(1, 30)), int(rng.integers(1, 40))
    roi = rng.integers(0, 256, (hh, ww)).astype(np.uint8)
    smooth = rng.normal(100, 10, (hh, ww)).astype(np.float32)
    fallback = 17.0
    want_local = ref.window_background_reference(roi, fallback)
    want = smooth.copy()
    mask = ref.own_mask_reference(labels_img, labels, k, ox, oy, x0, y0, x0 + ww, y0 + hh, 4)
    np.copyto(want, np.float32(want_local), where=mask == 0)
    frame = rng.integers(0, 256, (y0 + hh + 3, x0 + ww + 5)).astype(np.uint8)
    frame[y0 : y0 + hh, x0 : x0 + ww] = roi  # read in place
    got_local = kernels.window_background_and_mask(frame, smooth, labels_img, labels, k, ox, oy, x0, y0, 4, fallback)
    assert got_local == want_local
    np.testing.assert_array_equal(smooth, want)


@pytest.mark.parametrize("seed", range(6))
def test_share_beyond_matches_the_numpy_reference(seed):
    rng = np.random.default_rng(seed)
    k = [1, 2, 4][seed % 3]
    labels_img = (rng.random((30, 40)) < 0.3).astype(np.int32) * 2
    ox, oy = (5, 7) if k == 1 else (0, 0)
    x0, y0 = 6, 9
    x1, y1 = x0 + int(rng.integers(1, 60)), y0 + int(rng.integers(1, 40))
    cx, cy, reach = x0 + 10.0, y0 + 8.0, float(rng.uniform(2, 20))
    ys, xs = np.nonzero(ref.own_mask_reference(labels_img, np.array([2]), k, ox, oy, x0, y0, x1, y1))
    want = 1.0 if xs.size == 0 else float(np.mean(np.hypot(xs + x0 - cx, ys + y0 - cy) > reach))
    got = kernels.share_beyond(labels_img, np.array([2], np.int32), k, ox, oy, x0, y0, x1, y1, cx, cy, reach)
    assert got == pytest.approx(want, abs=1e-12)


def _point_groups(rng):
    """Groups of rim points: clean circles, arcs with outliers, too few points,
    an empty group, collinear points (a singular fit)."""
    xs, ys, group = [], [], []
    specs = [
        ("circle", 40, 30.0, 20.0, 12.0),
        ("arc", 30, 100.0, 50.0, 25.0),
        ("few", 4, 10.0, 10.0, 5.0),
        ("empty", 0, 0.0, 0.0, 0.0),
        ("line", 12, 0.0, 0.0, 0.0),
        ("outliers", 50, 200.0, 80.0, 18.0),
    ]
    for k, (kind, n, cx, cy, r) in enumerate(specs):
        if kind == "line":
            x = np.arange(n, dtype=float)  # integers: the singular system is exactly so
            y = 2 * x + 1
        else:
            t = rng.uniform(0, np.pi if kind == "arc" else 2 * np.pi, n)
            x, y = cx + r * np.cos(t) + rng.normal(0, 0.2, n), cy + r * np.sin(t) + rng.normal(0, 0.2, n)
            if kind == "outliers":
                x[: n // 6] += rng.uniform(3, 8, n // 6)
        xs.append(x)
        ys.append(y)
        group.append(np.full(n, k, np.intp))
    return np.concatenate(xs), np.concatenate(ys), np.concatenate(group), len(specs)


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("clean_only", [False, True])
def test_circle_fits_match_the_numpy_reference(seed, clean_only):
    rng = np.random.default_rng(seed)
    xs, ys, group, count = _point_groups(rng)
    if clean_only:  # every outline clean: the algebraic fit stands
        keep = group == 0
        xs, ys, group, count = xs[keep], ys[keep], group[keep], 1
    want = ref.fit_circles_reference(xs, ys, group, count)
    rows, has = kernels.fit_circles_grouped(xs, ys, group, count, 1)
    assert has.tolist() == [f is not None for f in want]
    for row, f in zip(rows, want, strict=True):
        if f is not None:
            np.testing.assert_allclose(row, [f.cx, f.cy, f.r, f.rms, f.inliers, f.n], rtol=1e-9, atol=1e-9)


def test_circle_fits_of_no_points_are_none():
    rows, has = kernels.fit_circles_grouped(np.empty(0), np.empty(0), np.empty(0, np.intp), 3, 1)
    assert not has.any()


@pytest.mark.parametrize("seed", range(4))
def test_rim_blur_and_extent_match_the_numpy_reference(seed):
    rng = np.random.default_rng(seed)
    xs, ys, group, count = _point_groups(rng)
    blur = rng.uniform(0.5, 3.0, xs.size).astype(np.float32)
    fit_cx = np.array([30.0, 100.0, 0.0, 0.0, 0.0, 200.0])
    fit_r = np.array([12.0, 25.0, 0.0, 0.0, 0.0, 18.0])  # 0: no fit
    fits = np.zeros((count, 6))
    fits[:, 0], fits[:, 2] = fit_cx, fit_r
    got = kernels.rim_blur_and_extent(xs, ys, blur, group, count, fits, fit_r > 0)
    np.testing.assert_array_equal(got[:, 0], ref.rim_blur_reference(xs, blur, group, count, fit_cx, fit_r))
    for k in range(count):
        sel = group == k
        assert got[k, 5] == sel.sum()
        if sel.any():
            assert got[k, 1:5].tolist() == [xs[sel].min(), ys[sel].min(), xs[sel].max(), ys[sel].max()]


@pytest.mark.parametrize("seed", range(4))
def test_shape_measurements_match_the_numpy_reference(seed):
    rng = np.random.default_rng(seed)
    t = rng.uniform(0, 2 * np.pi, 60)
    a, b = 20.0, 20.0 * rng.uniform(0.7, 1.0)  # an ellipse, or nearly a circle
    xs, ys = 50 + a * np.cos(t) + rng.normal(0, 0.3, 60), 40 + b * np.sin(t)
    if seed == 3:  # a straight-sided band
        xs = np.where(xs > 50, 68.0, 32.0) + rng.normal(0, 0.2, 60)
    cx, cy, r = 50.0, 40.0, 0.5 * (a + b)
    amp = kernels.ellipse_amplitude(xs, ys, cx, cy, r)
    assert amp == pytest.approx(ref.ellipse_amplitude_reference(xs, ys, cx, cy, r), rel=1e-9)
    np.testing.assert_allclose(
        kernels.side_straightness(xs, ys, cx, cy, r), ref.side_straightness_reference(xs, ys, cx, cy, r), rtol=1e-9
    )


def test_shape_measurements_of_degenerate_points():
    xs = ys = np.full(10, 5.0)  # all on the centre: no angle, singular
    assert math.isnan(kernels.ellipse_amplitude(xs, ys, 5.0, 5.0, 3.0))
    assert math.isnan(ref.ellipse_amplitude_reference(xs, ys, 5.0, 5.0, 3.0))
    assert kernels.side_straightness(np.empty(0), np.empty(0), 0.0, 0.0, 1.0).tolist() == [[0.0] * 3] * 2


@pytest.mark.parametrize(
    ("cx", "cy", "r"), [(50.0, 40.0, 10.0), (3.0, 40.0, 10.0), (95.5, 2.2, 12.3), (-5.0, -5.0, 8.0), (50.0, 40.0, 0.0)]
)
def test_disk_area_matches_the_numpy_reference(cx, cy, r):
    got = kernels.disk_area_rows(cx, cy, r, 100, 80)
    assert got == pytest.approx(ref.disk_area_in_frame_reference(cx, cy, r, 100, 80), abs=1e-9)


@pytest.mark.parametrize(
    ("cx", "cy", "radius"),
    [
        (60.3, 40.7, 20.0),
        (2.0, 40.0, 15.0),  # cut by the frame's left edge
        (117.0, 5.0, 14.0),  # cut by its right and top edges
        (60.0, 78.5, 10.0),
        (60.0, 40.0, 0.5),  # too small: no rows
        (-30.0, 40.0, 5.0),  # outside the frame
    ],
)
def test_row_profile_matches_the_numpy_reference(cx, cy, radius):
    rng = np.random.default_rng(0)
    gray = rng.integers(0, 256, (80, 120)).astype(np.uint8)
    gray[30:35] = 255  # saturated rows
    prof, first = row_profile(gray, cx, cy, radius)
    np.testing.assert_array_equal(prof, ref.row_profile_reference(gray, cx, cy, radius))
    assert first == max(0, math.ceil(cy - 0.92 * radius))


@pytest.mark.parametrize("channels", [3, 4])
@pytest.mark.parametrize(("cx", "cy", "radius"), [(60.0, 40.0, 30.0), (2.0, 40.0, 15.0), (117.0, 5.0, 14.0)])
def test_a_colour_frames_row_profile_is_that_of_its_gray(channels, cx, cy, radius):
    rng = np.random.default_rng(channels)
    image = rng.integers(0, 256, (80, 120, channels), dtype=np.uint8)
    image[30:35] = 255  # saturated rows
    gray = cv2.cvtColor(image, cv2.COLOR_BGRA2GRAY if channels == 4 else cv2.COLOR_BGR2GRAY)
    lazy = LazyGray(image)
    assert lazy.colour() is not None  # read by the colour kernel
    np.testing.assert_array_equal(row_profile(lazy, cx, cy, radius)[0], row_profile(gray, cx, cy, radius)[0])
    assert row_profile(lazy, cx, cy, radius)[1] == row_profile(gray, cx, cy, radius)[1]
    green = LazyGray(image)
    green._green = True  # as a frame over GREEN_FOR_GRAY_PX is read
    np.testing.assert_array_equal(
        row_profile(green, cx, cy, radius)[0], row_profile(image[:, :, 1].copy(), cx, cy, radius)[0]
    )


@pytest.mark.parametrize(
    ("cx", "cy", "radius"),
    [
        (60.3, 40.7, 20.0),  # rows 30-34 from the right band alone
        (8.0, 60.0, 15.0),  # its left band beyond the frame's edge
        (8.0, 40.0, 15.0),  # and its right one clipped in rows 30-34: none
        (100.2, 12.0, 9.0),  # its right band cut by the edge, and its top rows
        (60.0, 40.0, 3.0),  # too few rows
        (60.0, 40.0, 70.0),  # no band inside the frame
    ],
)
def test_the_halo_profile_matches_the_numpy_reference(cx, cy, radius):
    rng = np.random.default_rng(1)
    gray = rng.integers(0, 256, (80, 120)).astype(np.uint8)
    gray[30:35, :60] = 255  # clipped rows on the left: the right band's pixels alone
    expected = ref.halo_profile_reference(gray, cx, cy, radius, HALO_NEAR, HALO_FAR, HALO_REACH, SATURATED_DN)
    if expected is not None and expected.size < MIN_ROWS:
        expected = None
    prof = halo_profile(gray, cx, cy, radius)
    if expected is None:
        assert prof is None
    else:
        np.testing.assert_allclose(prof, expected, rtol=1e-12)


def test_a_row_with_no_halo_pixel_leaves_no_halo_profile():
    gray = np.full((80, 120), 40, np.uint8)
    gray[38, :] = 255  # a row clipped across the frame
    assert halo_profile(gray, 60.0, 40.0, 20.0) is None
    gray[38, :] = 40
    np.testing.assert_array_equal(halo_profile(gray, 60.0, 40.0, 20.0), 40.0)


@pytest.mark.parametrize("channels", [3, 4])
def test_a_colour_frames_halo_profile_is_that_of_its_gray(channels):
    rng = np.random.default_rng(channels)
    image = rng.integers(0, 235, (80, 120, channels), dtype=np.uint8)
    gray = cv2.cvtColor(image, cv2.COLOR_BGRA2GRAY if channels == 4 else cv2.COLOR_BGR2GRAY)
    np.testing.assert_array_equal(halo_profile(LazyGray(image), 60.3, 40.7, 20.0), halo_profile(gray, 60.3, 40.7, 20.0))


def _profiles():
    rng = np.random.default_rng(5)
    out = []
    for n, period, duty in [(40, 9.0, 0.5), (120, 13.3, 0.3), (25, 6.1, 0.7), (200, 31.0, 0.5), (9, 4.0, 0.5)]:
        t = np.arange(n)
        pwm = ((t / period) % 1.0 < duty).astype(float)
        out.append(80 + 100 * pwm + 0.05 * (t - n / 2) ** 2 / n + rng.normal(0, 2, n))
    out.append(np.full(30, 200.0))  # saturated, flat
    return out


@pytest.mark.parametrize("aliased", [False, True])
@pytest.mark.parametrize("index", range(6))
def test_fingerprint_stages_match_the_numpy_reference(index, aliased):
    prof = _profiles()[index]
    n = prof.size
    lo_i, hi_i = int(0.05 * (n - 1)), int(round(0.95 * (n - 1)))
    lo, hi, y = levels_and_detrended(prof, lo_i, hi_i, quadratic_basis(n))
    srt = np.sort(prof)
    assert (lo, hi) == (srt[lo_i], srt[hi_i])
    np.testing.assert_allclose(y, prof - ref.baseline(n) @ (ref.baseline(n).T @ prof), atol=1e-9)
    size = 1 << math.ceil(math.log2(8 * n))
    f = harmonic_peak(np.fft.rfft(y, size), n, size, aliased)
    assert f == pytest.approx(ref.harmonic_peak_reference(y, aliased), rel=1e-12)
    freqs = np.array([0.05, 0.11, 0.2, 0.3])  # the upper two alias their harmonics
    np.testing.assert_allclose(
        explained_variance(y, quadratic_basis(n), freqs, aliased), ref.explained_reference(y, freqs, aliased), rtol=1e-7
    )
    if f > 0:
        got = refine_frequency(y, quadratic_basis(n), f, REFINE_OFFSETS, aliased)
        np.testing.assert_allclose(got[:3], ref.refine_reference(y, f, aliased=aliased), rtol=1e-7)
        assert got[3] == pytest.approx(float(y @ y))
        # The period search in one call, its FFT compiled in (no octave check): the same,
        # but for the last bits of the FFT (rocket-fft's pocketfft plans, not NumPy's).
        *search, refined = stripe_period(y, aliased, REFINE_OFFSETS, 0.0, np.inf, 0.5, 0.45)
        assert refined and search == pytest.approx(got, rel=1e-12)
    else:
        assert stripe_period(y, aliased, REFINE_OFFSETS, 0.0, np.inf, 0.5, 0.45)[0] == f
    span = max(2, n // 2)
    mid, z = 0.5 * (lo + hi), (prof - lo) / max(hi - lo, 1e-6)
    assert duty_and_squareness(prof, span, lo, hi) == pytest.approx(
        ((prof[:span] > mid).mean(), ((z < 0.2) | (z > 0.8)).mean())
    )


@pytest.mark.parametrize("n", [3, 4, 8, 9, 40, 401])
def test_the_closed_form_baseline_is_an_orthonormal_basis_of_the_quadratics(n):
    basis = quadratic_basis(n)
    np.testing.assert_allclose(basis.T @ basis, np.eye(3), atol=1e-12)
    qr = ref.baseline(n)  # by QR: the same span, so the same projection
    np.testing.assert_allclose(basis @ basis.T, qr @ qr.T, atol=1e-12)


@pytest.mark.parametrize("clip", [False, True])
@pytest.mark.parametrize("index", range(5))
def test_the_reading_rows_and_levels_are_the_profiles_slices_as_python_cuts_them(index, clip):
    prof = _profiles()[index]
    if clip:
        prof = np.minimum(prof, 236.0 if prof.max() >= 236.0 else prof.max())
        prof[prof.size // 2] = 240.0  # a clipped row
    first, cy, radius, height = 50, 50 + prof.size / 2, prof.size / 1.84, 1000
    n, m0, m1, model_first, start, lo, hi, y, crossings = stripe_levels(
        prof, first, cy, radius, height, 0.8, 0.92, 235.0, 0.15
    )
    rows, model, model_row = prof, prof, first
    if clip:  # the rows within 0.8 of the radius, the model's within 0.92 (as fingerprint cut them)
        r0, r1 = max(0, math.ceil(cy - 0.8 * radius)), min(height, math.floor(cy + 0.8 * radius) + 1)
        w0, w1 = max(0, math.ceil(cy - 0.92 * radius)), min(height, math.floor(cy + 0.92 * radius) + 1)
        rows, model, model_row = prof[r0 - first : r1 - first], prof[w0 - first : w1 - first], w0
    assert (n, model_first) == (rows.size, model_row)
    np.testing.assert_array_equal(prof[start : start + n], rows)
    np.testing.assert_array_equal(prof[m0:m1], model)
    want_lo, want_hi, want_y = levels_and_detrended(
        rows, int(0.05 * (n - 1)), int(round(0.95 * (n - 1))), quadratic_basis(n)
    )
    assert (lo, hi) == (want_lo, want_hi)
    np.testing.assert_array_equal(y, want_y)
    mid, band = 0.5 * (lo + hi), 0.15 * max(hi - lo, 1e-6)
    side = [1 if v > mid + band else -1 for v in rows if abs(v - mid) > band]
    assert crossings == sum(a != b for a, b in zip(side, side[1:], strict=False))


def _clipped_pulse_train(period, n, phase, duty=0.4, exposure=1.7):
    """Rows' exposure-window means of a pulse train far over full scale, clipped."""
    t = np.arange(n)[:, None] + np.linspace(0.0, exposure, 64)[None, :]
    on = ((t / period + phase) % 1.0 < duty).mean(axis=1)
    return np.minimum(20.0 + 600.0 * on, 253.0)


@pytest.mark.parametrize("period", [3.95, 4.06])
@pytest.mark.parametrize("n", [45, 60])
@pytest.mark.parametrize("phase", [0.0, 0.3, 0.6])
def test_a_period_near_four_rows_is_not_pulled_onto_four(period, n, phase):
    # The 3rd harmonic of a 4.06-row period folds to 1 - 3f, within 1/n of f; fitted,
    # a frequency whose folded 3rd lands on the profile's fundamental explained it
    # about as well as that fundamental, and the refinement read 1.4-1.6 % off
    # (3.99 rows for 4.06: hard 444469 f45).
    prof = _clipped_pulse_train(period, n, phase)
    basis = quadratic_basis(n)
    _, _, y = levels_and_detrended(prof, int(0.05 * (n - 1)), int(round(0.95 * (n - 1))), basis)
    size = 1 << math.ceil(math.log2(8 * n))
    f = harmonic_peak(np.fft.rfft(y, size), n, size, True)
    got = refine_frequency(y, basis, f, REFINE_OFFSETS, True)
    assert got[0] * period == pytest.approx(1.0, abs=0.006)
    np.testing.assert_allclose(got[:3], ref.refine_reference(y, f, aliased=True), rtol=1e-7)


@pytest.mark.parametrize(
    ("f", "n", "aliased", "dropped"),
    [
        (0.246, 45, True, 2),  # 3rd folds to 0.262: onto the fundamental
        (0.236, 45, True, 0),  # 0.292: 1.3/n from it
        (0.334, 45, True, 1),  # 2nd folds to 0.332 (the 3rd sits near 0)
        (0.201, 45, True, 2),  # 3rd folds to 0.397, onto the 2nd (0.402)
        (0.246, 45, False, 0),  # folded harmonics are not fitted at all
        (0.246, 120, True, 0),  # 120 rows tell 0.246 from 0.262
        (0.1, 45, True, 0),
    ],
)
def test_colliding_harmonics(f, n, aliased, dropped):
    assert colliding_harmonics(f, n, aliased) == dropped == ref.colliding_reference(f, n, aliased)


def test_a_profile_too_short_for_the_band_has_no_peak():
    y = np.array([1.0, -1.0])  # no bin between 1/n and 0.45 cycles a row
    assert harmonic_peak(np.fft.rfft(y, 16), 2, 16, False) == -1.0 == ref.harmonic_peak_reference(y)


@pytest.mark.parametrize("shape", [(64, 64), (1, 7), (2, 3), (5, 5), (130, 40), (3, 1)])
def test_the_window_smoothing_matches_opencv(shape):
    rng = np.random.default_rng(shape[0] * 1000 + shape[1])
    roi = rng.integers(0, 256, shape).astype(np.uint8)
    roi[0] = 255  # a saturated row
    out = np.empty(shape, np.float32)
    kernels.gaussian5(roi, 0, 0, RIM_TAPS, out)
    np.testing.assert_allclose(out, cv2.sepFilter2D(roi, cv2.CV_32F, RIM_TAPS, RIM_TAPS), rtol=1e-6, atol=1e-4)
    frame = np.pad(roi, ((3, 2), (5, 1)))  # the window read in place in a larger frame
    inside = np.empty(shape, np.float32)
    kernels.gaussian5(frame, 5, 3, RIM_TAPS, inside)
    np.testing.assert_array_equal(inside, out)


def test_all_windows_at_once_match_one_window_at_a_time():
    rng = np.random.default_rng(9)
    labels_img = rng.integers(0, 5, (40, 50)).astype(np.int32)
    gray = rng.integers(0, 256, (160, 200)).astype(np.uint8)
    boxes = [(0, 0, 30, 20), (40, 8, 25, 33), (150, 100, 50, 60)]  # the first on the frame's corner
    labels = [[1], [2, 4], [3]]
    box = np.ascontiguousarray(np.array(boxes, np.intp).T)
    starts = np.array([0, 1, 3, 4], np.intp)
    values = np.array([1, 2, 4, 3], np.int32)
    v, local = kernels.smooth_and_mask_windows(
        gray, box[0], box[1], box[2], box[3], labels_img, values, starts, 4, 0, 0, 4, 21.0, RIM_TAPS
    )
    pos = 0
    for (x, y, w, h), own, got_local in zip(boxes, labels, local, strict=True):
        roi = gray[y : y + h, x : x + w]
        want = cv2.sepFilter2D(roi, cv2.CV_32F, RIM_TAPS, RIM_TAPS)
        want_local = ref.window_background_reference(roi, 21.0)
        mask = ref.own_mask_reference(labels_img, np.array(own), 4, 0, 0, x, y, x + w, y + h, 4)
        np.copyto(want, np.float32(want_local), where=mask == 0)
        assert got_local == want_local
        np.testing.assert_allclose(v[pos : pos + w * h].reshape(h, w), want, rtol=1e-6, atol=1e-4)
        pos += w * h


@pytest.mark.parametrize("seed", range(6))
def test_own_mask_matches_the_numpy_reference(seed):
    rng, k, labels_img, labels, ox, oy = _random_labels(seed)
    x0, y0 = int(rng.integers(0, 20)), int(rng.integers(0, 12))
    x1, y1 = x0 + int(rng.integers(1, 60)), y0 + int(rng.integers(1, 60))  # may run past the label image
    np.testing.assert_array_equal(
        kernels.own_mask(labels_img, labels, k, ox, oy, x0, y0, x1, y1),
        ref.own_mask_reference(labels_img, labels, k, ox, oy, x0, y0, x1, y1),
    )


@pytest.mark.parametrize("n", [1, 2, 3, 10, 101, 500])
def test_quickselect_gives_the_sorted_element(n):
    rng = np.random.default_rng(n)
    values = rng.integers(0, 7, n).astype(np.float64)  # many ties
    for k in {0, n // 2, n - 1}:
        assert kernels._kth_in_place(values.copy(), k) == np.sort(values)[k]


def _random_mask(seed: int, largest: int, least_share: float) -> np.ndarray:
    """A 0/1 mask of random size (1 … ``largest`` - 1 each way) and fill."""
    rng = np.random.default_rng(seed)
    h, w = (int(v) for v in rng.integers(1, largest, 2))
    return (rng.random((h, w)) < rng.uniform(least_share, 0.9)).astype(np.uint8)


def _split_level_opencv(roi, own, level, rows):
    """A split's level as the detector cut it with OpenCV (the reference)."""
    mask = ((roi > level) & (own > 0)).astype(np.uint8)
    mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((rows, 1), np.uint8))
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    return count, labels, stats


def _split_windows():
    """Random windows (noise, smooth blobs, sparse and dense masks, tiny and large,
    odd and even closing heights) and edge cases: one pixel, one row, one column,
    nothing lit, everything lit, a checkerboard, stripes the closing must bridge."""
    rng = np.random.default_rng(5)
    for i in range(300):
        h, w = (int(v) for v in rng.integers(1, 50 if i % 10 else 200, 2))
        roi = rng.integers(0, 256, (h, w)).astype(np.uint8)
        if i % 2:
            roi = cv2.GaussianBlur(roi, (7, 7), 2.5)
        own = (rng.random((h, w)) < rng.uniform(0.3, 1.2)).astype(np.uint8)
        yield roi, own, float(rng.uniform(0, 255)), int(rng.integers(1, 8))
    full = np.ones((30, 30), np.uint8)
    yield np.full((1, 1), 200, np.uint8), np.ones((1, 1), np.uint8), 100.0, 5
    yield np.full((1, 17), 200, np.uint8), np.ones((1, 17), np.uint8), 100.0, 5
    yield np.full((17, 1), 200, np.uint8), np.ones((17, 1), np.uint8), 100.0, 4
    yield np.zeros((30, 30), np.uint8), full, 10.0, 5
    yield np.full((30, 30), 255, np.uint8), full, 10.0, 5
    yield (np.indices((30, 30)).sum(0) % 2 * 200).astype(np.uint8), full, 100.0, 1
    stripes = np.zeros((30, 20), np.uint8)
    stripes[::3] = 200
    stripes[:, 9] = 0
    yield stripes, full[:, :20].copy(), 100.0, 5


def test_split_level_matches_opencv():
    for roi, own, level, rows in _split_windows():
        count, labels, stats = kernels.split_level(roi, own, level, rows)
        want_count, want_labels, want_stats = _split_level_opencv(roi, own, level, rows)
        assert count == want_count
        np.testing.assert_array_equal(labels, want_labels)
        np.testing.assert_array_equal(stats[1:], want_stats[1:])  # the parts' boxes and areas


@pytest.mark.parametrize("shape", [(480, 640), (720, 1280), (36, 20), (4, 4)])
def test_green_block_means_match_opencvs_halving_of_the_green_samples(shape):
    image = np.random.default_rng(shape[0]).integers(0, 256, (*shape, 3), dtype=np.uint8)
    np.testing.assert_array_equal(kernels.green_block_means(image), ref.green_block_means_reference(image))


@pytest.mark.parametrize(
    ("shape", "times"), [((120, 160), 3), ((180, 320), 3), ((584, 876), 2), ((11, 13), 3), ((1, 1), 0)]
)
def test_the_ceiling_and_excess_match_opencvs(shape, times):
    rng = np.random.default_rng(times + shape[1])
    small = cv2.GaussianBlur(rng.integers(0, 256, shape, dtype=np.uint8), (5, 5), 2)  # ceiling-like, with peaks
    got, want = kernels.ceiling_and_excess(small, times), ref.ceiling_and_excess_reference(small, times)
    np.testing.assert_array_equal(got[0], want[0])
    np.testing.assert_array_equal(got[1], want[1])
    assert got[2:] == want[2:]


@pytest.mark.parametrize("rows", [1, 3, 4, 5])
def test_the_closed_mask_matches_opencvs(rows):
    rng = np.random.default_rng(rows)
    excess = rng.integers(0, 60, (120, 160), dtype=np.uint8)
    excess[rng.random(excess.shape) < 0.3] = 0  # gaps of a row or two to close
    for delta in (0.0, 30.5, 59.0):
        np.testing.assert_array_equal(
            kernels.closed_mask(excess, delta, rows), ref.closed_mask_reference(excess, delta, rows)
        )


def test_the_fused_measurement_is_its_four_stages():
    rng = np.random.default_rng(11)
    labels_img = rng.integers(0, 3, (40, 50)).astype(np.int32)
    gray = rng.integers(0, 256, (160, 200)).astype(np.uint8)
    boxes = [(10, 10, 40, 30), (90, 40, 36, 44)]
    box = np.ascontiguousarray(np.array(boxes, np.intp).T)
    labels, starts = np.array([1, 2], np.int32), np.array([0, 1, 2], np.intp)
    common = (labels_img, labels, starts, 4, 0, 0, 4, 21.0, RIM_TAPS)
    xs, ys, summary = kernels.measure_windows(gray, *box, *common, 18.0, 200, 4, 0.5, 1)
    v, want_local = kernels.smooth_and_mask_windows(gray, *box, *common)
    want_peaks, want_xs, want_ys, blur, group = kernels.rim_points(v, *box, want_local, 18.0, 200, 4, 0.5)
    want_rows, want_has = kernels.fit_circles_grouped(want_xs, want_ys, group, 2, 1)
    want_rim = kernels.rim_blur_and_extent(want_xs, want_ys, blur, group, 2, want_rows, want_has)
    np.testing.assert_array_equal(xs, want_xs)
    np.testing.assert_array_equal(ys, want_ys)
    # A row per candidate: background, peak, has a fit, the fit's row, the rim's row.
    want = np.column_stack([want_local, want_peaks, want_has, want_rows, want_rim])
    np.testing.assert_array_equal(summary, want)
    assert xs.size > 0


@pytest.mark.parametrize("seed", range(12))
def test_labelling_by_runs_matches_opencvs_labels_and_stats(seed):
    mask = _random_mask(seed, 70, 0.01)
    h, w = mask.shape
    if seed == 0:
        mask[:] = 0
    elif seed == 1:
        mask[:] = 1
    elif seed == 2:  # diagonal neighbours only: 8-connected, one component per diagonal
        mask = np.eye(max(h, w), dtype=np.uint8)[:h, :w] | np.eye(max(h, w), k=3, dtype=np.uint8)[:h, :w]
    count, labels, stats, _ = cv2.connectedComponentsWithStatsWithAlgorithm(mask, 8, cv2.CV_32S, cv2.CCL_BBDT)
    got_count, got_labels, got_stats = kernels.label_runs(mask)
    assert got_count == count
    np.testing.assert_array_equal(got_labels, labels)
    np.testing.assert_array_equal(got_stats[1:], stats[1:])


@pytest.mark.parametrize("seed", range(8))
def test_labelling_rows_of_whole_words_matches_opencvs(seed):
    # Rows of whole 8-byte words are scanned a word at a time where they are empty:
    # sparse masks (as the coarse pass's), runs across word boundaries and to the row's end.
    rng = np.random.default_rng(100 + seed)
    h, w = int(rng.integers(1, 60)), 8 * int(rng.integers(1, 12))
    mask = (rng.random((h, w)) < rng.uniform(0.005, 0.08)).astype(np.uint8)
    for _ in range(3):
        y, x = int(rng.integers(0, h)), int(rng.integers(0, w))
        mask[y, x : x + int(rng.integers(1, 20))] = 1
    mask[rng.integers(0, h), w - 1] = 1
    count, labels, stats, _ = cv2.connectedComponentsWithStatsWithAlgorithm(mask, 8, cv2.CV_32S, cv2.CCL_BBDT)
    got_count, got_labels, got_stats = kernels.label_runs(mask)
    assert got_count == count
    np.testing.assert_array_equal(got_labels, labels)
    np.testing.assert_array_equal(got_stats[1:], stats[1:])


def _bloom_params(rng):
    """Random parameters of the bloom-aware model, inside the fit's bounds."""
    period = rng.uniform(3.0, 20.0)
    return np.array(
        [
            period,
            rng.uniform(0.0, period),
            rng.uniform(0.1, 0.9) * period,
            rng.uniform(300.0, 3000.0),
            rng.uniform(0.0, 60.0),
            rng.uniform(0.0, 1.0),
            rng.uniform(0.3, 5.0),
            rng.uniform(0.0, 0.4),
            rng.uniform(0.1, 2.5),
        ]
    )


def test_bloom_model_matches_reference():
    rng = np.random.default_rng(11)
    cut_differs = 0
    for _ in range(40):
        p = _bloom_params(rng)
        n = int(rng.integers(10, 90))
        exposure, centre, radius = rng.uniform(0.3, 8.0), n / 2 + rng.uniform(-2, 2), n / 2 / 0.8
        out = np.empty(n)
        fk.bloom_model(p, n, exposure, 250.0, centre, radius, out, *fk.bloom_work(n))
        np.testing.assert_allclose(out, ref.bloom_model_reference(p, n, exposure, 250.0, centre, radius), atol=1e-9)
        # A node cut by the frame's edge: no charge spills from the rows beyond it.
        sensor = (int(rng.integers(-5, 5)), n - int(rng.integers(-5, 5)))
        fk.bloom_model(p, n, exposure, 250.0, centre, radius, out, *fk.bloom_work(n, *sensor))
        cut = ref.bloom_model_reference(p, n, exposure, 250.0, centre, radius, sensor)
        np.testing.assert_allclose(out, cut, atol=1e-9)
        cut_differs += not np.allclose(cut, ref.bloom_model_reference(p, n, exposure, 250.0, centre, radius))
    assert cut_differs >= 10  # the sensor's edge mattered in a good share of them


@pytest.mark.parametrize(
    "p",
    [
        [10.0, 3.0, 6.0, 900.0, 20.0, 0.1, 2.5, 0.1, 0.8],  # 60 % duty, 3.5 times full scale
        [8.0, 1.0, 3.0, 2500.0, 10.0, 0.2, 1.5, 0.2, 1.2],  # short pulses, 10 times
    ],
)
def test_the_bloom_fit_recovers_the_period_of_its_own_model(p):
    # A noiseless model profile of 3.5 periods, the fit started 3 % off the period.
    p = np.array(p)
    n = int(3.5 * p[0])
    prof = np.empty(n)
    fk.bloom_model(p, n, 1.5, 250.0, n / 2, n / 1.6, prof, *fk.bloom_work(n))
    phases, duties, levels = np.arange(6) / 6.0, np.array([0.3, 0.7]), np.array([3.0])
    fitted, cost = fk.fit_bloomed(
        prof, 1.5, 250.0, n / 2, n / 1.6, 1.03 * p[0], float(prof.min()), phases, duties, levels, 8, 60, -n, 2 * n
    )
    assert fitted[0] == pytest.approx(p[0], rel=2e-3)
    assert cost < (1.0 - BLOOM_FIT_MIN_R2) * np.sum((prof - prof.mean()) ** 2)  # it would be taken


@pytest.mark.parametrize(
    "p",
    [
        [8.3, 1.0, 5.0, 150.0, -10.0, -30.0, 20.0],  # 60 % duty, a sloped, curved envelope
        [6.0, 4.0, 1.2, 200.0, 5.0, -60.0, 10.0],  # 20 % duty
    ],
)
def test_the_pulse_train_fit_recovers_the_period_of_its_own_model(p):
    # A noiseless model profile of 3 periods, the fit started 3 % off the period.
    p = np.array(p)
    n = int(3.0 * p[0])
    prof = np.empty(n)
    fk.pulse_train_model(p, n, 1.5, prof)
    fitted, cost = fk.fit_pulse_train(prof, 1.5, 1.03 * p[0], np.arange(6) / 6.0, np.array([0.3, 0.7]), 8, 60)
    assert fitted[0] == pytest.approx(p[0], rel=2e-3)
    assert cost < 1e-3 * np.sum((prof - prof.mean()) ** 2)


def _judged(change=None, xs=None, ys=None, partial=False, allow_straight=False, glow=False):
    """:func:`kernels.judge` on a whole node of radius 20 at (100, 100) in a 640×480
    frame (its rim points on the circle, its disk its own label, or with ``glow`` a
    square twice as wide round it), ``change`` applied."""
    from detection.detectors.blob import BlobDetector

    t = np.linspace(0.0, 2 * np.pi, 80, endpoint=False)
    xs = 100 + 20 * np.cos(t) if xs is None else xs
    ys = 100 + 20 * np.sin(t) if ys is None else ys
    yy, xx = np.mgrid[0:480, 0:640]
    label_img = (np.hypot(xx - 100, yy - 100) <= 20).astype(np.int32)
    if glow:
        label_img[60:141, 60:141] = 1
    cand = np.array(
        [100.0, 100.0, 20.0, 0.2, 1.0, 79, 79, 122, 122, xs.min(), xs.max(), ys.min(), ys.max(), 1.2, 200, 30, 1250]
    )
    for index, value in (change or {}).items():
        cand[index] = value
    ceiling = np.full((15, 20), 30, np.uint8)  # blocks of 32 px over a 160 × 120 shrunk frame
    params = BlobDetector().judge_params
    code, bar = kernels.judge(
        cand, xs, ys, label_img, np.array([1], np.int32), 1, 0, 0, ceiling, 120, 160, 4, 640, 480, 4.0, 144.0,
        params, partial, allow_straight,
    )  # fmt: skip
    return kernels.REJECTIONS[code], bar


@pytest.mark.parametrize(
    ("change", "reason"),
    [
        ({}, None),
        ({kernels.J_R: 150.0}, "not a circle"),  # larger than any node
        ({kernels.J_INLIERS: 0.5}, "not a circle"),
        ({kernels.J_RMS: 2.0}, "not a circle"),
        ({kernels.J_X0: 0, kernels.J_INLIERS: 0.8}, "not a circle"),  # cut by the frame, loosely on its circle
        ({kernels.J_X0: 0, kernels.J_XMAX: 3.0}, "mostly outside the frame"),  # a sliver
        ({kernels.J_SIGMA: 3.0}, "soft rim"),
        ({kernels.J_SIGMA: 0.5}, "rim too sharp"),
        ({kernels.J_LOCAL: 190.0}, "inside something bright"),
        ({kernels.J_XMIN: 99.0}, "one-sided"),
        ({kernels.J_XMAX: 101.0}, "one-sided"),
        ({kernels.J_X1: 200}, None),  # its box reaches far beyond the circle, but none of its pixels
        ({kernels.J_AREA: 200}, "too little of the disk"),
        ({kernels.J_AREA: 200, kernels.J_YMIN: 95.0}, "too little of the disk"),  # not all its rows: a stricter share
    ],
)
def test_the_compiled_verdict_gives_each_reason(change, reason):
    assert _judged(change)[0] == reason


def test_the_compiled_verdict_refuses_a_glow_reaching_beyond_the_circle():
    box = {kernels.J_X0: 60, kernels.J_Y0: 60, kernels.J_X1: 141, kernels.J_Y1: 141}
    assert _judged(box, glow=True)[0] == "spills out"
    assert _judged(box)[0] is None


def test_the_compiled_verdict_tells_straight_ends_bars_and_ellipses():
    # A band of 10 rows whose sides are straight: a tube's end, unless straight ends are allowed.
    ys = np.repeat(np.arange(95.0, 105.0), 2)
    xs = np.tile([81.0, 119.0], 10)
    band = {kernels.J_YMIN: 95.0, kernels.J_YMAX: 104.0, kernels.J_AREA: 400}
    assert _judged(band, xs=xs, ys=ys)[0] == "straight ends"
    reason, bar = _judged(band, xs=xs, ys=ys, allow_straight=True)
    assert reason is None and bar  # a whole band: its tilted-bar test is the caller's
    assert not _judged(band, xs=xs, ys=ys, allow_straight=True, partial=True)[1]
    # A whole outline 1.5 times as wide as high: an oblique reflection.
    t = np.linspace(0.0, 2 * np.pi, 80, endpoint=False)
    assert _judged(xs=100 + 24 * np.cos(t), ys=100 + 16 * np.sin(t))[0] == "elongated"


@pytest.mark.parametrize("seed", range(6))
def test_a_splits_parts_are_those_of_its_levels_one_at_a_time(seed):
    rng = np.random.default_rng(seed)
    h, w = int(rng.integers(20, 60)), int(rng.integers(20, 60))
    yy, xx = np.mgrid[0:h, 0:w]
    # Two bright blobs joined by a glow, on noise; the candidate's own pixels a disk round both.
    roi = (
        40
        + 150 * np.exp(-((xx - w / 3) ** 2 + (yy - h / 2) ** 2) / 30)
        + 150 * np.exp(-((xx - 2 * w / 3) ** 2 + (yy - h / 2) ** 2) / 30)
    )
    roi = np.clip(roi + rng.normal(0, 3, (h, w)), 0, 255).astype(np.uint8)
    own = (np.hypot(xx - w / 2, yy - h / 2) < 0.45 * max(h, w)).astype(np.uint8)
    peak, shares, k, least = float(roi.max()), np.array([0.4, 0.65, 0.85]), 1 + seed % 2, 0.3 * min(h, w)
    base = float(np.partition(roi[own > 0], (own > 0).sum() // 20)[(own > 0).sum() // 20])
    for start in range(3):
        want = None
        for i in range(start, 3):
            count, sub, stats = kernels.split_level(roi, own, base + shares[i] * (peak - base), 5)
            ids = [
                q for q in range(1, count) if k * k * stats[q, 4] >= 40 and k * max(stats[q, 2], stats[q, 3]) >= least
            ]
            if len(ids) >= 2:
                want = (i, sub, ids, stats[ids])
                break
        level, got_base, got_sub, got_ids, got_stats = kernels.split_parts(roi, own, peak, shares, start, 5, k, least)
        assert got_base == base
        if want is None:
            assert level == -1
        else:
            assert level == want[0] and got_ids.tolist() == want[2]
            np.testing.assert_array_equal(got_sub, want[1])
            np.testing.assert_array_equal(got_stats, want[3])
    assert kernels.split_parts(roi, np.zeros_like(own), peak, shares, 0, 5, k, least)[0] == -1  # no pixels


def test_rows_apart_and_swept_fits():
    assert kernels.has_row_gap(np.array([3.0, 4.0, 4.0, 5.0]), 1.0) is False
    assert kernels.has_row_gap(np.array([5.0, 3.0, 4.0, 7.0]), 1.0) is True  # in any order
    assert kernels.has_row_gap(np.empty(0), 1.0) is False
    rng = np.random.default_rng(3)
    t = rng.uniform(0, 2 * np.pi, 60)
    xs, ys = 50 + 20 * np.cos(t), 40 + 24 * np.sin(t)  # a disk stretched up and down by 4 px
    sweeps = np.array([1.0, 4.0])
    rows, has, moved = kernels.swept_fits(xs, ys, 40.0, sweeps, 1)
    want = np.concatenate([ys - np.clip(ys - 40.0, -sweep, sweep) for sweep in sweeps])
    np.testing.assert_array_equal(moved, want)
    # As all sweeps fitted together (whether the robust step is taken depends on them all).
    want_rows, want_has = kernels.fit_circles_grouped(np.tile(xs, 2), want, np.repeat(np.arange(2), 60), 2, 1)
    np.testing.assert_array_equal(rows, want_rows)
    np.testing.assert_array_equal(has, want_has)
    assert has.all() and rows[1, 2] == pytest.approx(20.0, abs=0.5)  # the 4 px sweep undoes the stretch


@pytest.mark.parametrize("shape", [(4, 4), (8, 12), (480, 640), (36, 100)])
def test_both_halvings_in_one_pass_give_opencvs_bytes(shape):
    rng = np.random.default_rng(shape[1])
    image = rng.integers(0, 256, shape).astype(np.uint8)
    image[: shape[0] // 2, : shape[1] // 2] = 255  # sums at their largest
    want = image
    for _ in range(2):
        want = cv2.resize(want, (want.shape[1] // 2, want.shape[0] // 2), interpolation=cv2.INTER_AREA)
    np.testing.assert_array_equal(kernels.quarter_means(image), want)
    np.testing.assert_array_equal(kernels.quarter_means(np.ascontiguousarray(image[:, ::-1]))[:, ::-1], want)
