"""The detector for large photographs (a phone's 8–40 MP frames of striped LEDs).

Real photographs of ceiling LEDs are not the thesis's small frames: a node is a
soft glow hundreds of pixels wide, cut by the rolling shutter into bars (at 2 kHz
and 21 µs rows a period is 24 rows), nodes of one frame differ in size and
brightness, and the frame is 33 MP, so only one cheap pass may touch all of it.

1. **Shrink** the frame to about ``SHRUNK_PX`` pixels by block means (a power of two,
   8 for 33 MP): the means fill in the dark stripes of a node, so a node is one blob
   there, and the pass costs a few milliseconds.
2. **Blobs** — pixels above the ceiling by a noise-relative margin, closed along the
   readout axis (``readout_axis``: the bars of one node lie across it) and labelled.
   Bars of one node left apart (a stripe period longer than the closing) merge when
   they stack along the readout axis within one disk's outline.
3. **Touching nodes** — a blob whose distance transform has two maxima with a
   waist between them (two disks, of any sizes, joined by their glows) is parted
   between them.
4. **Size and centre** — each blob's level above the ceiling, weighted, gives the
   centre; its pixels over half its own peak give the radius (the disk, not the
   glow). A blob the frame's border cuts gets its centre from a circle fitted to
   its outline away from the border.
5. **Stripes** — at full resolution, inside the blob only, the mean level of each
   line across the readout axis is a profile; a node blinking shows stripes (the
   profile turns up and down by a fair share of its range, twice a period), a
   steady fixture or a reflection of steady light rises and falls once and is dropped. The frequency is read
   later, by :mod:`detection.fingerprint`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from detection.detectors.base import Detection, LazyGray, make_detection
from detection.detectors.kernels import quarter_means

SHRUNK_PX = 500_000  # pixels of the shrunk copy blobs are found on
MIN_CONTRAST_DN = 12.0  # least level over the ceiling of a blob's pixels (shrunk copy)
NOISE_SIGMAS = 6.0  # ... and least margin in its noise
MIN_PEAK_DN = 40.0  # a node's brightest shrunk pixel stands this far over the ceiling
# Frame pixels closed over along the readout axis: the dark stripe of a 1 kHz light at
# 20 µs rows (25 rows, half its period); longer gaps are merged as stacked bars.
CLOSE_PX = 32
# A node's disk: its shrunk pixels over this share of its peak over the ceiling (a sharp
# disk's edge, blurred, lies far below its level; a glow's hot spot far above this).
DISK_LEVEL = 0.1
MIN_RADIUS_PX = 6.0  # smaller blobs are noise or a glint (frame pixels)
# Stacked bars of one node: their gap along the readout axis at most this share of
# their joint width, their extents across it overlapping by this share of the narrower.
BAR_GAP = 0.6
BAR_OVERLAP = 0.5
BAR_STACK = 1.25  # ... and their union at most this many times as tall as wide
# Two maxima of a blob's distance transform are two disks when the outline between
# them narrows below this share of the smaller's depth (one disk's has one maximum).
WAIST = 0.85
SPLIT_LEVEL = 0.5  # share of a blob's peak over the ceiling it is cut at to part touching disks
# A node's stripes turn its profile (rising to falling or back) by this share of its
# range at least MIN_TURNS times: a period and a half; a steady light's rises and falls once.
MIN_STRIPE_DEPTH = 0.12
MIN_TURNS = 3
PROFILE_WIDTH = 0.5  # share of the blob's width across the readout axis the profile averages


@dataclass(frozen=True)
class _Blob:
    """A blob in the shrunk copy, in readout coordinates (rows = readout axis)."""

    mask: np.ndarray  # bool, its bounding box
    x0: int
    y0: int


def shrink(gray: LazyGray, scale: int) -> np.ndarray:
    """The frame's gray levels averaged over ``scale``×``scale`` blocks (a colour frame's green)."""
    h, w = gray.shape
    if scale == 1:
        return np.ascontiguousarray(gray[:, :])
    full = gray.full
    if full is not None and scale >= 4:
        hh, ww = h - h % 4, w - w % 4
        small = quarter_means(full if (hh, ww) == (h, w) else np.ascontiguousarray(full[:hh, :ww]))
        left = scale // 4
    else:
        quarter = gray.green_quarter() if scale >= 4 else None
        if quarter is not None:
            small, left = quarter, scale // 4
        else:
            small, left = np.ascontiguousarray(gray[:, :]), scale
    if left > 1:
        sh, sw = small.shape[:2]
        small = cv2.resize(small, (max(1, sw // left), max(1, sh // left)), interpolation=cv2.INTER_AREA)
    return small


def shrink_scale(width: int, height: int) -> int:
    """Frame pixels per shrunk pixel: the power of two leaving about SHRUNK_PX."""
    px = width * height
    if px <= SHRUNK_PX:
        return 1
    return int(2 ** round(math.log2(math.sqrt(px / SHRUNK_PX))))


@dataclass(frozen=True)
class PhotoDetector:
    """Blobs on a shrunk copy, bars merged, touching nodes parted, stripes checked at
    full resolution in each blob. ``readout_axis`` ("y" or "x") is the image axis the
    sensor's rows are read along one after another (the stripes lie across it)."""

    name: str = "photo"
    readout_axis: str = "y"
    require_stripes: bool = True
    reads_readout_axis = True  # detect() takes the camera's readout axis (a class constant, not a setting)

    def detect(self, image: np.ndarray | LazyGray, readout_axis: str | None = None) -> list[Detection]:
        gray = image if isinstance(image, LazyGray) else LazyGray(image)
        axis = readout_axis or self.readout_axis
        if axis not in ("x", "y"):
            raise ValueError(f"readout_axis must be 'x' or 'y', not {axis!r}")
        h, w = gray.shape
        scale = shrink_scale(w, h)
        small = shrink(gray, scale)
        if axis == "x":
            small = np.ascontiguousarray(small.T)  # readout coordinates: the readout axis down the rows
        sample = small[::4, ::4]
        background = float(np.median(sample))
        noise = max(1.0, 1.4826 * float(np.median(np.abs(sample - background))))
        level = background + max(MIN_CONTRAST_DN, NOISE_SIGMAS * noise / scale)
        mask = (small > level).astype(np.uint8)
        if not mask.any():
            return []
        close = max(3, 2 * (CLOSE_PX // (2 * scale)) + 1)
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((close, 1), np.uint8))
        n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        parts = []
        for i in range(1, n):
            x, y, bw, bh, area = (int(v) for v in stats[i])
            if area >= 2:
                blob = _Blob(labels[y : y + bh, x : x + bw] == i, x, y)
                parts.extend(_part_touching(blob, small[y : y + bh, x : x + bw], background, close))
        blobs = _merge_bars(parts)
        sh, sw = small.shape
        found = []
        for blob in blobs:
            det = self._measure(gray, small, blob, background, scale, close, axis, sw, sh, w, h)
            if det is not None:
                found.append(det)
        return found

    def _measure(self, gray, small, blob, background, scale, close, axis, sw, sh, w, h) -> Detection | None:
        bh, bw = blob.mask.shape
        values = small[blob.y0 : blob.y0 + bh, blob.x0 : blob.x0 + bw].astype(np.float32) - background
        values[~blob.mask] = 0.0
        peak = float(values.max())
        if peak < MIN_PEAK_DN:
            return None
        # Closed along the readout axis: the shrunk copy may still show a slow light's stripes.
        half = (values >= DISK_LEVEL * peak).astype(np.uint8)
        half = cv2.morphologyEx(half, cv2.MORPH_CLOSE, np.ones((close, 1), np.uint8)) > 0
        area = float(half.sum()) * scale * scale
        radius = math.sqrt(area / math.pi)
        reach = 0.5 * bh * scale  # the blob's half extent along the readout axis, frame pixels
        weights = values.sum()
        ys, xs = np.mgrid[0:bh, 0:bw]
        tx = float((values * xs).sum() / weights) + blob.x0  # readout coordinates, shrunk
        ty = float((values * ys).sum() / weights) + blob.y0
        cut = blob.x0 == 0 or blob.y0 == 0 or blob.x0 + bw >= sw or blob.y0 + bh >= sh
        if cut:
            circle = _circle_off_border(half, blob.x0, blob.y0, sw, sh)
            if circle is not None:
                tx, ty, r_small = circle
                radius = r_small * scale
        if radius < MIN_RADIUS_PX:
            return None
        # Back to frame coordinates (a shrunk pixel's centre is a block's centre).
        u, v = (tx + 0.5) * scale - 0.5, (ty + 0.5) * scale - 0.5
        cx, cy = (v, u) if axis == "x" else (u, v)
        swings = stripe_swings(gray, cx, cy, max(radius, reach), axis)
        if self.require_stripes and swings < MIN_TURNS:
            return None  # steady light: a fixture, a window, a reflection
        score = max(0.01, min(1.0, swings / (2 * MIN_TURNS)))
        return make_detection(
            cx, cy, radius, score, w, h, method="photo", points=0, stripe_turns=swings, cut=cut, reach=reach
        )


def _merge_bars(blobs: list[_Blob]) -> list[_Blob]:
    """The stacked bars of one node united (readout axis down the rows): blobs whose
    extents across the readout axis overlap, close along it, whose union is no taller
    than a disk is (two whole disks stacked are twice as tall as wide)."""
    boxes = [(b.x0, b.y0, b.mask.shape[1], b.mask.shape[0]) for b in blobs]
    members = [[b] for b in blobs]
    merged = True
    while merged:
        merged = False
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                a, b = boxes[i], boxes[j]
                overlap = min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0])
                x0, y0 = min(a[0], b[0]), min(a[1], b[1])
                x1, y1 = max(a[0] + a[2], b[0] + b[2]), max(a[1] + a[3], b[1] + b[3])
                gap = max(a[1], b[1]) - min(a[1] + a[3], b[1] + b[3])
                if (
                    overlap >= BAR_OVERLAP * min(a[2], b[2])
                    and gap <= BAR_GAP * (x1 - x0)
                    and (y1 - y0) <= BAR_STACK * (x1 - x0) + 2
                ):
                    boxes[i] = (x0, y0, x1 - x0, y1 - y0)
                    members[i] += members.pop(j)
                    del boxes[j]
                    merged = True
                    break
            if merged:
                break
    out = []
    for (x0, y0, bw, bh), group in zip(boxes, members, strict=True):
        if len(group) == 1:
            out.append(group[0])
            continue
        mask = np.zeros((bh, bw), bool)
        for b in group:
            mask[b.y0 - y0 : b.y0 - y0 + b.mask.shape[0], b.x0 - x0 : b.x0 - x0 + b.mask.shape[1]] |= b.mask
        out.append(_Blob(mask, x0, y0))
    return out


