"""Our detector, built for these frames: bright, roughly circular lights that may be
striped by the rolling shutter, cut by the frame edge, wrapped in a halo, or
imitated by reflections and fixtures.

1. **Candidates** — pixels standing out of a coarse background map by a
   noise- and frame-relative margin, closed vertically so thin dark stripes do not
   split a node, labelled with ``cv2.connectedComponentsWithStats`` (at half
   resolution on large frames).
2. **Edge points** — a node's stripes are horizontal, so in every lit row the two
   ends of the run lie on the node's circle whatever the stripe pattern. Each row is
   cut at half its own height above the local background (the middle of a blurred
   step, which stays on the rim whether the row is fully on, on a stripe's ramp, or
   saturated with a glow outside), with sub-pixel interpolation. Ends that touch the
   frame border are not circle points and are dropped.
3. **Circle fit** — algebraic (Kåsa) fit, then robust Gauss–Newton steps on the
   geometric distance (Tukey weights): this recovers the whole circle of a node cut
   by the edge or showing only a few bright stripes.
4. **Grouping and splitting** — components stacked in one column whose edge points
   fit one circle are the bright stripes of one node and merge; a component that
   is no circle is re-cut at higher levels, which parts nodes joined by their halos.
5. **Verdict** — a node is a circle (rejects panels, tubes, stretched reflections),
   with a sharp rim (rejects soft reflections), round ends (rejects tube ends),
   filling a fair share of itself; and all nodes of a testbed being one luminaire
   under one ceiling, whole nodes in a frame share one radius.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from detection.detectors.base import Detection, default_radius_range, make_detection, to_gray

SQRT_2PI = math.sqrt(2.0 * math.pi)
MARGIN = 4  # px around a candidate searched for its rim
STEP = 4  # px each side of a rim crossing over which its height is measured


@dataclass
class Fit:
    """A fitted circle and how well its points agree with it."""

    cx: float
    cy: float
    r: float
    rms: float  # RMS residual of the inliers, px
    inliers: float  # share of points within tolerance
    n: int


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
    xs: np.ndarray = field(default_factory=lambda: np.empty(0))
    ys: np.ndarray = field(default_factory=lambda: np.empty(0))
    sigma: float = float("inf")  # edge blur estimate, px
    peak: float = 0.0
    local: float = 0.0  # background level around it
    area: int = 0  # pixels of its mask
    own: np.ndarray | None = None  # its mask around (own_x0, own_y0)
    own_x0: int = 0
    own_y0: int = 0
    fit: Fit | None = None
    reject: str | None = None  # why the verdict said no


def background_map(gray: np.ndarray, block: int = 32) -> tuple[np.ndarray, float]:
    """The ceiling's level under every pixel (uint8) and its mean: block means, the
    darkest of each 3×3 blocks (so a node lifting its block does not lift the map),
    spread back over the blocks."""
    h, w = gray.shape
    hb, wb = max(1, h // block), max(1, w // block)
    # An integer shrink of the covered part is a plain block mean (and fast).
    small = cv2.resize(gray[: hb * block, : wb * block], (wb, hb), interpolation=cv2.INTER_AREA)
    small = cv2.erode(small, np.ones((3, 3), np.uint8), borderType=cv2.BORDER_REPLICATE)
    # Nearest is enough: the map only offsets a threshold that has a wide margin.
    return cv2.resize(small, (w, h), interpolation=cv2.INTER_NEAREST), float(small.mean())


def candidate_scale(w: int, h: int) -> int:
    """Frame pixels per pixel of the image candidates are found on.

    Full resolution for small frames; half from 0.3 MP (a node of radius ≥ 4 px
    survives it, and thresholding and labelling cost a quarter); on larger frames
    the factor that leaves about half a megapixel (8 for a 33 MP photograph, where
    it also averages a node's stripes into one component). Rims and stripes are
    always read at full resolution.
    """
    px = w * h
    if px < 300_000:
        return 1
    return max(2, int(round(math.sqrt(px / 500_000))))


def pixel_noise(gray: np.ndarray) -> float:
    """Pixel noise (DN) from neighbour differences, blind to smooth background changes."""
    rows = gray[::6].astype(np.int16)
    diff = np.abs(rows[:, 1:] - rows[:, :-1]).ravel()
    counts = np.cumsum(np.bincount(diff, minlength=256))
    median = int(np.searchsorted(counts, counts[-1] / 2.0))
    return max(1.0, 1.4826 * median / math.sqrt(2.0))


def disk_area_in_frame(cx: float, cy: float, r: float, w: int, h: int) -> float:
    """Area of the disk inside the frame, summed row by row."""
    ys = np.arange(max(0, int(cy - r)), min(h, int(cy + r) + 1)) + 0.5
    half = np.sqrt(np.clip(r * r - (ys - cy) ** 2, 0.0, None))
    return float(np.clip(np.minimum(cx + half, w) - np.maximum(cx - half, 0.0), 0.0, None).sum())


def _det3(m: np.ndarray) -> np.ndarray:
    return (
        m[:, 0, 0] * (m[:, 1, 1] * m[:, 2, 2] - m[:, 1, 2] * m[:, 2, 1])
        - m[:, 0, 1] * (m[:, 1, 0] * m[:, 2, 2] - m[:, 1, 2] * m[:, 2, 0])
        + m[:, 0, 2] * (m[:, 1, 0] * m[:, 2, 1] - m[:, 1, 1] * m[:, 2, 0])
    )


def _solve3_batch(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Solve many 3×3 systems ``m[k] @ x = v[k]``; NaN rows where ``m[k]`` is singular.

    One batched LAPACK call (a per-system loop, or Cramer's rule in NumPy, costs
    several times more at this size); singular systems are swapped for the
    identity first, since one of them would fail the whole batch.
    """
    singular = ~(np.abs(_det3(m)) >= 1e-12)
    if singular.any():
        m = m.copy()
        m[singular] = np.eye(3)
    out = np.linalg.solve(m, v[:, :, None])[:, :, 0]
    out[singular] = np.nan
    return out


def fit_circles(xs: np.ndarray, ys: np.ndarray, group: np.ndarray, count: int, iterations: int = 2) -> list[Fit | None]:
    """Robust circles through ``count`` groups of points at once (``group[i]`` names
    point i's group): Kåsa start, then IRLS Gauss–Newton on the geometric distance
    with Tukey weights. One vectorised pass for all the candidates of a frame, since
    a Python loop per candidate would cost more than the arithmetic."""
    sizes = np.bincount(group, minlength=count)
    if xs.size == 0:
        return [None] * count

    def gsum(values: np.ndarray) -> np.ndarray:
        return np.bincount(group, weights=values, minlength=count)

    safe = np.maximum(sizes, 1)
    mx, my = gsum(xs) / safe, gsum(ys) / safe
    x, y = xs - mx[group], ys - my[group]
    z = x * x + y * y
    # Kåsa: z = 2a·x + 2b·y + c, by its normal equations per group.
    m = np.empty((count, 3, 3))
    m[:, 0, 0], m[:, 0, 1], m[:, 0, 2] = gsum(x * x), gsum(x * y), gsum(x)
    m[:, 1, 1], m[:, 1, 2], m[:, 2, 2] = gsum(y * y), gsum(y), sizes
    m[:, 1, 0], m[:, 2, 0], m[:, 2, 1] = m[:, 0, 1], m[:, 0, 2], m[:, 1, 2]
    v = np.stack([gsum(x * z), gsum(y * z), gsum(z)], axis=1)
    ok = sizes >= 5
    sol = _solve3_batch(m, v)
    cx, cy = sol[:, 0] / 2.0, sol[:, 1] / 2.0
    r2 = sol[:, 2] + cx * cx + cy * cy
    ok &= np.isfinite(r2) & (r2 > 0)
    r = np.sqrt(np.where(ok, r2, 1.0))
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    for it in range(iterations):
        dx, dy = x - cx[group], y - cy[group]
        d = np.sqrt(dx * dx + dy * dy) + 1e-9
        res = d - r[group]
        absres = np.abs(res)
        if it == 0:
            # Clean outlines everywhere (under 3 % of points off by more than a pixel or
            # 3 % of the radius): the algebraic fit is already the geometric one.
            off = np.bincount(group, weights=(absres > np.maximum(1.0, 0.03 * r)[group]), minlength=count)
            if bool(np.all(off[ok] <= 0.03 * sizes[ok])):
                break
        # Per-group median of |res|: sort within groups, take the middle element.
        by = np.lexsort((absres, group))
        med = absres[by][np.minimum(starts + sizes // 2, max(0, xs.size - 1))]
        c = 4.685 * np.maximum(0.5, 1.4826 * med)[group]
        w = np.where(absres < c, (1.0 - (res / c) ** 2) ** 2, 0.0)
        jx, jy = -dx / d, -dy / d
        a = np.empty((count, 3, 3))
        a[:, 0, 0], a[:, 0, 1], a[:, 0, 2] = gsum(w * jx * jx), gsum(w * jx * jy), -gsum(w * jx)
        a[:, 1, 1], a[:, 1, 2], a[:, 2, 2] = gsum(w * jy * jy), -gsum(w * jy), gsum(w)
        a[:, 1, 0], a[:, 2, 0], a[:, 2, 1] = a[:, 0, 1], a[:, 0, 2], a[:, 1, 2]
        b = -np.stack([gsum(w * jx * res), gsum(w * jy * res), -gsum(w * res)], axis=1)
        b[~ok] = 0.0
        step = _solve3_batch(a, b)
        step = np.where(np.isfinite(step), step, 0.0)
        cx, cy, r = cx + step[:, 0], cy + step[:, 1], r + step[:, 2]
        ok &= np.isfinite(r) & (r > 0)
        r = np.where(ok, r, 1.0)
        if float(np.abs(step).max()) < 1e-3:
            break
    res = np.sqrt((x - cx[group]) ** 2 + (y - cy[group]) ** 2) - r[group]
    tol = np.maximum(1.5, 0.06 * r)[group]
    inl = np.abs(res) < tol
    n_in = np.bincount(group, weights=inl.astype(float), minlength=count)
    sq = np.bincount(group, weights=np.where(inl, res * res, 0.0), minlength=count)
    fits: list[Fit | None] = []
    for k in range(count):
        if not ok[k] or n_in[k] == 0:
            fits.append(None)
            continue
        rms = math.sqrt(sq[k] / n_in[k])
        fits.append(
            Fit(float(cx[k] + mx[k]), float(cy[k] + my[k]), float(r[k]), rms, float(n_in[k] / sizes[k]), int(sizes[k]))
        )
    return fits


def fit_circle(xs: np.ndarray, ys: np.ndarray) -> Fit | None:
    """Robust circle through one set of points (see :func:`fit_circles`)."""
    if xs.size < 5:
        return None
    return fit_circles(np.asarray(xs, float), np.asarray(ys, float), np.zeros(xs.size, dtype=np.intp), 1)[0]


@dataclass
class BlobDetector:
    """Threshold, row-edge points, robust circle fit, stripe grouping, verdict."""

    name: str = "blob"
    low_fraction: float = 0.15  # candidate margin, share of the frame's peak above background
    min_contrast_dn: float = 18.0
    closing_rows: int = 5
    max_rel_rms: float = 0.05
    max_abs_rms: float = 0.75
    min_inliers: float = 0.75
    max_edge_sigma: float = 2.15
    # A large node of a high-resolution photograph may be blurred over more pixels
    # (a reflection stays far softer: its blur grows with its size too).
    max_edge_sigma_rel: float = 0.03
    min_edge_sigma: float = 0.7  # sharper than the optics allow: texture or compression edges
    min_points: int = 8
    min_fill: float = 0.33  # share of the in-frame disk the candidate must cover
    min_in_frame: float = 0.2  # share of the disk that must lie inside the frame
    same_size_nodes: bool = True
    size_tolerance: float = 0.35

    def detect(self, image: np.ndarray) -> list[Detection]:
        gray = to_gray(image)
        h, w = gray.shape
        rmin, rmax = default_radius_range(w, h)
        frame = _Frame(gray, w, h, rmin, rmax)
        scale = candidate_scale(w, h)
        small = cv2.resize(gray, (w // scale, h // scale), interpolation=cv2.INTER_AREA) if scale > 1 else gray
        small_noise = pixel_noise(small)
        frame.noise = small_noise * scale  # averaging k×k pixels divides the noise by k
        bgmap, frame.background = background_map(small, max(2, 32 // scale))
        frame.bgmap, frame.scale = bgmap, scale
        excess = cv2.subtract(small, bgmap)
        peak = float(excess.max())
        if peak < max(self.min_contrast_dn, 5 * small_noise):
            return []
        delta = max(self.min_contrast_dn, 5 * small_noise, self.low_fraction * peak)
        _, mask = cv2.threshold(excess, delta, 1, cv2.THRESH_BINARY)
        rows = max(3, self.closing_rows // scale)
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((rows, 1), np.uint8))
        count, labels, stats, _ = cv2.connectedComponentsWithStatsWithAlgorithm(mask, 8, cv2.CV_32S, cv2.CCL_BBDT)
        comps = []
        for i, (x, y, cw, ch, area) in enumerate(stats[1:].tolist(), start=1):
            if area * scale * scale < 20 or max(cw, ch) * scale < 6:
                continue
            if max(cw, ch) * scale > 2.2 * rmax:
                continue  # far larger than any node: a panel or a washed-out region
            comps.append(_Candidate([i], labels, 0, 0, x * scale, y * scale, (x + cw) * scale, (y + ch) * scale, scale))
        self._measure_all(frame, comps)
        found = []
        for c in self._group(frame, comps):
            det = self._verdict(frame, c)
            if det is not None:
                found.append(det)
            elif c.reject in ("not a circle", "spills out", "elongated"):
                found.extend(self._split(frame, c))
        return self._suppress(frame, found)

    # --- measuring a candidate ----------------------------------------------------------

    @staticmethod
    def _own_mask(c: _Candidate, x0: int, y0: int, x1: int, y1: int) -> np.ndarray:
        """The candidate's pixels in the frame window [x0, x1) × [y0, y1), as 0/1."""
        k = c.scale
        lx0, ly0, lx1, ly1 = x0 // k, y0 // k, -(-x1 // k), -(-y1 // k)
        out = np.zeros((ly1 - ly0, lx1 - lx0), np.uint8)
        lh, lw = c.label_img.shape
        ox, oy = c.ox // k, c.oy // k
        ax0, ay0 = max(lx0, ox), max(ly0, oy)
        ax1, ay1 = min(lx1, ox + lw), min(ly1, oy + lh)
        if ax1 > ax0 and ay1 > ay0:
            window = c.label_img[ay0 - oy : ay1 - oy, ax0 - ox : ax1 - ox]
            hit = window == c.labels[0] if len(c.labels) == 1 else np.isin(window, c.labels)
            out[ay0 - ly0 : ay1 - ly0, ax0 - lx0 : ax1 - lx0] = hit
        if k > 1:
            out = cv2.resize(out, (out.shape[1] * k, out.shape[0] * k), interpolation=cv2.INTER_NEAREST)
            out = out[y0 - ly0 * k : y0 - ly0 * k + (y1 - y0), x0 - lx0 * k : x0 - lx0 * k + (x1 - x0)]
        return np.ascontiguousarray(out)

    def _measure(self, frame: _Frame, c: _Candidate) -> None:
        self._measure_all(frame, [c])

    def _measure_all(self, frame: _Frame, cands: list[_Candidate]) -> None:
        """Edge points (left and right rim crossings of each lit row), rim blur and
        circle fit of every candidate; the row work and the fits run batched."""
        gray, w, h = frame.gray, frame.w, frame.h
        blocks, masks, row_ys, x0s = [], [], [], []
        for c in cands:
            x0, y0 = max(0, c.x0 - MARGIN), max(0, c.y0 - MARGIN)
            x1, y1 = min(w, c.x1 + MARGIN), min(h, c.y1 + MARGIN)
            roi = gray[y0:y1, x0:x1]
            own = self._own_mask(c, x0, y0, x1, y1)
            c.area = cv2.countNonZero(own)
            c.own, c.own_x0, c.own_y0 = own, x0, y0
            # The local background: the darker pixels of the window's border, which
            # lies MARGIN pixels outside the candidate wherever the frame allows.
            border = np.concatenate([roi[0], roi[-1], roi[1:-1, 0], roi[1:-1, -1]])
            c.local = (
                float(np.partition(border, border.size // 4)[border.size // 4])
                if border.size >= 8
                else frame.background
            )
            rows = np.flatnonzero(own.any(axis=1))
            blocks.append(cv2.GaussianBlur(roi.astype(np.float32), (5, 5), 0.9)[rows])
            masks.append(own[rows])
            row_ys.append(rows + y0)
            x0s.append(x0)
            c.xs = c.ys = np.empty(0)
            c.fit = None
        if not blocks or sum(b.shape[0] for b in blocks) == 0:
            return
        # All candidates' rows in one array, padded far below any threshold.
        cols = max(b.shape[1] for b in blocks)
        total = sum(b.shape[0] for b in blocks)
        v = np.full((total, cols), -1e9, np.float32)
        own = np.zeros((total, cols), np.uint8)
        at = 0
        for b, m in zip(blocks, masks, strict=True):
            v[at : at + b.shape[0], : b.shape[1]] = b
            own[at : at + b.shape[0], : b.shape[1]] = m
            at += b.shape[0]
        owner = np.repeat(np.arange(len(cands)), [b.shape[0] for b in blocks])
        row_y = np.concatenate(row_ys)
        row_x0 = np.asarray(x0s)[owner]
        width = np.asarray([b.shape[1] for b in blocks])[owner]
        local = np.array([c.local for c in cands], np.float32)[owner]
        # Search each row's rim only near the candidate's own pixels in that row, so
        # a neighbour in the same row cannot lend it an edge.
        on = own > 0
        lo = np.argmax(on, axis=1) - MARGIN
        hi = cols - 1 - np.argmax(on[:, ::-1], axis=1) + MARGIN
        col = np.arange(cols)
        v = np.where((col >= lo[:, None]) & (col <= hi[:, None]), v, local[:, None])
        rowmax = v.max(axis=1)
        peaks = np.full(len(cands), -np.inf)
        np.maximum.at(peaks, owner, rowmax)
        for c, pk in zip(cands, peaks, strict=True):
            c.peak = float(pk) if np.isfinite(pk) else c.local
        contrast = rowmax - local
        floor = np.maximum(max(self.min_contrast_dn, 4 * frame.noise), 0.3 * (peaks[owner] - local))
        keep = contrast >= floor
        v, owner, row_y, row_x0, width, contrast, local = (
            a[keep] for a in (v, owner, row_y, row_x0, width, contrast, local)
        )
        if v.shape[0] == 0:
            return
        t = local + 0.5 * contrast
        above = v >= t[:, None]
        first = np.argmax(above, axis=1)
        last = cols - 1 - np.argmax(above[:, ::-1], axis=1)
        idx = np.arange(v.shape[0])
        # Left rim: the crossing between first-1 (below) and first (above).
        li = np.clip(first, 1, cols - 1)
        llo, lhi = v[idx, li - 1], v[idx, li]
        lpos = li - 1 + np.clip((t - llo) / np.maximum(lhi - llo, 1e-6), 0.0, 1.0)
        lok = (first > 0) & (llo < t) & (row_x0 + li - 1 > 0)
        # Right rim: between last (above) and last+1 (below), inside the row's own width.
        ri = np.clip(last, 0, cols - 2)
        rhi, rlo = v[idx, ri], v[idx, ri + 1]
        rpos = ri + np.clip((rhi - t) / np.maximum(rhi - rlo, 1e-6), 0.0, 1.0)
        rok = (last < width - 1) & (rlo < t) & (row_x0 + ri + 1 < w - 1)
        xs = np.concatenate([lpos[lok] + row_x0[lok], rpos[rok] + row_x0[rok]])
        ys = np.concatenate([row_y[lok], row_y[rok]]).astype(np.float64)
        group = np.concatenate([owner[lok], owner[rok]])
        # Rim blur: a Gaussian-blurred step of height C has slope C/(σ√2π) at its middle.
        # C is the step measured across the rim itself (±STEP px), not down to the
        # background, so a node's glow outside its rim does not pass for blur.
        wmax = width - 1
        lin = v[idx, np.minimum(li + STEP, wmax)] - v[idx, np.maximum(li - 1 - STEP, 0)]
        rin = v[idx, np.maximum(ri - STEP, 0)] - v[idx, np.minimum(ri + 1 + STEP, wmax)]
        blur = np.concatenate(
            [
                lin[lok] / (np.maximum(lhi - llo, 1e-3)[lok] * SQRT_2PI),
                rin[rok] / (np.maximum(rhi - rlo, 1e-3)[rok] * SQRT_2PI),
            ]
        )
        order = np.argsort(group, kind="stable")
        xs, ys, group, blur = xs[order], ys[order], group[order], blur[order]
        bounds = np.searchsorted(group, np.arange(len(cands) + 1))
        for k, c in enumerate(cands):
            a, b = bounds[k], bounds[k + 1]
            c.xs, c.ys = xs[a:b], ys[a:b]
            c.sigma = float(np.partition(blur[a:b], (b - a) // 2)[(b - a) // 2]) if b > a else float("inf")
        fits = fit_circles(xs, ys, group.astype(np.intp), len(cands))
        for c, fit in zip(cands, fits, strict=True):
            c.fit = fit if c.xs.size >= self.min_points else None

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
                    if key not in refused and (best is None or gap < best[0]):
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
            )
            self._measure(frame, u)
            if self._consistent(u.fit, a, b) and self._reject(frame, u, partial=True) is None:
                comps = [c for k, c in enumerate(comps) if k not in (i, j)] + [u]
            else:
                refused.add(key)
        return comps

    def _consistent(self, fit: Fit | None, a: _Candidate, b: _Candidate) -> bool:
        """Both parts' own fits, when they are circles, agree with the merged circle."""
        if fit is None:
            return False
        for part in (a, b):
            if self._good(part.fit):
                if math.hypot(part.fit.cx - fit.cx, part.fit.cy - fit.cy) > 0.35 * fit.r:
                    return False
                if abs(part.fit.r - fit.r) > 0.35 * fit.r:
                    return False
        return True

    def _split(self, frame: _Frame, c: _Candidate) -> list[Detection]:
        """Nodes whose halos merged into one candidate part at a higher threshold."""
        if c.area < 150:
            return []
        own = self._own_mask(c, c.x0, c.y0, c.x1, c.y1)
        roi = cv2.GaussianBlur(frame.gray[c.y0 : c.y1, c.x0 : c.x1], (3, 3), 0)
        inside = roi[own > 0]
        base = float(np.partition(inside, inside.size // 20)[inside.size // 20])
        for share in (0.4, 0.65, 0.85):
            level = base + share * (c.peak - base)
            mask = ((roi > level) & (own > 0)).astype(np.uint8)
            mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((self.closing_rows, 1), np.uint8))
            count, sub, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
            # Parts of joined nodes are each a fair share of the whole, not a fragment.
            least = 0.3 * min(c.x1 - c.x0, c.y1 - c.y0)
            parts = [
                _Candidate([i], sub, c.x0, c.y0, c.x0 + x, c.y0 + y, c.x0 + x + cw, c.y0 + y + ch)
                for i, (x, y, cw, ch, area) in enumerate(stats[1:].tolist(), start=1)
                if area >= 40 and max(cw, ch) >= least
            ]
            if len(parts) < 2:
                continue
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
        return []

    # --- verdict ------------------------------------------------------------------------

    def _good(self, fit: Fit | None, frame: _Frame | None = None) -> bool:
        if fit is None:
            return False
        if frame is not None and not (frame.rmin <= fit.r <= frame.rmax):
            return False
        return fit.inliers >= self.min_inliers and fit.rms <= max(self.max_abs_rms, self.max_rel_rms * fit.r)

    def _verdict(self, frame: _Frame, c: _Candidate) -> Detection | None:
        """The detection this candidate is, or None (the reason is left in ``c.reject``)."""
        c.reject = self._reject(frame, c)
        if c.reject:
            return None
        fit = c.fit
        quality = (1.0 - fit.rms / (self.max_rel_rms * fit.r + self.max_abs_rms)) * fit.inliers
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

    def _reject(self, frame: _Frame, c: _Candidate, partial: bool = False) -> str | None:
        """Why the candidate is not a node, or None when it is one.

        ``partial``: judge a union of stripes still being grown, which may not yet
        show enough of its node to count on its own.
        """
        fit = c.fit
        if fit is None:
            return "no fit"
        if not self._good(fit, frame):
            return "not a circle"
        if c.sigma > max(self.max_edge_sigma, self.max_edge_sigma_rel * fit.r):
            return "soft rim"  # a reflection or an out-of-focus glow
        if c.sigma < self.min_edge_sigma:
            return "rim too sharp"
        # A node stands out of what surrounds it; a patch of texture or glare inside
        # a bright panel only stands out of the ceiling.
        ceiling = frame.ceiling_at(fit.cx, fit.cy)
        if c.peak - c.local < 0.5 * (c.peak - ceiling):
            return "inside something bright"
        if not partial and c.xs.size < max(self.min_points, 0.5 * fit.r):
            return "too few points"
        # Points on both sides (unless the frame cuts that side off): a sliver of
        # halo or the straight side of a panel fits a huge circle.
        if not (np.any(c.xs < fit.cx - 0.3 * fit.r) or fit.cx - fit.r < 2.0):
            return "one-sided"
        if not (np.any(c.xs > fit.cx + 0.3 * fit.r) or fit.cx + fit.r > frame.w - 3.0):
            return "one-sided"
        # The candidate lies in (or in the halo just around) its circle ...
        reach = 1.5 * fit.r + 2.0
        if (c.x0 < fit.cx - reach or c.x1 > fit.cx + reach or c.y0 < fit.cy - reach or c.y1 > fit.cy + reach) and (
            self._spill(c, fit, reach) > 0.15
        ):
            return "spills out"
        # ... and shows a fair share of the part of it inside the frame.
        inside = fit.r <= fit.cx <= frame.w - fit.r and fit.r <= fit.cy <= frame.h - fit.r
        disk = math.pi * fit.r * fit.r if inside else disk_area_in_frame(fit.cx, fit.cy, fit.r, frame.w, frame.h)
        if not partial and c.area < self.min_fill * disk:
            return "too little of the disk"
        # A node mostly outside the frame cannot be told from a glow or a reflection
        # cut by the edge (and no evaluation asks for one).
        if not partial and not inside and disk < self.min_in_frame * math.pi * fit.r * fit.r:
            return "mostly outside the frame"
        # A band that spans less than the circle's height may be a tube: its ends are
        # straight where a node's are arcs.
        if float(c.ys.max() - c.ys.min()) < 1.6 * fit.r and self._straight(c, fit):
            return "straight ends"
        if c.xs.size >= 3.0 * fit.r and self._elongated(c, fit):
            return "elongated"  # a whole outline that is an ellipse: a reflection seen obliquely
        return None

    @staticmethod
    def _spill(c: _Candidate, fit: Fit, reach: float) -> float:
        """Share of the candidate's pixels farther than ``reach`` from the circle's centre."""
        ys, xs = np.nonzero(c.own)
        if xs.size == 0:
            return 1.0
        return float(np.mean(np.hypot(xs + c.own_x0 - fit.cx, ys + c.own_y0 - fit.cy) > reach))

    @staticmethod
    def _elongated(c: _Candidate, fit: Fit) -> bool:
        """True when the whole outline is clearly longer one way than the other.

        The camera looks straight up through a distortion-free lens, so a node's
        outline is a circle. An ellipse leaves residuals ``≈ A·cos 2θ + B·sin 2θ``
        around its best circle, of amplitude half the difference of its axes.
        """
        dx, dy = c.xs - fit.cx, c.ys - fit.cy
        res = np.hypot(dx, dy) - fit.r
        theta = np.arctan2(dy, dx)
        m = np.column_stack([np.cos(2 * theta), np.sin(2 * theta)])
        try:
            coef = np.linalg.solve(m.T @ m, m.T @ res)
        except np.linalg.LinAlgError:
            return False
        amp = float(np.hypot(coef[0], coef[1]))
        if amp >= fit.r:
            return True
        return (fit.r + amp) / (fit.r - amp) > 1.2 + 1.5 / fit.r

    @staticmethod
    def _straight(c: _Candidate, fit: Fit) -> bool:
        """True when each side's rim points lie on a line better than on the circle."""
        inlier = np.abs(np.hypot(c.xs - fit.cx, c.ys - fit.cy) - fit.r) < max(1.5, 0.06 * fit.r)
        verdicts = []
        for side in (c.xs < fit.cx, c.xs >= fit.cx):
            sel = side & inlier
            xs, ys = c.xs[sel], c.ys[sel]
            if xs.size < 6:
                continue
            # Least-squares line x = slope·y + icpt, in closed form.
            my, mx = float(ys.mean()), float(xs.mean())
            dy = ys - my
            var = float(np.dot(dy, dy))
            slope = float(np.dot(dy, xs - mx)) / var if var > 0 else 0.0
            line = float(np.sqrt(np.mean((xs - mx - slope * dy) ** 2)))
            circle = float(np.sqrt(np.mean((np.hypot(xs - fit.cx, ys - fit.cy) - fit.r) ** 2)))
            verdicts.append(line < 0.8 * circle)
        return bool(verdicts) and all(verdicts)

    def _suppress(self, frame: _Frame, found: list[Detection]) -> list[Detection]:
        """One detection per node, and, when whole nodes agree on a size, only that size.

        All nodes of a testbed are the same luminaire under the same ceiling, so they
        share one radius in a frame; a panel or tube end that passed as a circle does not.
        """
        found.sort(key=lambda d: -d.score)
        kept: list[Detection] = []
        for d in found:
            if all(math.hypot(d.cx - k.cx, d.cy - k.cy) > 0.7 * max(d.radius, k.radius) for k in kept):
                kept.append(d)
        # A circle lying inside a larger one is one stripe of that node fitted alone.
        kept = [
            d
            for d in kept
            if not any(
                k is not d and k.radius > d.radius and math.hypot(d.cx - k.cx, d.cy - k.cy) + d.radius <= 1.2 * k.radius
                for k in kept
            )
        ]
        if not self.same_size_nodes:
            return kept
        w, h = frame.w, frame.h
        whole = [
            d.radius
            for d in kept
            if d.extra["points"] >= 3.0 * d.radius
            and d.radius <= d.cx <= w - d.radius
            and d.radius <= d.cy <= h - d.radius
        ]
        if len(whole) >= 2:
            ref = sorted(whole)[len(whole) // 2]
            if sum(abs(r - ref) <= 0.1 * ref for r in whole) >= 2:
                kept = [d for d in kept if abs(d.radius - ref) <= self.size_tolerance * ref]
        return kept


@dataclass
class _Frame:
    """Per-frame context (so a detector instance keeps no state between frames)."""

    gray: np.ndarray
    w: int
    h: int
    rmin: float
    rmax: float
    noise: float = 1.0
    background: float = 0.0
    bgmap: np.ndarray | None = None  # ceiling level, at 1/scale resolution
    scale: int = 1

    def ceiling_at(self, x: float, y: float) -> float:
        """The background map's level at a frame position."""
        if self.bgmap is None:
            return self.background
        h, w = self.bgmap.shape
        return float(self.bgmap[min(h - 1, max(0, int(y / self.scale))), min(w - 1, max(0, int(x / self.scale)))])
