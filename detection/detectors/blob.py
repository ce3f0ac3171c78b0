"""Our detector, built for these frames: bright, roughly circular lights that may be
striped by the rolling shutter, cut by the frame edge, wrapped in a halo, or
imitated by reflections and fixtures.

It is built around what a frame costs: only one pass touches the whole frame, at
reduced resolution; everything else works inside the candidates' regions, and
for all candidates of a frame at once. A NumPy call costs about a microsecond
whatever its size, so the number of calls, not of pixels, sets the time: the
per-candidate and per-row work of steps 2, 3 and 5 runs in compiled kernels
(:mod:`.kernels`, numba), one call a stage for all candidates.

1. **Candidates** (:mod:`.coarse`) — the frame shrunk to about a sixteenth of its
   pixels (a colour frame is never converted whole: its green channel is sampled),
   pixels standing out of a coarse ceiling map by a noise- and frame-relative
   margin, closed vertically so thin dark stripes do not split a node, labelled
   (by runs, :func:`~.kernels.label_runs`). A component shaped there like a
   tilted panel (a rectangle neither a disk nor a node's stripe can be) is dropped
   before its large window is read.
2. **Edge points** — read at full resolution in each candidate's window only
   (converted to gray there, :class:`~detection.detectors.base.LazyGray`). A node's
   stripes are horizontal, so in every lit row the two ends of the run lie on the
   node's circle whatever the stripe pattern. Each row is cut at half its own height
   above the local background (the middle of a blurred step, which stays on the rim
   whether the row is fully on, on a stripe's ramp, or saturated with a glow
   outside), with sub-pixel interpolation; the rows of all candidates are laid end
   to end in one flat array. Ends that touch the frame border are not circle points
   and are dropped.
3. **Circle fit** (:mod:`.circles`) — algebraic (Kåsa) fit, then a robust
   Gauss–Newton step on the geometric distance (Tukey weights) where an outline is
   not clean: this recovers the whole circle of a node cut by the edge or showing
   only a few bright stripes. All candidates are fitted in one vectorised pass.
4. **Grouping and splitting** — components stacked in one column whose edge points
   fit one circle are the bright stripes of one node and merge (a part reaching
   beyond a neighbour's good circle is not even measured with it); a component that
   is no circle (or a band whose outline is arcs, not a rectangle: two nodes side
   by side in one glow) is re-cut at higher levels, which parts nodes joined by
   their halos, unless it is large and has a fixture's shape (straight sides, or
   its rim on a rectangle at any angle): on hard frames those were nearly all the
   splits, and all in vain.
5. **Verdict** — a node is a circle (rejects panels, tubes, stretched reflections),
   with a sharp rim (rejects soft reflections), round ends (rejects tube ends), no
   bar turned from the rows (a node's stripes lie along them),
   filling a fair share of itself (less when its points run down the whole disk:
   thin bright stripes); and all nodes of a testbed being one luminaire under one
   ceiling, whole nodes in a frame share one radius, and no two disks overlap. A
   clipped candidate refused gets a second look with its rows cut near full scale
   (far past it, half height lies out in the halo and blooming) unless it has a
   fixture's shape (step 4), and a band refused
   for straight ends is a node's middle stripe when its circle has the frame's node size.
   Cut by the frame's border, a candidate must stay closer to its circle (a panel's
   corner fits one loosely) and reach more than a sliver into the frame.

OpenCV runs with Intel IPP off inside :meth:`BlobDetector.detect`: on the small
images of steps 2–4 its dispatch costs more than the work
(:func:`~detection.detectors.base.without_ipp`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from detection.detectors import kernels
from detection.detectors.base import (
    Detection,
    LazyGray,
    default_radius_range,
    detect_across_columns,
    make_detection,
    without_ipp,
)
from detection.detectors.circles import Fit, fit_circle_of_radius, fits_from_rows
from detection.detectors.coarse import CoarseMap, coarse_regions
from detection.detectors.photo import PhotoDetector

MARGIN = 4  # px around a candidate searched for its rim
STEP = 4  # px each side of a rim crossing over which its height is measured
# The rim is read on the frame smoothed by this Gaussian (5×5, σ 0.9 px): it steadies
# the half-height crossing against noise without moving it.
RIM_TAPS = cv2.getGaussianKernel(5, 0.9, cv2.CV_32F).ravel()
NO_POINTS = np.empty(0)
SPLIT_HALF_RES_PX = 6_000  # windows of a split above this are cut at half resolution
SPLIT_SHARES = np.array([0.4, 0.65, 0.85])  # a split's levels, shares of the way from its glow to its peak
# A candidate peaking here is clipped; refused, it is measured again at
# ``BlobDetector.clipped_cut`` of its rows' height (:meth:`BlobDetector._verdict_near_the_top`).
CLIPPED_DN = 235.0  # as SATURATED_DN of the fingerprint: a tinted white clips below 255 in gray
# Refused again, such a candidate is judged on the rim points of its clipped rows alone:
# rows whose smoothed peak reaches this share of the candidate's height over its
# background (:meth:`BlobDetector._verdict_on_clipped_rows`).
CLIPPED_ROW_SHARE = 0.9
# ... and then as a disk swept along the columns by one of these (px): the sensor's
# blooming (charge spilling mostly along the columns, about 2.5 rows of spread) fills
# rows above and below a node far over full scale, less so beside it
# (:meth:`BlobDetector._verdict_unbloomed`).
BLOOM_SWEEPS_PX = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
# Rows at each end of a band left out of its second straightness test (the corners).
STRAIGHT_TRIM = 0.2
SOLID_BAND_ROWS = 0.9  # share of its rows a band's rim points must cover to be solid
# Circles closer than this share of their radii's sum overlap too much to be two nodes.
OVERLAP = 0.75
# A node inside the frame with this many rim points per pixel of radius has a radius
# to trust for the frame's common node size (a striped node shows fewer than a whole one).
WHOLE_NODE_POINTS = 2.0
# A candidate with this share of its rim points on the sides of their smallest
# enclosing rectangle (within the larger tolerance) is a fixture and is not split.
RECTANGLE_SHARE = 0.8
# Rim points lie up to this far out of a disk (its blur, a clipped node's optics' tail):
# a candidate reaching no farther than its radius plus this from the border cutting it
# shows half its disk or less.
HALF_DISK_BLUR_PX = 2.0
BAR_TILT_DEG = 2.5  # a band on a rectangle turned this far from the rows is a fixture's bar
FIXTURE_SHAPE_MIN_PX = 3000  # smaller candidates are split whatever their shape (about a disk of radius 31)
RECTANGLE_TOLERANCE_PX = 1.5
RECTANGLE_TOLERANCE = 0.04  # of the rectangle's short side
# A part that fits a circle well and the circle merged with another part agree to
# this share of the radius, in centre and in radius.
GROUP_REACH = 0.35
# A component of the shrunk frame with at least this many pixels is tested for a
# tilted panel's shape (aspect, least tilt in radians, side tolerance in px and
# share of the short side, share of row ends on the sides; :func:`.kernels.tilted_panels`).
TILTED_PANEL_MIN_PX = 24
# ... when it fills less than this share of its box: a disk fills π/4 of it, a node's
# stripe more; a rectangle tilted by 10° or more with sides 1.5 : 1 or longer, less.
TILTED_PANEL_MAX_FILL = 0.75
TILTED_PANEL = (1.5, math.radians(10.0), 1.0, 0.04, 0.85)
# A band with straight-looking ends is a node's middle stripe when its circle is
# within this share of the frame's node size.
BAND_SIZE_TOLERANCE = 0.1
# Frames of this many pixels or more are photographs (a phone's 8–40 MP): their nodes
# are soft glows hundreds of pixels wide, cut into bars by the stripes, which the
# photograph detector finds on a shrunk copy (:mod:`.photo`).
PHOTO_MIN_PX = 8_000_000


@dataclass
class _Candidate:
    labels: list[int]
    label_img: np.ndarray  # the label image its labels refer to
    ox: int  # frame position of label_img's top-left pixel
    oy: int
    x0: int
    y0: int
    x1: int  # exclusive
    y1: int
    scale: int = 1  # frame pixels per label_img pixel
    area: int = 0  # frame pixels of its mask
    # Its rim points: the shared empty array until measured (replaced, never written to).
    xs: np.ndarray = field(default_factory=lambda: NO_POINTS)
    ys: np.ndarray = field(default_factory=lambda: NO_POINTS)
    x_min: float = 0.0  # the rim points' extent
    x_max: float = 0.0
    y_min: float = 0.0
    y_max: float = 0.0
    sigma: float = float("inf")  # edge blur estimate, px
    peak: float = 0.0
    local: float = 0.0  # background level around it
    fit: Fit | None = None
    reject: str | None = None  # why the verdict said no

    @functools.cached_property
    def label_array(self) -> np.ndarray:
        """Its labels as an array, for the kernels (its labels never change)."""
        return np.array(self.labels, np.int32)

    def same_pixels(self) -> _Candidate:
        """A candidate of the same pixels, not yet measured."""
        return _Candidate(self.labels, self.label_img, self.ox, self.oy, self.x0, self.y0, self.x1, self.y1,
                          self.scale, self.area)  # fmt: skip


@dataclass(frozen=True)
class BlobDetector:
    """Threshold, row-edge points, robust circle fit, stripe grouping, verdict.
    Its settings are fixed once it is made (it keeps no state between frames), so the
    thresholds the compiled verdict reads are built once (:attr:`judge_params`)."""

    name: str = "blob"
    low_fraction: float = 0.15  # candidate margin, share of the frame's peak above background
    min_contrast_dn: float = 18.0
    closing_rows: int = 5
    max_rel_rms: float = 0.05
    max_abs_rms: float = 0.75
    min_inliers: float = 0.75
    min_inliers_at_edge: float = 0.85  # for a candidate the frame's border cuts
    min_sliver_px: float = 5.0  # least extent of such a candidate away from that border
    max_edge_sigma: float = 2.15
    # A large node of a high-resolution photograph may be blurred over more pixels
    # (a reflection stays far softer: its blur grows with its size too).
    max_edge_sigma_rel: float = 0.03
    min_edge_sigma: float = 0.7  # sharper than the optics allow: texture or compression edges
    min_points: int = 8
    # Share of the in-frame disk the candidate must cover. A stripe period longer than
    # the disk can leave one stripe on it, its cap alone: the thesis's 300 Hz node at
    # 40 µs rows (83 rows a period, 61 rows of disk) showed caps of 0.30-0.33 of it.
    min_fill: float = 0.30
    # ... or, when its rim points run down the whole disk, this share: a node whose
    # short exposure leaves only thin bright stripes.
    min_fill_striped: float = 0.2
    clipped_cut: float | None = 0.85  # None: no second look at a refused clipped candidate
    bands_of_node_size: bool = True  # a middle stripe of the frame's node size is a node
    min_in_frame: float = 0.2  # share of the disk that must lie inside the frame
    same_size_nodes: bool = True
    size_tolerance: float = 0.35

    reads_readout_axis = True  # detect() takes the camera's readout axis (a class constant, not a setting)

    def detect(self, image: np.ndarray | LazyGray, readout_axis: str = "y") -> list[Detection]:
        gray = image if isinstance(image, LazyGray) else LazyGray(image)
        if gray.shape[0] * gray.shape[1] >= PHOTO_MIN_PX:
            return PhotoDetector().detect(gray, readout_axis)
        if readout_axis == "x":
            return detect_across_columns(self.detect, gray)
        with without_ipp():
            return self._detect(gray)

    def _detect(self, gray: LazyGray) -> list[Detection]:
        h, w = gray.shape
        rmin, rmax = default_radius_range(w, h)
        coarse, regions = coarse_regions(gray, self.min_contrast_dn, self.low_fraction, self.closing_rows)
        if regions is None:
            return []
        frame = _Frame(gray, w, h, rmin, rmax, coarse, self.judge_params)
        scale, (labels, stats) = coarse.scale, regions
        comps, loose = [], []
        for i, (x, y, cw, ch, area) in enumerate(stats[1:].tolist(), start=1):
            if area * scale * scale < 20 or max(cw, ch) * scale < 6:
                continue
            if max(cw, ch) * scale > 2.2 * rmax:
                continue  # far larger than any node: a panel or a washed-out region
            c = _Candidate([i], labels, 0, 0, x * scale, y * scale, (x + cw) * scale, (y + ch) * scale, scale)
            c.area = area * scale * scale
            comps.append(c)
            if area >= TILTED_PANEL_MIN_PX and area < TILTED_PANEL_MAX_FILL * cw * ch:
                loose.append(i)  # fills its box less than a disk or a stripe does: maybe tilted
        if loose:
            panels = self._tilted_panels(labels, stats, loose)
            comps = [c for c in comps if c.labels[0] not in panels]
        self._measure_all(frame, comps)
        found, bands = [], []
        for c in self._group(frame, comps):
            det = self._verdict(frame, c)
            # A fixture is worth neither a second look nor a split. A small candidate is
            # not judged by its shape: two small nodes joined by their glow look as
            # straight-sided (beside their joint circle) as a panel, and are cheap to split.
            fixture = (
                det is None
                and c.reject in ("not a circle", "soft rim", "spills out", "elongated")
                and c.area >= FIXTURE_SHAPE_MIN_PX
                and self._fixture_shaped(c)
            )
            if det is None and self.clipped_cut and c.reject in ("not a circle", "soft rim") and c.peak >= CLIPPED_DN:
                det = None if fixture else self._verdict_near_the_top(frame, c)
            if det is not None:
                found.append(det)
            elif c.reject in ("not a circle", "spills out", "elongated") and not fixture:
                found.extend(self._split(frame, c))
            elif c.reject == "straight ends":
                # Two nodes joined side by side by their halos are a band as wide as
                # both, its ends straight beside their joint circle; but their outline
                # is two arcs, which a tube's or a stripe's rectangle is not.
                parts = [] if self._rectangular(c) else self._split(frame, c)
                found.extend(parts)
                if not parts:
                    bands.append(c)
        if self.bands_of_node_size:
            found.extend(self._bands_of_node_size(frame, bands, found))
        return self._suppress(frame, found)

    def _tilted_panels(self, labels: np.ndarray, stats: np.ndarray, ids: list[int]) -> set[int]:
        """Those of the components ``ids`` of the shrunk frame that are tilted panels,
        told by their shape there (:func:`.kernels.tilted_panels`), so never measured
        at full resolution: a panel's window is the largest of a frame's."""
        ids = np.array(ids, np.intp)
        return set(ids[kernels.tilted_panels(labels, stats, ids, *TILTED_PANEL)].tolist())

    def _bands_of_node_size(self, frame: _Frame, bands: list[_Candidate], found: list[Detection]) -> list[Detection]:
        """Bands refused for their straight ends that are a node's middle stripe.

        Near its equator a circle's sides are nearly vertical, so one bright band
        across the middle of a striped node looks like a tube's end; but its fitted
        circle has the size of the frame's other nodes, which a tube's end has not."""
        size = self._node_size(frame, found, single=True) if bands else None
        if size is None:
            return []
        out = []
        for c in bands:
            if abs(c.fit.r - size) > BAND_SIZE_TOLERANCE * size:
                # A band a few rows high bends too little to fix its own radius (a
                # saturated node's reads large besides): its rim on the circle of the
                # frame's node size is a node's stripe too.
                fit = fit_circle_of_radius(c.xs, c.ys, size, c.fit.cx, c.fit.cy)
                if not self._good(fit, frame):
                    continue
                c = dataclasses.replace(c, fit=fit)
            det = self._verdict(frame, c, allow_straight=True)
            if det is not None:
                out.append(det)
        return out

    # --- measuring a candidate ----------------------------------------------------------

    def _measure(self, frame: _Frame, c: _Candidate) -> None:
        self._measure_all(frame, [c])

    def _verdict_near_the_top(self, frame: _Frame, c: _Candidate) -> Detection | None:
        """A clipped node measured again, its rows cut near full scale.

        Far past full scale a node's half-height lies out in its optics' tail and
        halo, and the sensor's column blooming stretches it up and down: its outline
        there is soft and no circle. Near the clip level the rim hugs the disk."""
        again = c.same_pixels()  # _measure_all redoes the rest
        self._measure_all(frame, [again], cut=self.clipped_cut)
        det = self._verdict(frame, again)
        if det is None and c.reject == "not a circle":
            det = self._verdict_on_clipped_rows(frame, c) or self._verdict_unbloomed(frame, c)
        if det is None:
            c.reject = again.reject if again.reject != "no fit" else c.reject
        return det

    def _verdict_unbloomed(self, frame: _Frame, c: _Candidate) -> Detection | None:
        """A clipped node whose outline blooming stretched along the columns, judged
        with its rim points moved back by the sweep that best makes them a circle.

        Charge over full scale spills mostly along the columns: it lifts the rows above
        and below a node's disk past the half-height cut, much less the columns beside
        it. Its outline is the disk swept up and down by a few pixels: the rim's rows
        nearer than the sweep to the centre end on the disk's widest chord, those
        beyond on the disk moved up (or down) by the sweep. Not for a candidate the
        frame cuts: a panel's corner there bends to a circle by some sweep too."""
        if c.fit is None or c.xs.size < 2 * self.min_points or any(self._cut_by_frame(frame, c)):
            return None
        n = c.xs.size
        rows, has, ys = kernels.swept_fits(c.xs, c.ys, c.fit.cy, BLOOM_SWEEPS_PX, 1)
        fits = fits_from_rows(rows, has)
        good = [(self._quality(f), i) for i, f in enumerate(fits) if self._good(f, frame)]
        if not good:
            return None
        _, i = max(good)
        moved = ys[i * n : (i + 1) * n]
        again = dataclasses.replace(
            c, reject=None, ys=moved, fit=fits[i], y_min=float(moved.min()), y_max=float(moved.max())
        )
        return self._verdict(frame, again)

    def _verdict_on_clipped_rows(self, frame: _Frame, c: _Candidate) -> Detection | None:
        """A clipped, striped node judged on the rim points of its clipped rows alone.

        Far over full scale, a short pulse's rows all clip, and each one's rim
        crossing lies the same way out in the optics' tail: on one circle, a little
        larger than the disk. The rows between its stripes, and those just beyond its
        top and bottom, are lit only by the blur of the clipped rows around them: their
        runs are as wide as those rows' chords, not their own, and fall off the circle
        inside the disk and outside it. Only a striped node's clipped rows come in
        separate stripes: a fixture's bar clips in one run of rows, and its middle rows
        alone fit a circle too loosely to tell its straight ends."""
        again = c.same_pixels()
        self._measure_all(frame, [again], floor=CLIPPED_ROW_SHARE * (c.peak - c.local))
        if not kernels.has_row_gap(again.ys, 1.0):
            return None
        return self._verdict(frame, again)

    def _measure_all(self, frame: _Frame, cands: list[_Candidate], cut: float = 0.5, floor: float = 0.0) -> None:
        """Edge points (left and right rim crossings of each lit row, at ``cut`` of the
        row's height; only rows standing ``floor`` or more over the background), rim
        blur and circle fit of every candidate; the row work and the fits run batched.

        Each row is searched only near the candidate's own pixels in it (MARGIN px
        beyond them; farther pixels read as the local background), so a neighbour in
        the same row cannot lend it an edge. The windows of all candidates (which
        share one label image) are read in place in the gray frame; smoothing and
        masking, the rows, the fits and the blur estimates are one call of a compiled
        kernel (:func:`.kernels.measure_windows`) for all of them.
        """
        w = frame.w
        if not cands:
            return
        boxes, labels, label_starts = [], [], [0]
        for c in cands:
            x0, y0 = max(0, c.x0 - MARGIN), max(0, c.y0 - MARGIN)
            boxes.append((x0, y0, min(w, c.x1 + MARGIN) - x0, min(frame.h, c.y1 + MARGIN) - y0))
            labels.extend(c.labels)
            label_starts.append(len(labels))
        box = np.ascontiguousarray(np.array(boxes, np.intp).T)  # one row per field, contiguous
        first = cands[0]  # the candidates of one call share their label image
        xs, ys, summary = kernels.measure_windows(
            frame.gray_in(boxes), box[0], box[1], box[2], box[3],
            first.label_img, np.array(labels, np.int32), np.array(label_starts, np.intp),
            first.scale, first.ox, first.oy, MARGIN, frame.background, RIM_TAPS,
            max(self.min_contrast_dn, 4 * frame.noise, floor), w, STEP, cut, 1,
        )  # fmt: skip
        end = 0
        for c, row in zip(cands, summary.tolist(), strict=True):
            local, peak, has, cx, cy, r, rms, inliers, points, sigma, x_min, y_min, x_max, y_max, n = row
            c.local, c.peak = local, peak
            if n:
                start, end = end, end + int(n)
                c.xs, c.ys = xs[start:end], ys[start:end]
                c.sigma, c.x_min, c.y_min, c.x_max, c.y_max = sigma, x_min, y_min, x_max, y_max
            else:
                c.xs = c.ys = NO_POINTS
                c.sigma = float("inf")
            c.fit = Fit(cx, cy, r, rms, inliers, int(points)) if has and n >= self.min_points else None

    # --- grouping the stripes of one node, splitting joined nodes -----------------------

    def _group(self, frame: _Frame, comps: list[_Candidate]) -> list[_Candidate]:
        """Merge vertically stacked components whose edge points fit one circle."""
        refused: set[tuple[tuple[int, ...], tuple[int, ...]]] = set()
        while len(comps) > 1:
            best = None
            for i, a in enumerate(comps):
                for j in range(i + 1, len(comps)):
                    b = comps[j]
                    wa, wb = a.x1 - a.x0, b.x1 - b.x0
                    if min(a.x1, b.x1) - max(a.x0, b.x0) < 0.4 * min(wa, wb):
                        continue
                    # Two stripes of one node are at most a diameter apart.
                    gap = max(a.y0, b.y0) - min(a.y1, b.y1)
                    if gap > 1.1 * max(wa, wb) or gap < -2:
                        continue
                    key = (tuple(a.labels), tuple(b.labels))
                    if key in refused or (best is not None and gap >= best[0]):
                        continue
                    if self._outside_circle(a, b) or self._outside_circle(b, a):
                        refused.add(key)  # not worth measuring: a node and something beside it
                        continue
                    if best is None or gap < best[0]:
                        best = (gap, i, j, key)
            if best is None:
                break
            _, i, j, key = best
            a, b = comps[i], comps[j]
            u = _Candidate(
                a.labels + b.labels,
                a.label_img,
                a.ox,
                a.oy,
                min(a.x0, b.x0),
                min(a.y0, b.y0),
                max(a.x1, b.x1),
                max(a.y1, b.y1),
                a.scale,
                a.area + b.area,
            )
            self._measure(frame, u)
            if self._consistent(u.fit, a, b) and self._reject(frame, u, partial=True) is None:
                comps = [c for k, c in enumerate(comps) if k not in (i, j)] + [u]
            else:
                refused.add(key)
        return comps

    def _outside_circle(self, a: _Candidate, b: _Candidate) -> bool:
        """``a`` fits a circle well and ``b`` reaches beyond it by more than the merged
        circle may move (:meth:`_consistent`): ``b`` is no stripe of ``a``'s node.
        Measuring the pair first would read every pixel of both (a node beside a
        panel made most of the grouping's work on hard frames)."""
        fit = a.fit
        if not self._good(fit):
            return False
        reach = (1.0 + GROUP_REACH) * fit.r + 2 * a.scale  # the label boxes are a label pixel coarse
        return b.x0 < fit.cx - reach or b.x1 > fit.cx + reach or b.y0 < fit.cy - reach or b.y1 > fit.cy + reach

    def _consistent(self, fit: Fit | None, a: _Candidate, b: _Candidate) -> bool:
        """Both parts' own fits, when they are circles, agree with the merged circle."""
        if fit is None:
            return False
        for part in (a, b):
            if self._good(part.fit):
                if math.hypot(part.fit.cx - fit.cx, part.fit.cy - fit.cy) > GROUP_REACH * fit.r:
                    return False
                if abs(part.fit.r - fit.r) > GROUP_REACH * fit.r:
                    return False
        return True

    def _fixture_shaped(self, c: _Candidate) -> bool:
        """A panel or a tube, not nodes joined by a halo (whose outline is arcs), so not
        worth splitting (the split costs more than all else a frame's panel needs):
        straight left and right sides, or nearly all rim points on the sides of
        their smallest enclosing rectangle, at any angle. Two joined disks touch that
        rectangle only near their tangent points (a third to a half of their rim)."""
        if c.xs.size < 2 * self.min_points:
            return False
        return (c.fit is not None and self._straight(c, c.fit, trim=False)) or self._rectangular(c)

    def _rectangular(self, c: _Candidate) -> bool:
        """Nearly all rim points on the sides of their smallest enclosing rectangle."""
        return self._rectangle(c) is not None

    def _rectangle_tilt(self, c: _Candidate) -> float | None:
        """How far (degrees) the rectangle that nearly all rim points lie on is turned
        from the rows and columns, or None when they lie on none."""
        rect = self._rectangle(c)
        return None if rect is None else _turn_from_axes(rect[2])

    def _rectangle(self, c: _Candidate) -> tuple | None:
        """The smallest rectangle round the rim points (as ``cv2.minAreaRect`` gives
        it) when nearly all of them lie on its sides, or None."""
        if c.xs.size < 2 * self.min_points:
            return None
        (cx, cy), (w, h), angle = cv2.minAreaRect(np.column_stack((c.xs, c.ys)).astype(np.float32))
        tol = max(RECTANGLE_TOLERANCE_PX, RECTANGLE_TOLERANCE * min(w, h))
        if kernels.share_on_rectangle(c.xs, c.ys, cx, cy, w, h, angle, tol) < RECTANGLE_SHARE:
            return None
        return (cx, cy), (w, h), angle

    def _tilted_bar(self, c: _Candidate, fit: Fit) -> bool:
        """A band whose rim points lie on a rectangle turned BAR_TILT_DEG or more from
        the rows, and closer to it than to their circle. A node's short middle stripe
        bulges by under the rectangle's tolerance, so its rim lies on a rectangle too,
        which a few missing row ends can turn by degrees; but it lies on its circle
        closer still, where a bar's straight ends leave its circle by pixels."""
        rect = self._rectangle(c)
        if rect is None:
            return False
        (cx, cy), (w, h), angle = rect
        if _turn_from_axes(angle) < BAR_TILT_DEG:
            return False
        rect, circle = kernels.rectangle_and_circle_rms(c.xs, c.ys, cx, cy, w, h, angle, fit.cx, fit.cy, fit.r)
        return rect < circle

    def _split(self, frame: _Frame, c: _Candidate) -> list[Detection]:
        """Nodes whose halos merged into one candidate part at a higher threshold."""
        if c.area < 150:
            return []
        own = kernels.own_mask(c.label_img, c.label_array, c.scale, c.ox, c.oy, c.x0, c.y0, c.x1, c.y1)
        roi = frame.gray[c.y0 : c.y1, c.x0 : c.x1]
        # A large window is cut at half resolution: the glow between joined nodes is
        # still pixels wide there, and a panel's window (the common case, never split)
        # costs a quarter. The parts' rims are read at full resolution all the same.
        k = 2 if roi.size > SPLIT_HALF_RES_PX else 1
        if k == 2:
            size = ((c.x1 - c.x0) // 2, (c.y1 - c.y0) // 2)
            roi = cv2.resize(roi, size, interpolation=cv2.INTER_AREA)
            own = cv2.resize(own, size, interpolation=cv2.INTER_NEAREST)
        else:
            roi = cv2.GaussianBlur(roi, (3, 3), 0)
        closing = max(1, self.closing_rows // k)
        # Parts of joined nodes are each a fair share of the whole, not a fragment.
        least = 0.3 * min(c.x1 - c.x0, c.y1 - c.y0)
        start = 0
        while True:
            # The next level that parts it (threshold, vertical closing, 8-way labels
            # and stats, as OpenCV gives them: :func:`.kernels.split_level`), in one call.
            level, base, sub, ids, stats = kernels.split_parts(roi, own, c.peak, SPLIT_SHARES, start, closing, k, least)
            if level < 0:
                return []
            start = level + 1
            parts = [
                _Candidate(
                    [i],
                    sub,
                    c.x0,
                    c.y0,
                    c.x0 + k * x,
                    c.y0 + k * y,
                    c.x0 + k * (x + cw),
                    c.y0 + k * (y + ch),
                    k,
                    k * k * area,
                )  # fmt: skip
                for i, (x, y, cw, ch, area) in zip(ids.tolist(), stats.tolist(), strict=True)
            ]
            self._measure_all(frame, parts)
            for part in parts:
                # A node stands out of the glow that joined it to another; a patch of
                # texture inside a bright panel does not.
                if part.peak - part.local < 0.5 * (part.peak - max(base, frame.background)) or (
                    part.peak - part.local < 0.5 * (part.peak - frame.background)
                ):
                    part.fit = None
            dets = [d for d in (self._verdict(frame, p) for p in self._group(frame, parts)) if d]
            if dets:
                return dets

    # --- verdict ------------------------------------------------------------------------

    def _good(self, fit: Fit | None, frame: _Frame | None = None) -> bool:
        if fit is None:
            return False
        if frame is not None and not (frame.rmin <= fit.r <= frame.rmax):
            return False
        return fit.inliers >= self.min_inliers and fit.rms <= max(self.max_abs_rms, self.max_rel_rms * fit.r)

    def _quality(self, fit: Fit) -> float:
        """How well the points hold to the circle: inlier share, less for their RMS."""
        return (1.0 - fit.rms / (self.max_rel_rms * fit.r + self.max_abs_rms)) * fit.inliers

    def _verdict(self, frame: _Frame, c: _Candidate, allow_straight: bool = False) -> Detection | None:
        """The detection this candidate is, or None (the reason is left in ``c.reject``)."""
        c.reject = self._reject(frame, c, allow_straight=allow_straight)
        if c.reject:
            return None
        fit = c.fit
        quality = self._quality(fit)
        sharp = 1.0 / (1.0 + max(0.0, c.sigma - 0.8))
        support = min(1.0, c.xs.size / (1.5 * fit.r))
        score = max(0.01, min(1.0, quality * sharp * support))
        return make_detection(
            fit.cx,
            fit.cy,
            fit.r,
            score,
            frame.w,
            frame.h,
            method="blob",
            points=fit.n,
            rms=fit.rms,
            inliers=fit.inliers,
            edge_sigma=c.sigma,
        )

    def _reject(self, frame: _Frame, c: _Candidate, partial: bool = False, allow_straight: bool = False) -> str | None:
        """Why the candidate is not a node, or None when it is one.

        ``partial``: judge a union of stripes still being grown, which may not yet
        show enough of its node to count on its own.

        The tests, in order (one compiled call, :func:`.kernels.judge`, but for the
        tilted bar's rectangle, which is OpenCV's):

        - a circle (inlier share, RMS off it, a radius looked for); cut by the frame,
          a panel's corner leaves two straight sides that a circle follows but
          loosely, so there it must hold more of its points;
        - more than a sliver along the border cutting it (too little of anything to
          fit its radius); and cut to half its disk or less, an arc must hold to its
          circle by a share of its radius alone (the RMS's absolute floor, meant for
          small whole outlines, let the straight sides of a small panel's corner pass);
        - a rim neither soft (a reflection, an out-of-focus glow) nor sharper than
          the optics allow (texture, compression edges);
        - standing out of what surrounds it, not only of the ceiling (a patch of
          glare inside a bright panel does not);
        - enough rim points, on both sides (unless the frame cuts that side off: a
          sliver of halo or the straight side of a panel fits a huge circle);
        - lying in (or in the halo just around) its circle, and filling a fair share
          of the part of it inside the frame, of which there must be enough (a node
          mostly outside cannot be told from a glow or a reflection cut by the edge);
        - a band spanning less than its circle's height, with round ends, not a
          tube's straight ones (:meth:`_straight`), and not a bar turned from the
          rows (a node's stripes lie along them; cut by the frame, a node's few rim
          points may lie on a turned rectangle too, so only whole candidates);
        - a whole outline that is no ellipse (a reflection seen obliquely).
        """
        fit = c.fit
        if fit is None:
            return "no fit"
        coarse = frame.coarse
        cand = np.array(
            [fit.cx, fit.cy, fit.r, fit.rms, fit.inliers, c.x0, c.y0, c.x1, c.y1]
            + [c.x_min, c.x_max, c.y_min, c.y_max, c.sigma, c.peak, c.local, c.area]
        )
        code, bar = kernels.judge(
            cand, c.xs, c.ys, c.label_img, c.label_array, c.scale, c.ox, c.oy,
            coarse.ceiling, *coarse.excess.shape, coarse.scale, frame.w, frame.h, frame.rmin, frame.rmax,
            frame.params, partial, allow_straight,
        )  # fmt: skip
        if bar and self._tilted_bar(c, fit):
            return "tilted bar"
        return kernels.REJECTIONS[code]

    @functools.cached_property
    def judge_params(self) -> np.ndarray:
        """The thresholds :func:`.kernels.judge` reads (its P_* indices)."""
        return np.array(
            [self.min_inliers, self.max_abs_rms, self.max_rel_rms, self.min_inliers_at_edge, self.min_sliver_px]
            + [self.max_edge_sigma, self.max_edge_sigma_rel, self.min_edge_sigma, self.min_points, self.min_fill]
            + [self.min_fill_striped, self.min_in_frame, HALF_DISK_BLUR_PX, STRAIGHT_TRIM, SOLID_BAND_ROWS],
            np.float64,
        )

    @staticmethod
    def _cut_by_frame(frame: _Frame, c: _Candidate) -> tuple[bool, bool, bool, bool]:
        """Whether the frame's left, top, right and bottom border cut the candidate."""
        return c.x0 <= 0, c.y0 <= 0, c.x1 >= frame.w, c.y1 >= frame.h

    @staticmethod
    def _straight(c: _Candidate, fit: Fit, trim: bool = True) -> bool:
        """True when each side's rim points lie on a line better than on the circle,
        all of them or (``trim``, for a solid band tall enough for its circle to bend
        the middle rows by a pixel) those of its middle rows: a panel's rounded
        corners bend the ends of its sides as an arc would. The stripes of a node
        have gaps between them, and stay judged whole (:func:`.kernels.straight_sides`)."""
        return kernels.straight_sides(
            c.xs, c.ys, fit.cx, fit.cy, fit.r, c.y_min, c.y_max, trim, STRAIGHT_TRIM, SOLID_BAND_ROWS
        )

    def _suppress(self, frame: _Frame, found: list[Detection]) -> list[Detection]:
        """One detection per node, and, when whole nodes agree on a size, only that size
        (one compiled call, :func:`.kernels.suppress`).

        Best score first, one detection per centre; a circle lying inside a larger one
        is one stripe of that node fitted alone; two nodes' disks never overlap (the
        luminaires stand apart): of two circles overlapping by more than a sliver, one
        is a stripe group of the other's node. And all nodes of a testbed are the same
        luminaire under the same ceiling, so they share one radius in a frame; a panel
        or tube end that passed as a circle does not.
        """
        if not found:
            return []
        kept = kernels.suppress(
            _properties(found), frame.w, frame.h, self.same_size_nodes, self.size_tolerance, OVERLAP, WHOLE_NODE_POINTS
        )
        return [found[i] for i in kept.tolist()]

    @staticmethod
    def _node_size(frame: _Frame, found: list[Detection], single: bool = False) -> float | None:
        """The radius whole nodes of the frame agree on (at least two within 10 %, or
        with ``single`` one fully outlined node), or None (:func:`.kernels.node_size`)."""
        if not found:
            return None
        size = kernels.node_size(_properties(found), np.arange(len(found)), frame.w, frame.h, single, WHOLE_NODE_POINTS)
        return None if math.isnan(size) else size


def _properties(found: list[Detection]) -> np.ndarray:
    """The detections' centre, radius, score and rim points, a row each, for the kernels."""
    return np.array([(d.cx, d.cy, d.radius, d.score, d.extra["points"]) for d in found], np.float64)


@dataclass
class _Frame:
    """Per-frame context (so a detector instance keeps no state between frames)."""

    gray: LazyGray
    w: int
    h: int
    rmin: float
    rmax: float
    coarse: CoarseMap
    params: np.ndarray  # the detector's thresholds, as kernels.judge reads them
    canvas: np.ndarray | None = None  # a colour frame's windows, converted (gray_in)

    @property
    def noise(self) -> float:
        return self.coarse.noise

    @property
    def background(self) -> float:
        return self.coarse.background

    def gray_in(self, boxes: list[tuple[int, int, int, int]]) -> np.ndarray:
        """A frame-sized gray image (C-contiguous) whose pixels are the frame's gray
        levels at least inside ``boxes`` (x, y, w, h): the gray frame itself, or for a
        colour frame (converted only where it is read) a canvas with those windows
        converted into it."""
        full = self.gray.full
        if full is not None:
            return full
        if self.canvas is None:
            self.canvas = np.empty((self.h, self.w), np.uint8)
        for x, y, bw, bh in boxes:
            self.canvas[y : y + bh, x : x + bw] = self.gray[y : y + bh, x : x + bw]
        return self.canvas


def _turn_from_axes(angle_deg: float) -> float:
    """How far (degrees) a rectangle at ``angle_deg`` (``cv2.minAreaRect``'s) is turned
    from the rows or the columns, whichever is nearer."""
    turn = angle_deg % 90.0
    return min(turn, 90.0 - turn)