def _part_touching(blob: _Blob, levels: np.ndarray, background: float, close: int) -> list[_Blob]:
    """The blob, or its disks when it is two or more joined by their glows: cut at
    SPLIT_LEVEL of its peak (where glows no longer join), closed along the readout axis,
    two maxima of its distance transform with a waist between them are two disks, and
    each pixel of the blob goes to the disk it lies deepest in."""
    if blob.mask.shape[0] < 6 or blob.mask.shape[1] < 6:
        return [blob]
    values = np.where(blob.mask, levels.astype(np.float32) - background, 0.0)
    high = (values >= SPLIT_LEVEL * float(values.max())).astype(np.uint8)
    mask = cv2.morphologyEx(high, cv2.MORPH_CLOSE, np.ones((close, 1), np.uint8)) & blob.mask
    padded = cv2.copyMakeBorder(mask.astype(np.uint8), 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=0)
    dist = cv2.distanceTransform(padded, cv2.DIST_L2, 5)[1:-1, 1:-1]
    top = float(dist.max())
    if top < 3.0:
        return [blob]
    peaks = (dist >= cv2.dilate(dist, np.ones((5, 5), np.uint8))) & (dist >= 0.3 * top) & (dist >= 2.5)
    py, px = np.nonzero(peaks)
    order = np.argsort(-dist[py, px])
    centres: list[tuple[float, float, float]] = []
    for k in order:
        y, x, r = float(py[k]), float(px[k]), float(dist[py[k], px[k]])
        if all(math.hypot(x - cx, y - cy) > max(r, cr) for cx, cy, cr in centres) and all(
            _waist(dist, (cx, cy), (x, y)) < WAIST * min(r, cr) for cx, cy, cr in centres
        ):
            centres.append((x, y, r))
    if len(centres) < 2:
        return [blob]
    # Each pixel to the disk it lies deepest in (distance in radii).
    ys, xs = np.mgrid[0 : mask.shape[0], 0 : mask.shape[1]]
    depth = np.stack([np.hypot(xs - cx, ys - cy) / cr for cx, cy, cr in centres])
    owner = np.argmin(depth, axis=0)
    parts = []
    for k in range(len(centres)):
        sub = (owner == k) & blob.mask
        if not sub.any():
            continue
        rows, cols = np.nonzero(sub)
        y0, y1, x0, x1 = rows.min(), rows.max() + 1, cols.min(), cols.max() + 1
        parts.append(_Blob(sub[y0:y1, x0:x1], blob.x0 + int(x0), blob.y0 + int(y0)))
    return parts


def _waist(dist: np.ndarray, a: tuple[float, float], b: tuple[float, float]) -> float:
    """The least distance-transform value on the segment from ``a`` to ``b``."""
    steps = int(math.hypot(b[0] - a[0], b[1] - a[1])) + 2
    xs = np.linspace(a[0], b[0], steps).round().astype(int)
    ys = np.linspace(a[1], b[1], steps).round().astype(int)
    return float(dist[ys, xs].min())


def _circle_off_border(half: np.ndarray, ox: int, oy: int, sw: int, sh: int) -> tuple[float, float, float] | None:
    """A circle (centre, radius in shrunk pixels) fitted to the outline of ``half``
    away from the frame's border, or None when too little of it is left."""
    contours, _ = cv2.findContours(half.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return None
    pts = max(contours, key=len).reshape(-1, 2).astype(np.float64) + (ox, oy)
    keep = (pts[:, 0] > 0) & (pts[:, 1] > 0) & (pts[:, 0] < sw - 1) & (pts[:, 1] < sh - 1)
    pts = pts[keep]
    if len(pts) < 8:
        return None
    # Kåsa: x² + y² = 2a·x + 2b·y + c.
    a = np.column_stack((2 * pts[:, 0], 2 * pts[:, 1], np.ones(len(pts))))
    sol, *_ = np.linalg.lstsq(a, (pts**2).sum(axis=1), rcond=None)
    cx, cy = sol[0], sol[1]
    r2 = sol[2] + cx * cx + cy * cy
    if r2 <= 0:
        return None
    r = math.sqrt(r2)
    span = max(np.ptp(pts[:, 0]), np.ptp(pts[:, 1]))
    if r > 2.0 * span + 2:
        return None  # a nearly straight outline fits any large circle
    return float(cx), float(cy), float(r)


def line_profile(gray: LazyGray | np.ndarray, cx: float, cy: float, radius: float, axis: str) -> np.ndarray:
    """Mean level of each line across the readout axis within the node's central
    ``PROFILE_WIDTH`` (full resolution), along the readout axis over its disk."""
    h, w = gray.shape
    half_width = max(1.0, PROFILE_WIDTH * radius)
    if axis == "x":
        cx, cy = cy, cx
        h, w = w, h
    r0, r1 = max(0, int(cy - radius)), min(h, int(cy + radius) + 1)
    c0, c1 = max(0, int(cx - half_width)), min(w, int(cx + half_width) + 1)
    if r1 - r0 < 4 or c1 - c0 < 1:
        return np.empty(0)
    window = gray[c0:c1, r0:r1] if axis == "x" else gray[r0:r1, c0:c1]
    return window.mean(axis=0 if axis == "x" else 1, dtype=np.float64)


def stripe_swings(gray: LazyGray | np.ndarray, cx: float, cy: float, radius: float, axis: str) -> int:
    """How many times the profile along the readout axis turns (from rising to falling
    or back) by more than MIN_STRIPE_DEPTH of its range: a blinking node's stripes turn
    it twice a period, a steady light's smooth rise and fall once."""
    prof = line_profile(gray, cx, cy, radius, axis)
    if prof.size < 4:
        return 0
    return int(turns(prof, MIN_STRIPE_DEPTH * float(prof.max() - prof.min())))


def turns(prof: np.ndarray, hysteresis: float) -> int:
    """Reversals of ``prof`` by more than ``hysteresis`` (a running extreme's hysteresis)."""
    if hysteresis <= 0:
        return 0
    count, rising = 0, None
    top = bottom = float(prof[0])
    for v in prof.tolist():
        if rising is not False and v > top:
            top = v
        if rising is not True and v < bottom:
            bottom = v
        if rising is not False and v < top - hysteresis:
            count += rising is True
            rising, bottom = False, v
        elif rising is not True and v > bottom + hysteresis:
            count += rising is False
            rising, top = True, v
    return count
